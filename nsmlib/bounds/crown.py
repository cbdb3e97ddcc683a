r"""Batched backward linear bounds (CROWN) of a ReLU network over boxes, in numpy float64.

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

import threading
import time
import weakref
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from nsmlib.bounds.base import NetworkBounds, check_box

DTYPE = np.float64


SPARSE_DENSITY = 0.2
"""A layer matrix with at most this share of nonzeros (a convolution's) and at least
:data:`SPARSE_MIN_SIZE` entries is held as a scipy CSR array by :class:`ArrayNet`: its products
cost its nonzeros, and its copies (transposed, split by sign) stay small."""
SPARSE_MIN_SIZE = 50_000


def _keep(w: np.ndarray):
    if w.size >= SPARSE_MIN_SIZE and np.count_nonzero(w) <= SPARSE_DENSITY * w.size:
        from scipy.sparse import csr_array

        return csr_array(w)
    return np.ascontiguousarray(w)


def _signed(a, keep):
    """The positive (``keep=np.maximum``) or negative part of a sparse array, still sparse
    (what ``_keep(np.maximum(w, 0))`` gives, without a dense copy)."""
    part = a.copy()
    part.data = keep(part.data, 0.0)
    part.eliminate_zeros()
    return part


def _stacked(a):
    """``[a; -a]`` of a sparse array, as CSR."""
    from scipy.sparse import csr_array, vstack

    return csr_array(vstack([a, -a], format="csr"))


def dense(a) -> np.ndarray:
    """``a`` as a numpy array (rows of a sparse layer, where a product needs them dense)."""
    return a.toarray() if hasattr(a, "toarray") else a


class ArrayNet:
    """The weights of a :class:`~nsmlib.network.NetworkDefinition` as contiguous float64
    arrays, with the sign splits and stacked rows the bounds use; sparse layers (convolutions)
    as CSR arrays (:data:`SPARSE_DENSITY`).  Every product is ``dense @ W``, which both kinds
    take."""

    def __init__(self, network) -> None:
        self._network = network
        W = [np.asarray(layer.weight, dtype=DTYPE) for layer in network.layers]
        self.W = [_keep(w) for w in W]
        self.b = [np.ascontiguousarray(layer.bias, dtype=DTYPE) for layer in network.layers]
        self.WT, self.WpT, self.WnT, self.W2 = [], [], [], []
        for w, kept in zip(W, self.W, strict=True):
            if isinstance(kept, np.ndarray):
                self.WT.append(_keep(w.T))
                self.WpT.append(_keep(np.maximum(w, 0.0).T))
                self.WnT.append(_keep(np.minimum(w, 0.0).T))
                # rows W^k and -W^k stacked: one backward pass gives lower and upper bounds
                self.W2.append(_keep(np.concatenate([w, -w], 0)))
            else:  # sparse: every copy has at most its nonzeros, so it stays sparse too
                self.WT.append(kept.T.tocsr())
                self.WpT.append(_signed(kept, np.maximum).T.tocsr())
                self.WnT.append(_signed(kept, np.minimum).T.tocsr())
                self.W2.append(_stacked(kept))
        self.b2 = [np.concatenate([b, -b], 0) for b in self.b]
        # [W | b] of dense layers: one product gives a backward step's coefficients and constant
        self.Wb = [
            np.ascontiguousarray(np.concatenate([w, b[:, None]], 1))
            if isinstance(w, np.ndarray)
            else None
            for w, b in zip(self.W, self.b, strict=True)
        ]

    @property
    def network(self):
        """The :class:`~nsmlib.network.NetworkDefinition` these arrays hold (a cached one,
        :func:`array_net`, refers to it weakly)."""
        n = self._network
        return n() if isinstance(n, weakref.ref) else n

    @property
    def num_layers(self) -> int:
        return len(self.W)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """:math:`F(x)` for a batch ``(m, n)``."""
        v = x
        last = len(self.W) - 1
        for i, (wt, b) in enumerate(zip(self.WT, self.b, strict=True)):
            v = v @ wt + b
            if i < last:
                np.maximum(v, 0.0, out=v)
        return v


_CACHE: OrderedDict[int, tuple[weakref.ref, ArrayNet]] = OrderedDict()
CACHE_SIZE = 4
"""Networks whose :class:`ArrayNet` :func:`array_net` keeps (the most recently used)."""
_CACHE_LOCK = threading.Lock()


def array_net(network) -> ArrayNet:
    """The :class:`ArrayNet` of ``network``, built once per network object and reused (the
    solve's bounds, its branch-and-bound and the result's root count share it: on the
    convolutional ``metasurface-8cyl`` each build costs 0.3-0.6 s).  The cache holds the network
    weakly and at most :data:`CACHE_SIZE` of them."""
    key = id(network)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None and hit[0]() is network:
            _CACHE.move_to_end(key)
            return hit[1]
    net = ArrayNet(network)
    try:
        ref = weakref.ref(network)
    except TypeError:  # an object without weak references: not cached
        return net
    net._network = ref
    with _CACHE_LOCK:
        _CACHE[key] = (ref, net)
        _CACHE.move_to_end(key)
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return net


def _bmv(lam: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(B, R, m) x (B, m) -> (B, R)``: each batch's rows times its own vector."""
    return np.matmul(lam, v[:, :, None])[..., 0]


def _rmat(lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(B, R, m) @ (m, n) -> (B, R, n)`` as one matrix product."""
    B, R, m = lam.shape
    return (lam.reshape(B * R, m) @ w).reshape(B, R, w.shape[1])


def relaxation(lo: np.ndarray, up: np.ndarray, alpha: np.ndarray | None = None):
    r"""Slopes and intercept of the ReLU's linear bounds :math:`a_l z \le h \le a_u z + c_u`.

    Parameters
    ----------
    lo, up
        Pre-activation bounds ``(B, m)``.
    alpha
        Lower slopes of the unstable neurons ``(B, m)`` in ``[0, 1]``; ``None`` takes
        :math:`[u > -l]`.
    """
    active = (lo >= 0.0).astype(DTYPE)
    unstable = (lo < 0.0) & (up > 0.0)
    denom = np.where(unstable, up - lo, 1.0)
    slope = np.where(unstable, up / denom, active)
    c_u = np.where(unstable, -slope * lo, 0.0)
    if alpha is None:
        alpha = (up > -lo).astype(DTYPE)
    a_l = np.where(unstable, alpha, active)
    return a_l, slope, c_u


def backward(net: ArrayNet, lam, const, relax, top: int):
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
        # lam+ a_l + lam- a_u = lam a_l + lam- (a_u - a_l): the second term and lam- c_u live
        # only on neurons unstable in some box (few, on the small boxes of a deep search)
        d = a_u - a_l
        cols = np.flatnonzero(((d != 0.0) | (c_u != 0.0)).any(0))
        if 2 * cols.size > lam.shape[-1]:  # most of them: whole-width products are cheaper
            neg = np.minimum(lam, 0.0)
            const = const + _bmv(neg, c_u)
            neg *= d[:, None, :]
            lam = lam * a_l[:, None, :]
            lam += neg
        else:
            if cols.size:
                neg = np.minimum(lam[..., cols], 0.0)
                const = const + _bmv(neg, c_u[:, cols])
                neg *= d[:, None, cols]
            lam = lam * a_l[:, None, :]
            if cols.size:
                lam[..., cols] += neg
        if net.Wb[j] is not None:
            B, R, m = lam.shape
            out = (lam.reshape(B * R, m) @ net.Wb[j]).reshape(B, R, -1)
            const = const + out[..., -1]
            lam = out[..., :-1]
        else:
            const = const + lam @ net.b[j]
            lam = _rmat(lam, net.W[j])
    return lam, const


def concretise(lam_x, const, xl, xu):
    r""":math:`\min_{x \in [x_l, x_u]} \lambda^\top x + c` per row: ``(B, R)``."""
    return const + _bmv(np.maximum(lam_x, 0.0), xl) + _bmv(np.minimum(lam_x, 0.0), xu)


@dataclass(frozen=True)
class ArrayRows:
    """Linear design rows :math:`r^{lo} \\le A x \\le r^{up}` as arrays: ``A`` ``(m, n)``,
    ``lo``/``up`` ``(m,)`` (infinite where a side is open)."""

    A: np.ndarray
    lo: np.ndarray
    up: np.ndarray

    @classmethod
    def of(cls, rows) -> ArrayRows | None:
        """From a :class:`nsmlib.design.rows.LinearRows` (``None`` when it has no rows)."""
        if rows is None or not rows.m:
            return None
        return cls(*(np.asarray(v, dtype=DTYPE) for v in (rows.A, rows.lo, rows.up)))


def dual_value(lam, const, mu, rows: ArrayRows, xl, xu):
    r"""The Lagrangian bound :math:`\min_{x \in [l, u]} (\lambda + A^\top \mu)^\top x + c
    - \sum_r (\mu_r^+ r^{up}_r - \mu_r^- r^{lo}_r)`, broadcast over leading axes (``lam``
    ``(..., n)``, ``mu`` ``(..., m)``, ``xl``/``xu`` broadcastable to ``lam``)."""
    lam_mu = lam + mu @ rows.A
    rup = np.where(np.isfinite(rows.up), rows.up, 0.0)
    rlo = np.where(np.isfinite(rows.lo), rows.lo, 0.0)
    shift = (np.maximum(mu, 0.0) * rup).sum(-1) + (np.minimum(mu, 0.0) * rlo).sum(-1)
    return (
        const
        + (np.maximum(lam_mu, 0.0) * xl).sum(-1)
        + (np.minimum(lam_mu, 0.0) * xu).sum(-1)
        - shift
    )


def _row_maximiser(base, a, rlo: float, rup: float, xl, xu) -> np.ndarray:
    r"""The exact maximiser over :math:`\mu` of the bound with one row's multiplier ``(N,)``.

    With :math:`\lambda' = \text{base} + \mu a`, the bound's slope in :math:`\mu` starts at
    :math:`\max_{x \in \text{box}} a^\top x - r^{lo}` and drops by :math:`|a_i| (u_i - l_i)` at
    each breakpoint :math:`-\text{base}_i / a_i` and by :math:`r^{up} - r^{lo}` at 0; the
    maximum is at the first breakpoint after which the slope is :math:`\le 0` (sorted,
    cumulated)."""
    nz = a != 0
    an = a[nz]
    N = base.shape[0]
    zero = np.zeros((N, 1))
    beta = np.concatenate([-base[:, nz] / an, zero], axis=1)
    drop = np.concatenate([np.abs(an) * (xu[:, nz] - xl[:, nz]), zero], axis=1)
    order = np.argsort(beta, axis=1)
    beta = np.take_along_axis(beta, order, 1)
    drop = np.take_along_axis(drop, order, 1)
    smax = np.maximum(an * xl[:, nz], an * xu[:, nz]).sum(-1, keepdims=True)
    after = smax - np.cumsum(drop, axis=1)  # slope of the box part just after each breakpoint
    slope = after - np.where(beta >= 0, rup, rlo)  # +-inf where a side is open: never nan
    stop = slope <= 0
    rows = np.arange(N)
    first = np.where(stop.any(axis=1), stop.argmax(axis=1), beta.shape[1] - 1)
    mu = beta[rows, first]
    # a flat top (slope exactly 0 after the breakpoint): take the middle of the maximisers,
    # whose coefficients rank the inputs best for branching
    nxt = np.minimum(first + 1, beta.shape[1] - 1)
    flat = np.abs(slope[rows, first]) <= 1e-12 * (1.0 + np.abs(smax[:, 0]))
    mu = np.where(flat, 0.5 * (mu + beta[rows, nxt]), mu)
    if not np.isfinite(rup):
        mu = np.minimum(mu, 0.0)
    if not np.isfinite(rlo):
        mu = np.maximum(mu, 0.0)
    return mu


def row_multipliers(lam, const, rows: ArrayRows, xl, xu, sweeps: int = 3) -> np.ndarray:
    r"""Multipliers :math:`\mu` ``(N, m)`` of the Lagrangian bound of ``N`` linear functions
    (``lam`` ``(N, n)``, ``const`` ``(N,)``, boxes ``xl``/``xu`` ``(N, n)``).

    The bound as a function of one :math:`\mu_r` is concave and piecewise linear, so each row
    is maximised exactly in turn (:func:`_row_maximiser`); one row (a fixed total) needs one
    pass and gives the exact LP value over the box and the row, several rows ``sweeps``
    passes of coordinate ascent (every iterate a valid bound)."""
    N, m = lam.shape[0], rows.A.shape[0]
    mu = np.zeros((N, m))
    lo_r, up_r = rows.lo.tolist(), rows.up.tolist()
    for _ in range(sweeps if m > 1 else 1):
        for r in range(m):
            a = rows.A[r]
            if not (a != 0).any():
                continue
            base = lam + mu @ rows.A - mu[:, r : r + 1] * a  # without row r's own term
            mu[:, r] = _row_maximiser(base, a, lo_r[r], up_r[r], xl, xu)
    return mu


def concretise_rows(lam_x, const, xl, xu, rows: ArrayRows | None):
    r""":func:`concretise` over the box and the rows: ``(value (B, R), coefficients (B, R, n))``,
    the coefficients including the multipliers' :math:`A^\top \mu`."""
    if rows is None:
        return concretise(lam_x, const, xl, xu), lam_x
    B, R, n = lam_x.shape
    flat = lam_x.reshape(B * R, n)
    xl_f = np.broadcast_to(xl[:, None, :], (B, R, n)).reshape(B * R, n)
    xu_f = np.broadcast_to(xu[:, None, :], (B, R, n)).reshape(B * R, n)
    mu = row_multipliers(flat, const.reshape(B * R), rows, xl_f, xu_f).reshape(B, R, -1)
    val = dual_value(lam_x, const, mu, rows, xl[:, None, :], xu[:, None, :])
    return val, lam_x + mu @ rows.A


@dataclass
class LayerBounds:
    """Pre-activation bounds of the ReLU layers (and optionally the output) for a batch.

    Attributes
    ----------
    lower, upper
        One ``(B, m_k)`` array per layer bounded.
    n_relu
        How many of them are ReLU layers (the first ``n_relu``).
    batch
        ``B``, the number of boxes (also when no layer was bounded: an affine network).
    empty
        ``(B,)``: boxes whose fixed ReLU phases (``phases`` of :func:`layer_bounds`) cannot
        hold anywhere in them (a neuron fixed active whose upper bound is negative, or fixed
        inactive with a positive lower bound); ``None`` without phases.
    """

    lower: list[np.ndarray]
    upper: list[np.ndarray]
    n_relu: int
    batch: int
    empty: np.ndarray | None = None

    def unstable(self) -> np.ndarray:
        """Number of unstable ReLUs per box, ``(B,)``."""
        count = np.zeros(self.batch, dtype=np.int64)
        for lo, up in zip(self.lower[: self.n_relu], self.upper[: self.n_relu], strict=True):
            count += ((lo < 0) & (up > 0)).sum(-1)
        return count


def layer_bounds(
    net: ArrayNet,
    xl: np.ndarray,
    xu: np.ndarray,
    prior: tuple[list[np.ndarray], list[np.ndarray]] | None = None,
    output: bool = False,
    crown: bool = True,
    design_rows: ArrayRows | None = None,
    phases: list[np.ndarray] | None = None,
    deadline: float | None = None,
) -> LayerBounds:
    r"""CROWN bounds of every ReLU layer's pre-activation on each box, intersected with interval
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
    phases
        Fixed ReLU phases (the branch-and-bound's ReLU splits), one ``(B, m_k)`` int8 array per
        ReLU layer: ``+1`` restricts the box to :math:`z_i \ge 0` (the lower bound becomes
        :math:`\max(l_i, 0)`, the neuron the identity), ``-1`` to :math:`z_i \le 0` (upper
        bound :math:`\min(u_i, 0)`, the neuron zero), ``0`` leaves it free.  The bounds then
        hold on the box's points where the phases hold.
    deadline
        A :func:`time.perf_counter` time after which the remaining layers get interval
        bounds only (sound, looser; the bounds of a solve's time-limited bound phase).
    """
    xl = np.asarray(xl, dtype=DTYPE)
    xu = np.asarray(xu, dtype=DTYPE)
    n_layers = net.num_layers
    last = n_layers if output else n_layers - 1
    B = xl.shape[0]
    lows: list[np.ndarray] = []
    ups: list[np.ndarray] = []
    relax = []
    empty = np.zeros(B, dtype=bool)
    for k in range(last):
        if k == 0:
            lo = xl @ net.WpT[0] + xu @ net.WnT[0] + net.b[0]
            up = xu @ net.WpT[0] + xl @ net.WnT[0] + net.b[0]
            if design_rows is not None:
                m = net.W[0].shape[0]
                val, _ = concretise_rows(
                    np.broadcast_to(dense(net.W2[0]), (B, *net.W2[0].shape)),
                    np.broadcast_to(net.b2[0], (B, 2 * m)),
                    xl,
                    xu,
                    design_rows,
                )
                lo, up = np.maximum(lo, val[:, :m]), np.minimum(up, -val[:, m:])
        else:
            hl, hu = np.maximum(lows[k - 1], 0.0), np.maximum(ups[k - 1], 0.0)
            lo = hl @ net.WpT[k] + hu @ net.WnT[k] + net.b[k]
            up = hu @ net.WpT[k] + hl @ net.WnT[k] + net.b[k]
            if prior is not None and k < len(prior[0]):
                lo = np.maximum(lo, prior[0][k])
                up = np.minimum(up, prior[1][k])
            # CROWN only where interval bounds leave the neuron unstable (the output: all rows),
            # so that a box's bounds do not depend on the other boxes of its batch
            need = (lo < 0) & (up > 0) if k < n_layers - 1 else np.ones(lo.shape, dtype=bool)
            rows = np.flatnonzero(need.any(0))
            if deadline is not None and crown and time.perf_counter() >= deadline:
                crown = False  # out of time: interval bounds from here on
            if crown and rows.size:
                m = net.W[k].shape[0]
                r = rows.size
                both = np.concatenate([rows, rows + m])
                lam = np.broadcast_to(dense(net.W2[k][both]), (B, 2 * r, net.W[k].shape[1]))
                const = np.broadcast_to(net.b2[k][both], (B, 2 * r))
                lam_x, const = backward(net, lam, const, relax, k - 1)
                val, _ = concretise_rows(lam_x, const, xl, xu, design_rows)
                sel = need[:, rows]
                lo[:, rows] = np.where(sel, np.maximum(lo[:, rows], val[:, :r]), lo[:, rows])
                up[:, rows] = np.where(sel, np.minimum(up[:, rows], -val[:, r:]), up[:, rows])
        if k == 0 and prior is not None:
            lo = np.maximum(lo, prior[0][0])
            up = np.minimum(up, prior[1][0])
        if phases is not None and k < n_layers - 1:
            ph = phases[k]
            lo = np.where(ph > 0, np.maximum(lo, 0.0), lo)
            up = np.where(ph < 0, np.minimum(up, 0.0), up)
            empty |= (lo > up + 1e-9 * (1.0 + np.abs(lo))).any(-1)
        up = np.maximum(up, lo)  # rounding can cross them on a point box
        lows.append(lo)
        ups.append(up)
        if k < n_layers - 1:
            relax.append(relaxation(lo, up))
    return LayerBounds(lows, ups, n_layers - 1, int(B), empty if phases is not None else None)


def crown_bounds(network, lower, upper, time_budget: float | None = None, **_) -> NetworkBounds:
    """Sound pre-activation bounds of every layer (the output included) by CROWN; with a
    ``time_budget`` (seconds), the layers reached after it get interval bounds only
    (``info["complete"]`` says whether every layer got CROWN's)."""
    t0 = time.perf_counter()
    lo, up = check_box(network, lower, upper)
    deadline = None if time_budget is None else t0 + float(time_budget)
    net = array_net(network)
    b = layer_bounds(net, lo[None], up[None], output=True, deadline=deadline)
    complete = deadline is None or time.perf_counter() < deadline
    lows = [np.array(t[0], dtype=np.float64) for t in b.lower]
    ups = [np.array(t[0], dtype=np.float64) for t in b.upper]
    return NetworkBounds(
        lows, ups, lo, up, method="crown", seconds=time.perf_counter() - t0,
        info={"complete": bool(complete)},
    )  # fmt: skip
