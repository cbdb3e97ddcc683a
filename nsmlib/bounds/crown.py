r"""Batched backward linear bounds (CROWN) of a ReLU network over boxes, in torch float64.

Every ReLU :math:`h = \max(z, 0)` with pre-activation bounds :math:`l \le z \le u` lies between
two lines,

.. math::

    \alpha z \;\le\; h \;\le\; \frac{u}{u - l} (z - l) \quad (l < 0 < u), \qquad
    h = z \ (l \ge 0), \qquad h = 0 \ (u \le 0),

with any :math:`\alpha \in [0, 1]` (by default the adaptive choice :math:`\alpha = [u > -l]`).
A linear function :math:`\Lambda h^{j} + c` of a layer's output is bounded below by
replacing :math:`h^j_i` by its lower line where :math:`\Lambda_{\cdot i} \ge 0` and by its upper
line otherwise, which gives a linear function of :math:`z^j = W^j h^{j-1} + b^j`, hence of
:math:`h^{j-1}`; repeating down to the input and minimising over the box,

.. math::

    \min_{x \in [\underline x, \overline x]} \lambda^\top x + c
    = \lambda^{+\top} \underline x + \lambda^{-\top} \overline x + c ,

bounds every pre-activation (rows :math:`W^k` and :math:`-W^k` together give lower and upper
bounds).  Each layer's bounds are intersected with interval bounds (and with bounds known for an
enclosing box) before the next layer uses them.

All tensors carry a leading batch dimension ``B`` (one box per row).
:func:`crown_bounds` is the bound method ``crown`` of :func:`nsmlib.bounds.compute_bounds` (one
box); the branch-and-bound (:mod:`nsmlib.bab`) calls :func:`layer_bounds` on batches of boxes and
:mod:`nsmlib.bab.objective` bounds the objective with them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from nsmlib.bounds.base import NetworkBounds, check_box

DTYPE = torch.float64


class TorchNet:
    """The weights of a :class:`~nsmlib.network.NetworkDefinition` as float64 tensors."""

    def __init__(self, network) -> None:
        self.network = network
        self.W = [torch.as_tensor(layer.weight, dtype=DTYPE) for layer in network.layers]
        self.b = [torch.as_tensor(layer.bias, dtype=DTYPE) for layer in network.layers]
        self.Wp = [w.clamp(min=0.0) for w in self.W]
        self.Wn = [w.clamp(max=0.0) for w in self.W]
        # rows W^k and -W^k stacked: one backward pass gives lower and upper bounds of z^k
        self.W2 = [torch.cat([w, -w], 0) for w in self.W]
        self.b2 = [torch.cat([b, -b], 0) for b in self.b]

    @property
    def num_layers(self) -> int:
        return len(self.W)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """:math:`F(x)` for a batch ``(m, n)``."""
        v = x
        for i, (w, b) in enumerate(zip(self.W, self.b, strict=True)):
            v = v @ w.T + b
            if i < len(self.W) - 1:
                v = v.clamp(min=0.0)
        return v


def relaxation(lo: torch.Tensor, up: torch.Tensor, alpha: torch.Tensor | None = None):
    r"""Slopes and intercept of the ReLU's linear bounds :math:`a_l z \le h \le a_u z + c_u`.

    Parameters
    ----------
    lo, up
        Pre-activation bounds ``(B, m)``.
    alpha
        Lower slopes of the unstable neurons ``(B, m)`` in ``[0, 1]``; ``None`` takes
        :math:`[u > -l]`.
    """
    active = lo >= 0.0
    unstable = (lo < 0.0) & (up > 0.0)
    denom = torch.where(unstable, up - lo, torch.ones_like(up))
    slope = torch.where(unstable, up / denom, active.to(DTYPE))
    c_u = torch.where(unstable, -slope * lo, torch.zeros_like(lo))
    if alpha is None:
        alpha = (up > -lo).to(DTYPE)
    a_l = torch.where(unstable, alpha, active.to(DTYPE))
    return a_l, slope, c_u


def backward(net: TorchNet, lam, const, relax, top: int):
    r"""Lower bound of :math:`\Lambda h^{top} + c` as a linear function of the input.

    Parameters
    ----------
    lam
        ``(B, R, m_top)``: coefficients on the output of ReLU layer ``top``.
    const
        ``(B, R)``.
    relax
        ``relax[j] = (a_l, a_u, c_u)`` of every ReLU layer ``j <= top``.
    top
        Index of the ReLU layer whose output ``lam`` multiplies.

    Returns
    -------
    (lam_x, const)
        ``lam_x`` ``(B, R, n)`` and ``const`` ``(B, R)``: the bound is ``lam_x x + const``.
    """
    for j in range(top, -1, -1):
        a_l, a_u, c_u = relax[j]
        neg = lam.clamp(max=0.0)
        const = const + torch.bmm(neg, c_u.unsqueeze(-1)).squeeze(-1)
        # lam+ a_l + lam- a_u = lam a_l + lam- (a_u - a_l)
        lam = torch.addcmul(lam * a_l.unsqueeze(1), neg, (a_u - a_l).unsqueeze(1))
        const = const + lam @ net.b[j]
        lam = lam @ net.W[j]
    return lam, const


def concretise(lam_x, const, xl, xu):
    r""":math:`\min_{x \in [x_l, x_u]} \lambda^\top x + c` per row: ``(B, R)``."""
    return (
        const
        + (lam_x.clamp(min=0.0) * xl.unsqueeze(1)).sum(-1)
        + (lam_x.clamp(max=0.0) * xu.unsqueeze(1)).sum(-1)
    )


@dataclass(frozen=True)
class TorchRows:
    """Linear design rows :math:`r^{lo} \\le A x \\le r^{up}` as tensors: ``A`` ``(m, n)``,
    ``lo``/``up`` ``(m,)`` (infinite where a side is open)."""

    A: torch.Tensor
    lo: torch.Tensor
    up: torch.Tensor

    @classmethod
    def of(cls, rows) -> TorchRows | None:
        """From a :class:`nsmlib.design.rows.LinearRows` (``None`` when it has no rows)."""
        if rows is None or not rows.m:
            return None
        return cls(*(torch.as_tensor(v, dtype=DTYPE) for v in (rows.A, rows.lo, rows.up)))


def dual_value(lam, const, mu, rows: TorchRows, xl, xu):
    r"""The Lagrangian bound :math:`\min_{x \in [l, u]} (\lambda + A^\top \mu)^\top x + c
    - \sum_r (\mu_r^+ r^{up}_r - \mu_r^- r^{lo}_r)`, broadcast over leading axes (``lam``
    ``(..., n)``, ``mu`` ``(..., m)``, ``xl``/``xu`` broadcastable to ``lam``)."""
    lam_mu = lam + mu @ rows.A
    rup = torch.where(torch.isfinite(rows.up), rows.up, torch.zeros_like(rows.up))
    rlo = torch.where(torch.isfinite(rows.lo), rows.lo, torch.zeros_like(rows.lo))
    shift = (mu.clamp(min=0.0) * rup).sum(-1) + (mu.clamp(max=0.0) * rlo).sum(-1)
    return (
        const + (lam_mu.clamp(min=0.0) * xl).sum(-1) + (lam_mu.clamp(max=0.0) * xu).sum(-1) - shift
    )


def _row_maximiser(base, a, rlo: float, rup: float, xl, xu) -> torch.Tensor:
    r"""The exact maximiser over :math:`\mu` of the bound with one row's multiplier ``(N,)``.

    With :math:`\lambda' = \text{base} + \mu a`, the bound's slope in :math:`\mu` starts at
    :math:`\max_{x \in \text{box}} a^\top x - r^{lo}` and drops by :math:`|a_i| (u_i - l_i)` at
    each breakpoint :math:`-\text{base}_i / a_i` and by :math:`r^{up} - r^{lo}` at 0; the
    maximum is at the first breakpoint after which the slope is :math:`\le 0` (sorted,
    cumulated)."""
    nz = a != 0
    an = a[nz]
    N = base.shape[0]
    beta = -base[:, nz] / an
    drop = an.abs() * (xu[:, nz] - xl[:, nz])
    beta = torch.cat([beta, torch.zeros(N, 1, dtype=DTYPE)], dim=1)
    drop = torch.cat([drop, torch.zeros(N, 1, dtype=DTYPE)], dim=1)
    order = torch.argsort(beta, dim=1)
    beta = beta.gather(1, order)
    drop = drop.gather(1, order)
    smax = torch.maximum(an * xl[:, nz], an * xu[:, nz]).sum(-1, keepdim=True)
    after = smax - drop.cumsum(dim=1)  # slope of the box part just after each breakpoint
    rhs = torch.where(beta >= 0, torch.full_like(beta, rup), torch.full_like(beta, rlo))
    slope = after - rhs  # +inf / -inf where a side is open: never nan (after is finite)
    stop = slope <= 0
    first = torch.where(stop.any(dim=1), stop.to(torch.int8).argmax(dim=1), beta.shape[1] - 1)
    mu = beta.gather(1, first.unsqueeze(1))[:, 0]
    # a flat top (slope exactly 0 after the breakpoint): take the middle of the maximisers,
    # whose coefficients rank the inputs best for branching
    nxt = (first + 1).clamp(max=beta.shape[1] - 1)
    flat = slope.gather(1, first.unsqueeze(1))[:, 0].abs() <= 1e-12 * (1.0 + smax[:, 0].abs())
    mu = torch.where(flat, 0.5 * (mu + beta.gather(1, nxt.unsqueeze(1))[:, 0]), mu)
    if not np.isfinite(rup):
        mu = mu.clamp(max=0.0)
    if not np.isfinite(rlo):
        mu = mu.clamp(min=0.0)
    return mu


def row_multipliers(lam, const, rows: TorchRows, xl, xu, sweeps: int = 3) -> torch.Tensor:
    r"""Multipliers :math:`\mu` ``(N, m)`` of the Lagrangian bound of ``N`` linear functions
    (``lam`` ``(N, n)``, ``const`` ``(N,)``, boxes ``xl``/``xu`` ``(N, n)``).

    The bound as a function of one :math:`\mu_r` is concave and piecewise linear, so each row
    is maximised exactly in turn (:func:`_row_maximiser`); one row (a fixed total) needs one
    pass and gives the exact LP value over the box and the row, several rows ``sweeps``
    passes of coordinate ascent (every iterate a valid bound)."""
    N, m = lam.shape[0], rows.A.shape[0]
    mu = torch.zeros(N, m, dtype=DTYPE)
    lam = lam.detach()
    lo_r, up_r = rows.lo.tolist(), rows.up.tolist()
    for _ in range(sweeps if m > 1 else 1):
        for r in range(m):
            a = rows.A[r]
            if not bool((a != 0).any()):
                continue
            base = lam + mu @ rows.A - mu[:, r : r + 1] * a  # without row r's own term
            mu[:, r] = _row_maximiser(base, a, lo_r[r], up_r[r], xl, xu)
    return mu


def concretise_rows(lam_x, const, xl, xu, rows: TorchRows | None):
    r""":func:`concretise` over the box and the rows: ``(value (B, R), coefficients (B, R, n))``,
    the coefficients including the multipliers' :math:`A^\top \mu`."""
    if rows is None:
        return concretise(lam_x, const, xl, xu), lam_x
    B, R, n = lam_x.shape
    flat = lam_x.reshape(B * R, n)
    xl_f = xl.unsqueeze(1).expand(B, R, n).reshape(B * R, n)
    xu_f = xu.unsqueeze(1).expand(B, R, n).reshape(B * R, n)
    mu = row_multipliers(flat, const.reshape(B * R), rows, xl_f, xu_f)
    val = dual_value(lam_x, const, mu.reshape(B, R, -1), rows, xl.unsqueeze(1), xu.unsqueeze(1))
    return val, lam_x + mu.reshape(B, R, -1) @ rows.A


