r"""The branch-and-bound's node bound: a sign vector through one backward pass.

The objective's bound uses a sign vector :math:`s \in [-1, 1]^K`:
:math:`\|F(x) - t\|_1 \ge s^\top (F(x) - t)`, and one backward pass of the row :math:`s^\top W^L`
bounds :math:`\min_x s^\top F(x)`; :func:`objective_bound` improves :math:`s` (and the lower
slopes :math:`\alpha` of that pass) by projected gradient ascent, every iterate being a valid
bound.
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

import torch

from nsmlib.bounds.crown import (
    DTYPE,
    LayerBounds,
    TorchNet,
    TorchRows,
    backward,
    concretise,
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
    """

    value: torch.Tensor
    s: torch.Tensor
    lam: torch.Tensor
    corner: torch.Tensor
    alpha: list[torch.Tensor]


def _fixed_relaxation(bounds: LayerBounds, top: int):
    """The parts of each ReLU layer's relaxation that do not depend on :math:`\\alpha`."""
    out = []
    for lo, up in zip(bounds.lower[: top + 1], bounds.upper[: top + 1], strict=True):
        _, slope, c_u = relaxation(lo, up, torch.zeros_like(lo))
        unstable = (lo < 0.0) & (up > 0.0)
        out.append((unstable, (lo >= 0.0).to(DTYPE), slope, c_u))
    return out


def _with_rows(lam_x, const, xl, xu, rows: TorchRows | None):
    """Value ``(B,)`` and coefficients ``(B, n)`` of ``lam_x x + const`` minimised over the box
    (and the rows, through their Lagrangian)."""
    if rows is None:
        return concretise(lam_x.unsqueeze(1), const.unsqueeze(1), xl, xu)[:, 0], lam_x
    val, lam = concretise_rows(lam_x.unsqueeze(1), const.unsqueeze(1), xl, xu, rows)
    return val[:, 0], lam[:, 0]


def _final_pass(net, s, alphas, fixed, t, xl, xu, rows=None):
    top = net.num_layers - 2
    relax = [
        (torch.where(unstable, a, active), slope, c_u)
        for (unstable, active, slope, c_u), a in zip(fixed, alphas, strict=True)
    ]
    lam = (s @ net.W[-1]).unsqueeze(1)
    const = (s * (net.b[-1] - t)).sum(-1, keepdim=True)
    lam_x, const = backward(net, lam, const, relax, top)
    val, lam_mu = _with_rows(lam_x[:, 0, :], const[:, 0], xl, xu, rows)
    return val, lam_x[:, 0, :], lam_mu


def objective_bound(
    net: TorchNet,
    bounds: LayerBounds,
    xl: torch.Tensor,
    xu: torch.Tensor,
    t: torch.Tensor,
    s0: torch.Tensor,
    steps: int = 10,
    lr: float = 0.1,
    optimise_alpha: bool = True,
    alpha0: list[torch.Tensor] | None = None,
    rows: TorchRows | None = None,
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
    """
    if net.num_layers == 1:  # an affine network: no ReLU to relax
        s = s0.clamp(-1.0, 1.0)
        lam = s @ net.W[0]
        val, lam_mu = _with_rows(lam, (s * (net.b[0] - t)).sum(-1), xl, xu, rows)
        return ObjectiveBound(val, s, lam, torch.where(lam_mu >= 0, xl, xu), [])
    n_relu = net.num_layers - 1
    lows, ups = bounds.lower[:n_relu], bounds.upper[:n_relu]
    s = s0.clamp(-1.0, 1.0).detach().clone()
    if alpha0 is None:
        alphas = [(up > -lo).to(DTYPE) for lo, up in zip(lows, ups, strict=True)]
    else:
        alphas = [a.detach().clamp(0.0, 1.0).clone() for a in alpha0]
    fixed = _fixed_relaxation(bounds, n_relu - 1)
    params = [s] + (alphas if optimise_alpha else [])
    if steps > 0:
        for p in params:
            p.requires_grad_(True)
    adam = _Adam(params, lr)
    best_val = best_s = best_lam = None
    best_alpha = alphas
    for it in range(steps + 1):
        grad_on = it < steps
        with torch.set_grad_enabled(grad_on):
            val, lam, lam_mu = _final_pass(net, s, alphas, fixed, t, xl, xu, rows)
        with torch.no_grad():
            v = val.detach()
            if best_val is None:
                best_val, best_s, best_lam = v.clone(), s.detach().clone(), lam.detach().clone()
                best_mu = lam_mu.detach().clone()
                best_alpha = [a.detach().clone() for a in alphas]
            else:
                better = v > best_val
                best_val = torch.where(better, v, best_val)
                col = better.unsqueeze(1)
                best_s = torch.where(col, s.detach(), best_s)
                best_lam = torch.where(col, lam.detach(), best_lam)
                best_mu = torch.where(col, lam_mu.detach(), best_mu)
                best_alpha = [
                    torch.where(col, a.detach(), ba)
                    for a, ba in zip(alphas, best_alpha, strict=True)
                ]
        if not grad_on:
            break
        grads = torch.autograd.grad(val.sum(), params)
        with torch.no_grad():
            adam.ascend(grads)
            s.clamp_(-1.0, 1.0)
            for a in alphas:
                a.clamp_(0.0, 1.0)
    corner = torch.where(best_mu >= 0, xl, xu)
    return ObjectiveBound(best_val, best_s, best_lam, corner, best_alpha)
