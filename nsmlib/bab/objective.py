r"""The branch-and-bound's node bound: a sign vector through one backward pass.

The objective's bound uses a sign vector :math:`s \in [-1, 1]^K`:
:math:`\|F(x) - t\|_1 \ge s^\top (F(x) - t)`, and one backward pass of the row :math:`s^\top W^L`
bounds :math:`\min_x s^\top F(x)`; :func:`objective_bound` improves :math:`s` (and the lower
slopes :math:`\alpha` of that pass) by projected gradient ascent, every iterate being a valid
bound; the gradient of the bound in :math:`(s, \alpha)` is taken by hand through the backward
pass (:func:`_final_pass`).
The layer bounds come from :mod:`nsmlib.bounds.crown`.

With linear design rows :math:`r^{lo} \le A x \le r^{up}` (:mod:`nsmlib.design.rows`) the final
linear bound :math:`\lambda^\top x + c` is minimised over the box and the rows by its Lagrangian,

.. math::

    \max_\mu\ \min_{x \in [l, u]} (\lambda + A^\top \mu)^\top x + c
    - \textstyle\sum_r \bigl(\mu_r^+ r^{up}_r - \mu_r^- r^{lo}_r\bigr),

valid for every :math:`\mu`; :func:`nsmlib.bounds.crown.row_multipliers` maximises it one row
at a time exactly (the function of one :math:`\mu_r` is concave and piecewise linear, so its
maximum lies at one of its breakpoints :math:`\mu_r = -(\lambda + A^\top \mu)_i / a_{ri}` or at
0), which for a single row such as a fixed total is the exact LP value over the polytope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nsmlib.bounds.crown import (
    DTYPE,
    ArrayNet,
    ArrayRows,
    LayerBounds,
    concretise_rows,
    relaxation,
)
from nsmlib.heuristics.adam import Adam as _Adam


@dataclass
class ObjectiveBound:
    r"""Lower bounds of :math:`\min_{x \in \text{box}} \|F(x) - t\|_1` for a batch of boxes.

    Attributes
    ----------
    value
        ``(B,)`` the bound (not yet clipped at 0).
    s
        ``(B, K)`` the sign vector that gave it.
    lam
        ``(B, n)`` the input coefficients of the final linear bound (before the rows'
        multipliers: they rank the inputs for branching, where reduced costs would vanish on
        exactly the inputs that matter).
    corner
        ``(B, n)`` the box corner minimising that linear bound (with the rows' multipliers:
        the Lagrangian's minimiser).
    alpha
        The lower slopes of the final pass that gave it, one ``(B, m_k)`` per ReLU layer.
    beta
        The split constraints' multipliers :math:`\beta \ge 0` of that pass, one
        ``(B, m_k)`` per ReLU layer (zero where no phase is fixed).
    hidden
        The coefficients :math:`\lambda^j` of that pass on each ReLU layer's output
        ``(B, m_j)``: how much each neuron's relaxation costs the bound (ReLU branching).
    """

    value: np.ndarray
    s: np.ndarray
    lam: np.ndarray
    corner: np.ndarray
    alpha: list[np.ndarray]
    beta: list[np.ndarray] | None = None
    hidden: list[np.ndarray] | None = None


def _fixed_relaxation(bounds: LayerBounds, top: int):
    """The parts of each ReLU layer's relaxation that do not depend on :math:`\\alpha`."""
    out = []
    for lo, up in zip(bounds.lower[: top + 1], bounds.upper[: top + 1], strict=True):
        _, slope, c_u = relaxation(lo, up, np.zeros_like(lo))
        unstable = (lo < 0.0) & (up > 0.0)
        out.append((unstable, (lo >= 0.0).astype(DTYPE), slope, c_u))
    return out


def _with_rows(lam_x, const, xl, xu, rows: ArrayRows | None):
    """Value ``(B,)`` and coefficients ``(B, n)`` of ``lam_x x + const`` minimised over the box
    (and the rows, through their Lagrangian)."""
    if rows is None:
        val = const + (np.maximum(lam_x, 0.0) * xl).sum(-1) + (np.minimum(lam_x, 0.0) * xu).sum(-1)
        return val, lam_x
    val, lam = concretise_rows(lam_x[:, None, :], const[:, None], xl, xu, rows)
    return val[:, 0], lam[:, 0]


def _final_pass(
    net: ArrayNet, s, alphas, fixed, t, xl, xu, rows=None, grad: bool = False, split=None
):
    r"""The bound of :math:`\min_x s^\top (F(x) - t)` with lower slopes ``alphas``, one row per
    box: ``(value (B,), coefficients (B, n), coefficients with the rows' multipliers (B, n),
    gradients, hidden)``; the gradients ``(d/ds (B, K), [d/d alpha_j (B, m_j)],
    [d/d beta_j (B, m_j)])`` when ``grad``, and ``hidden`` the coefficients on every ReLU
    layer's output.

    ``split = (phases, betas)`` adds the ReLU splits' constraints :math:`\phi_i z_i \ge 0`
    (:math:`\phi_i = \pm 1`) with multipliers :math:`\beta_i \ge 0` (beta-CROWN, Wang et al.
    2021): on the split box :math:`s^\top (F - t) \ge s^\top (F - t) - \sum_i \beta_i \phi_i
    z_i`, so the coefficients on :math:`z^j` become :math:`\lambda' - \beta \odot \phi` and the
    bound stays valid for every :math:`\beta \ge 0`.

    Going down, layer :math:`j` maps the coefficients :math:`\lambda` on :math:`h^j` to
    :math:`\lambda' = \lambda a_l + \lambda^- (a_u - a_l)` on :math:`z^j`, adds
    :math:`\lambda^- c_u + \lambda' b^j` to the constant and passes :math:`\lambda' W^j` on.
    The gradient runs back up with the multipliers held (as in the bound's definition, any
    :math:`\mu` is valid): :math:`\partial / \partial \lambda_x` is the minimising corner, and
    :math:`\partial \lambda' / \partial \alpha = \lambda^+` on the unstable neurons.
    """
    top = net.num_layers - 2
    lam = s @ net.W[-1]
    const = (s * (net.b[-1] - t)).sum(-1)
    saved = [None] * (top + 1)
    for j in range(top, -1, -1):
        unstable, active, slope, c_u = fixed[j]
        a_l = np.where(unstable, alphas[j], active)
        neg = np.minimum(lam, 0.0)
        const = const + (neg * c_u).sum(-1)
        lam2 = lam * a_l + neg * (slope - a_l)
        if split is not None:
            lam2 = lam2 - split[1][j] * split[0][j]
        const = const + lam2 @ net.b[j]
        saved[j] = (lam, a_l)
        lam = lam2 @ net.W[j]
    val, lam_mu = _with_rows(lam, const, xl, xu, rows)
    hidden = [v[0] for v in saved]
    if not grad:
        return val, lam, lam_mu, None, hidden
    g = np.where(lam_mu >= 0.0, xl, xu)  # d val / d lam_x
    g_alpha, g_beta = [], []
    for j in range(top + 1):
        lam_j, a_l = saved[j]
        unstable, _, slope, c_u = fixed[j]
        g2 = g @ net.WT[j] + net.b[j]  # d val / d lam'
        g_alpha.append(np.where(unstable, g2 * np.maximum(lam_j, 0.0), 0.0))
        if split is not None:
            g_beta.append(-g2 * split[0][j])
        neg = lam_j < 0.0
        g = g2 * np.where(neg, slope, a_l) + np.where(neg, c_u, 0.0)
    g_s = g @ net.WT[-1] + (net.b[-1] - t)
    return val, lam, lam_mu, (g_s, g_alpha, g_beta), hidden


def objective_bound(
    net: ArrayNet,
    bounds: LayerBounds,
    xl: np.ndarray,
    xu: np.ndarray,
    t: np.ndarray,
    s0: np.ndarray,
    steps: int = 10,
    lr: float = 0.1,
    optimise_alpha: bool = True,
    alpha0: list[np.ndarray] | None = None,
    rows: ArrayRows | None = None,
    phases: list[np.ndarray] | None = None,
    beta0: list[np.ndarray] | None = None,
    hidden: bool = False,
) -> ObjectiveBound:
    r"""The best of ``steps`` projected Adam iterates of the sign-vector bound.

    Parameters
    ----------
    bounds
        From :func:`layer_bounds` on the same boxes.
    t
        The target ``(K,)`` or ``(B, K)``.
    s0
        Starting sign vectors ``(B, K)`` (clipped to :math:`[-1, 1]`).
    steps
        Ascent steps on :math:`s` (and on the lower slopes :math:`\alpha` of the final pass
        when ``optimise_alpha``); ``0`` evaluates ``s0`` only.  Every iterate is projected
        back on :math:`[-1, 1]^K \times [0, 1]^m` and is a valid bound; the best is kept.
    lr
        Adam's step length.
    alpha0
        Starting lower slopes, one ``(B, m_k)`` per ReLU layer (default :math:`[u > -l]`).
    rows
        Linear design rows: the bound then holds over the box and the rows (the module
        docstring's Lagrangian), and ``lam`` includes their multipliers.
    phases
        The boxes' fixed ReLU phases (as given to :func:`layer_bounds`, whose ``bounds`` must
        hold them): the bound then holds on the box's points where the phases hold, and their
        multipliers :math:`\beta` (:func:`_final_pass`) are ascended with :math:`s` and
        :math:`\alpha`.
    beta0
        Starting multipliers, one ``(B, m_k)`` per ReLU layer (default 0).
    hidden
        Also keep the best iterate's coefficients on each ReLU layer's output
        (:attr:`ObjectiveBound.hidden`, for choosing a ReLU to split); ``None`` otherwise.
    """
    xl = np.asarray(xl, dtype=DTYPE)
    xu = np.asarray(xu, dtype=DTYPE)
    t = np.asarray(t, dtype=DTYPE)
    if net.num_layers == 1:  # an affine network: no ReLU to relax
        s = np.clip(s0, -1.0, 1.0)
        lam = s @ net.W[0]
        val, lam_mu = _with_rows(lam, (s * (net.b[0] - t)).sum(-1), xl, xu, rows)
        return ObjectiveBound(val, s, lam, np.where(lam_mu >= 0, xl, xu), [])
    n_relu = net.num_layers - 1
    s, alphas, split = _start(bounds, n_relu, s0, alpha0, phases, beta0)
    fixed = _fixed_relaxation(bounds, n_relu - 1)
    params = [s] + (alphas if optimise_alpha else []) + ([] if split is None else split[1])
    adam = _Adam(params, lr)
    best = _Best(hidden)
    for it in range(steps + 1):
        grad_on = it < steps
        val, lam, lam_mu, grads, hid = _final_pass(
            net, s, alphas, fixed, t, xl, xu, rows, grad_on, split
        )
        best.update(val, s, lam, lam_mu, alphas, hid, None if split is None else split[1])
        if not grad_on:
            break
        g_s, g_alpha, g_beta = grads
        adam.ascend([g_s] + (g_alpha if optimise_alpha else []) + g_beta)
        _project(s, alphas, split)
    return best.result(xl, xu, alphas, split)


def _start(bounds: LayerBounds, n_relu: int, s0, alpha0, phases, beta0):
    """The ascent's starting point: ``(s, alphas, split)``, ``split`` the fixed phases and
    their multipliers ``(phases, betas)`` (``None`` without fixed phases)."""
    lows, ups = bounds.lower[:n_relu], bounds.upper[:n_relu]
    s = np.clip(np.asarray(s0, dtype=DTYPE), -1.0, 1.0)
    if alpha0 is None:
        alphas = [(up > -lo).astype(DTYPE) for lo, up in zip(lows, ups, strict=True)]
    else:
        alphas = [np.clip(np.asarray(a, dtype=DTYPE), 0.0, 1.0) for a in alpha0]
    split = None
    if phases is not None and any(p.any() for p in phases):
        ph = [np.asarray(p, dtype=DTYPE) for p in phases]
        if beta0 is None:
            betas = [np.zeros_like(p) for p in ph]
        else:
            betas = [
                np.where(p != 0, np.maximum(b, 0.0), 0.0) for p, b in zip(ph, beta0, strict=True)
            ]
        split = (ph, betas)
    return s, alphas, split


def _project(s: np.ndarray, alphas: list, split) -> None:
    r"""Back onto :math:`[-1, 1]^K \times [0, 1]^m` (and :math:`\beta \ge 0`, zero where no
    phase is fixed), in place."""
    np.clip(s, -1.0, 1.0, out=s)
    for a in alphas:
        np.clip(a, 0.0, 1.0, out=a)
    if split is not None:
        for b, p in zip(split[1], split[0], strict=True):
            np.maximum(b, 0.0, out=b)
            b[p == 0] = 0.0


class _Best:
    """The best iterate per box so far (every iterate is a valid bound)."""

    def __init__(self, hidden: bool) -> None:
        self.hidden = hidden
        self.val = self.s = self.lam = self.mu = None
        self.alpha: list | None = None
        self.beta: list | None = None
        self.hid: list | None = None

    def update(self, val, s, lam, lam_mu, alphas, hid, betas) -> None:
        if self.val is None:
            self.val, self.s, self.lam, self.mu = val, s.copy(), lam, lam_mu
            self.alpha = [a.copy() for a in alphas]
            self.hid = hid if self.hidden else None
            if betas is not None:
                self.beta = [b.copy() for b in betas]
            return
        better = val > self.val
        self.val = np.where(better, val, self.val)
        col = better[:, None]
        self.s = np.where(col, s, self.s)
        self.lam = np.where(col, lam, self.lam)
        self.mu = np.where(col, lam_mu, self.mu)
        self.alpha = [np.where(col, a, ba) for a, ba in zip(alphas, self.alpha, strict=True)]
        if self.hidden:
            self.hid = [np.where(col, h, bh) for h, bh in zip(hid, self.hid, strict=True)]
        if betas is not None:
            self.beta = [np.where(col, b, bb) for b, bb in zip(betas, self.beta, strict=True)]

    def result(self, xl, xu, alphas, split) -> ObjectiveBound:
        corner = np.where(self.mu >= 0, xl, xu)
        alpha = alphas if self.alpha is None else self.alpha
        beta = None if split is None else (split[1] if self.beta is None else self.beta)
        return ObjectiveBound(self.val, self.s, self.lam, corner, alpha, beta, self.hid)