@dataclass
class LayerBounds:
    """Pre-activation bounds of the ReLU layers (and optionally the output) for a batch.

    Attributes
    ----------
    lower, upper
        One ``(B, m_k)`` tensor per layer bounded.
    n_relu
        How many of them are ReLU layers (the first ``n_relu``).
    batch
        ``B``, the number of boxes (also when no layer was bounded: an affine network).
    """

    lower: list[torch.Tensor]
    upper: list[torch.Tensor]
    n_relu: int
    batch: int

    def unstable(self) -> torch.Tensor:
        """Number of unstable ReLUs per box, ``(B,)``."""
        count = torch.zeros(self.batch, dtype=torch.long)
        for lo, up in zip(self.lower[: self.n_relu], self.upper[: self.n_relu], strict=True):
            count += ((lo < 0) & (up > 0)).sum(-1)
        return count


def layer_bounds(
    net: TorchNet,
    xl: torch.Tensor,
    xu: torch.Tensor,
    prior: tuple[list[torch.Tensor], list[torch.Tensor]] | None = None,
    output: bool = False,
    crown: bool = True,
    design_rows: TorchRows | None = None,
) -> LayerBounds:
    """CROWN bounds of every ReLU layer's pre-activation on each box, intersected with interval
    bounds (and with ``prior`` bounds, valid on enclosing boxes).

    Parameters
    ----------
    xl, xu
        Boxes ``(B, n)``.
    prior
        ``(lows, ups)`` lists of ``(B, m_k)`` known to hold (for instance the parent box's).
    output
        Also bound the output layer.
    crown
        ``False`` gives interval bounds only.
    design_rows
        Linear design rows: each linear bound is then minimised over the box and the rows
        (:func:`concretise_rows`), the first layer's too.
    """
    n_layers = net.num_layers
    last = n_layers if output else n_layers - 1
    lows: list[torch.Tensor] = []
    ups: list[torch.Tensor] = []
    relax = []
    for k in range(last):
        if k == 0:
            lo = xl @ net.Wp[0].T + xu @ net.Wn[0].T + net.b[0]
            up = xu @ net.Wp[0].T + xl @ net.Wn[0].T + net.b[0]
            if design_rows is not None:
                B, m = xl.shape[0], net.W[0].shape[0]
                val, _ = concretise_rows(
                    net.W2[0].expand(B, -1, -1), net.b2[0].expand(B, -1), xl, xu, design_rows
                )
                lo, up = torch.maximum(lo, val[:, :m]), torch.minimum(up, -val[:, m:])
        else:
            hl, hu = lows[k - 1].clamp(min=0.0), ups[k - 1].clamp(min=0.0)
            lo = hl @ net.Wp[k].T + hu @ net.Wn[k].T + net.b[k]
            up = hu @ net.Wp[k].T + hl @ net.Wn[k].T + net.b[k]
            if prior is not None and k < len(prior[0]):
                lo = torch.maximum(lo, prior[0][k])
                up = torch.minimum(up, prior[1][k])
            # CROWN only where interval bounds leave the neuron unstable (the output: all rows),
            # so that a box's bounds do not depend on the other boxes of its batch
            need = (lo < 0) & (up > 0) if k < n_layers - 1 else torch.ones_like(lo, dtype=bool)
            rows = torch.nonzero(need.any(0)).flatten()
            if crown and rows.numel():
                m = net.W[k].shape[0]
                B = xl.shape[0]
                r = rows.numel()
                both = torch.cat([rows, rows + m])
                lam = net.W2[k][both].expand(B, -1, -1)
                const = net.b2[k][both].expand(B, -1)
                lam_x, const = backward(net, lam, const, relax, k - 1)
                val, _ = concretise_rows(lam_x, const, xl, xu, design_rows)
                sel = need[:, rows]
                lo[:, rows] = torch.where(sel, torch.maximum(lo[:, rows], val[:, :r]), lo[:, rows])
                up[:, rows] = torch.where(sel, torch.minimum(up[:, rows], -val[:, r:]), up[:, rows])
        if k == 0 and prior is not None:
            lo = torch.maximum(lo, prior[0][0])
            up = torch.minimum(up, prior[1][0])
        up = torch.maximum(up, lo)  # rounding can cross them on a point box
        lows.append(lo)
        ups.append(up)
        if k < n_layers - 1:
            relax.append(relaxation(lo, up))
    return LayerBounds(lows, ups, n_layers - 1, int(xl.shape[0]))


def crown_bounds(network, lower, upper, **_) -> NetworkBounds:
    """Sound pre-activation bounds of every layer (the output included) by CROWN."""
    t0 = time.perf_counter()
    lo, up = check_box(network, lower, upper)
    with torch.no_grad():
        b = layer_bounds(
            TorchNet(network),
            torch.as_tensor(lo[None], dtype=DTYPE),
            torch.as_tensor(up[None], dtype=DTYPE),
            output=True,
        )
    lows = [np.asarray(t[0].numpy(), dtype=np.float64).copy() for t in b.lower]
    ups = [np.asarray(t[0].numpy(), dtype=np.float64).copy() for t in b.upper]
    return NetworkBounds(lows, ups, lo, up, method="crown", seconds=time.perf_counter() - t0)
