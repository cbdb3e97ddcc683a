r"""The big-M mixed-integer program of a ReLU network, as sparse matrices.

Columns are the design :math:`x \in [\underline x, \overline x]`, one output :math:`h_j` per ReLU
that is not stably inactive, one binary :math:`z_j` per unstable ReLU, the network outputs
:math:`y`, and one slack :math:`e_k` per output.  With pre-activation bounds
:math:`l_j \le a_j = W_j v + b_j \le u_j` (:math:`v` the previous layer's outputs):

.. math::

    \text{stably active } (l_j \ge 0):\quad & h_j = W_j v + b_j \\
    \text{stably inactive } (u_j \le 0):\quad & h_j = 0 \text{ (no column)} \\
    \text{unstable}:\quad & h_j \ge W_j v + b_j,\quad h_j \le W_j v + b_j - l_j (1 - z_j),\quad
        h_j \le u_j z_j,\quad h_j \ge 0,\ z_j \in \{0, 1\} \\
    \text{output}:\quad & y = W^L v + b^L,\quad e \ge y - t,\quad e \ge t - y

and the objective :math:`\min \sum_k e_k = \|F(x) - t\|_1`.  Relaxing :math:`z_j \in [0, 1]`
gives the LP relaxation, whose projection is the triangle relaxation of each ReLU; the bound
tighteners use exactly this.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from nsmlib.errors import DimensionError

INF = np.inf


class MilpSize:
    """Sizes of a MILP held as ``c``, ``A`` and ``integrality`` (shared by every MILP form)."""

    @property
    def num_cols(self) -> int:
        return int(self.c.size)

    @property
    def num_rows(self) -> int:
        return int(self.A.shape[0])

    @property
    def num_binaries(self) -> int:
        return int(self.integrality.sum())


@dataclass
class MilpMatrices(MilpSize):
    """A mixed-integer program ``min c.x + offset`` s.t. ``row_lower <= A x <= row_upper``,
    ``col_lower <= x <= col_upper``, ``x_j`` integer where ``integrality[j] == 1``.

    The index arrays say which column holds what: ``x_cols`` the design, ``h_cols[l][j]`` the
    output of ReLU ``j`` of layer ``l`` (``-1`` if stably inactive), ``z_cols[l][j]`` its binary
    (``-1`` if stable), ``y_cols`` the network outputs and ``e_cols`` the L1 slacks.
    """

    c: np.ndarray
    A: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integrality: np.ndarray
    x_cols: np.ndarray
    h_cols: list[np.ndarray]
    z_cols: list[np.ndarray]
    y_cols: np.ndarray
    e_cols: np.ndarray
    offset: float = 0.0
    row_kinds: list[tuple[str, int, int]] = field(default_factory=list)

    def point(self, network, x: np.ndarray, target: np.ndarray | None = None) -> np.ndarray:
        """The full column vector for design ``x`` (hidden outputs, phases, outputs, slacks)."""
        x = np.asarray(x, dtype=np.float64)
        col = np.zeros(self.num_cols)
        col[self.x_cols] = x
        pre = network.pre_activations(x.reshape(1, -1))
        for l in range(len(self.h_cols)):
            a = pre[l][0]
            keep = self.h_cols[l] >= 0
            col[self.h_cols[l][keep]] = np.maximum(a[keep], 0.0)
            unst = self.z_cols[l] >= 0
            col[self.z_cols[l][unst]] = (a[unst] > 0).astype(float)
        if self.y_cols.size:
            col[self.y_cols] = pre[-1][0]
        if self.e_cols.size and target is not None:
            col[self.e_cols] = np.abs(pre[-1][0] - target)
        return col


class _Rows:
    """Accumulates COO triplets and row bounds."""

    def __init__(self) -> None:
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.up: list[np.ndarray] = []
        self.n = 0
        self.kinds: list[tuple[str, int, int]] = []

    def alloc(self, m: int, lo, up, kind: str) -> np.ndarray:
        """Allocate ``m`` rows with bounds ``lo <= . <= up``; entries come later."""
        rows = np.arange(self.n, self.n + m)
        self.lo.append(np.broadcast_to(np.asarray(lo, dtype=float), (m,)))
        self.up.append(np.broadcast_to(np.asarray(up, dtype=float), (m,)))
        self.kinds.append((kind, self.n, self.n + m))
        self.n += m
        return rows

    def add_block(self, coef: np.ndarray, cols: np.ndarray, lo, up, kind: str) -> np.ndarray:
        """Rows ``lo <= coef @ col[cols] <= up``; coef is dense ``(m, len(cols))``."""
        rows = self.alloc(coef.shape[0], lo, up, kind)
        rr, cc = np.nonzero(coef)
        self.add_entries(rows[rr], cols[cc], coef[rr, cc])
        return rows

    def add_entries(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray) -> None:
        self.r.append(np.asarray(rows))
        self.c.append(np.asarray(cols))
        self.v.append(np.asarray(vals, dtype=float))

    def matrix(self, ncols: int) -> sp.csr_matrix:
        if not self.r:
            return sp.csr_matrix((0, ncols))
        return sp.csr_matrix(
            (np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
            shape=(self.n, ncols),
        )


def build_milp(
    network,
    bounds,
    target: np.ndarray | None = None,
    upto_layer: int | None = None,
    relax: bool = False,
    output_weights: np.ndarray | None = None,
) -> MilpMatrices:
    """Sparse matrices of the big-M MILP (or its LP relaxation) of ``network``.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    bounds
        :class:`~nsmlib.bounds.NetworkBounds` for the design box.
    target
        The target :math:`t`; with it the output layer and the L1 objective are added.
    upto_layer
        Encode only ReLU layers ``0 .. upto_layer-1`` (no output, no objective): the relaxation the
        bound tighteners optimise over.
    relax
        Mark the binaries continuous (the LP relaxation).
    output_weights
        Optional nonnegative weight per output in the objective :math:`\\sum_k w_k e_k`.
    """
    n_hidden = len(network.layers) - 1
    stop = n_hidden if upto_layer is None else upto_layer
    rows = _Rows()
    cols = _Cols(bounds.input_lower, bounds.input_upper, network.input_size, relax)
    x_cols = np.arange(network.input_size)
    v_cols = x_cols  # column of each entry of the running vector v, -1 where v_j == 0
    h_cols, z_cols = [], []
    for l in range(stop):
        h, z = _add_relu_layer(
            rows, cols, network.layers[l], bounds.lower[l], bounds.upper[l], v_cols, l
        )
        h_cols.append(h)
        z_cols.append(z)
        v_cols = h

    y_cols = np.zeros(0, dtype=int)
    e_cols = np.zeros(0, dtype=int)
    c_parts = None
    if upto_layer is None and target is not None:
        y_cols, e_cols, weights = _add_l1_output(
            rows, cols, network, bounds, target, v_cols, output_weights
        )
        c_parts = (e_cols, weights)

    c = np.zeros(cols.n)
    if c_parts is not None:
        c[c_parts[0]] = c_parts[1]
    return MilpMatrices(
        c=c,
        A=rows.matrix(cols.n),
        row_lower=np.concatenate(rows.lo) if rows.lo else np.zeros(0),
        row_upper=np.concatenate(rows.up) if rows.up else np.zeros(0),
        col_lower=np.concatenate(cols.lo),
        col_upper=np.concatenate(cols.up),
        integrality=np.concatenate(cols.integ),
        x_cols=x_cols,
        h_cols=h_cols,
        z_cols=z_cols,
        y_cols=y_cols,
        e_cols=e_cols,
        row_kinds=rows.kinds,
    )


class _Cols:
    """Columns being allocated: their bounds and integrality, ``n`` of them so far (the
    inputs first); with ``relax`` no column is integer."""

    def __init__(self, input_lower, input_upper, n_inputs: int, relax: bool) -> None:
        self.lo: list[np.ndarray] = [input_lower]
        self.up: list[np.ndarray] = [input_upper]
        self.integ: list[np.ndarray] = [np.zeros(n_inputs, dtype=np.int8)]
        self.n = n_inputs
        self.relax = relax

    def new(self, k: int, lo, up, integer: bool) -> np.ndarray:
        """``k`` new columns with bounds ``lo <= . <= up``; their indices."""
        idx = np.arange(self.n, self.n + k)
        self.n += k
        self.lo.append(np.broadcast_to(np.asarray(lo, float), (k,)).copy())
        self.up.append(np.broadcast_to(np.asarray(up, float), (k,)).copy())
        self.integ.append(np.full(k, 1 if integer and not self.relax else 0, dtype=np.int8))
        return idx


def _add_relu_layer(
    rows: _Rows,
    cols: _Cols,
    layer,
    lo: np.ndarray,
    up: np.ndarray,
    v_cols: np.ndarray,
    l: int,
) -> tuple[np.ndarray, np.ndarray]:
    r"""The rows of ReLU layer ``l``, :math:`h = \max(Wv + b, 0)` with pre-activation bounds
    ``lo``, ``up``: an equality for a stably active neuron, the big-M rows with a binary
    :math:`z` for an unstable one, nothing for a stably inactive one.  Returns the columns of
    ``h`` and ``z`` (``-1`` where there is none)."""
    keep = v_cols >= 0
    kc = v_cols[keep]
    w = layer.weight[:, keep]
    b = layer.bias
    act = np.flatnonzero(lo >= 0)
    uns = np.flatnonzero((lo < 0) & (up > 0))
    h = np.full(layer.out_features, -1)
    z = np.full(layer.out_features, -1)
    if act.size:
        h[act] = cols.new(act.size, lo[act], up[act], False)
        # h - W v = b
        r = rows.add_block(-w[act], kc, b[act], b[act], f"relu_active[{l}]")
        rows.add_entries(r, h[act], np.ones(act.size))
    if uns.size:
        h[uns] = cols.new(uns.size, 0.0, up[uns], False)
        z[uns] = cols.new(uns.size, 0.0, 1.0, True)
        # h - W v >= b
        r = rows.add_block(-w[uns], kc, b[uns], INF, f"relu_lower[{l}]")
        rows.add_entries(r, h[uns], np.ones(uns.size))
        # h - W v - l z <= b - l
        r = rows.add_block(-w[uns], kc, -INF, b[uns] - lo[uns], f"relu_upper[{l}]")
        rows.add_entries(r, h[uns], np.ones(uns.size))
        rows.add_entries(r, z[uns], -lo[uns])
        # h - u z <= 0
        r = rows.alloc(uns.size, -INF, 0.0, f"relu_on[{l}]")
        rows.add_entries(r, h[uns], np.ones(uns.size))
        rows.add_entries(r, z[uns], -up[uns])
    return h, z


def _add_l1_output(
    rows: _Rows,
    cols: _Cols,
    network,
    bounds,
    target,
    v_cols: np.ndarray,
    output_weights: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The output layer :math:`y = Wv + b` and the L1 error :math:`e \ge |y - t|`:
    ``(y columns, e columns, objective weights of e)``; :class:`DimensionError` for a target
    of the wrong size."""
    out = network.layers[-1]
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    if t.size != out.out_features:
        raise DimensionError(
            f"target has {t.size} entries but the network has {out.out_features} outputs"
        )
    keep = v_cols >= 0
    kc = v_cols[keep]
    w = out.weight[:, keep]
    k = out.out_features
    lo_out, up_out = bounds.lower[-1], bounds.upper[-1]
    y_cols = cols.new(k, lo_out, up_out, False)
    r = rows.add_block(-w, kc, out.bias, out.bias, "output")
    rows.add_entries(r, y_cols, np.ones(k))
    e_up = np.maximum(up_out - t, t - lo_out)
    e_cols = cols.new(k, 0.0, np.maximum(e_up, 0.0), False)
    eye = np.eye(k)
    # e - y >= -t ; e + y >= t
    r = rows.add_block(eye, e_cols, -t, INF, "l1_above")
    rows.add_entries(r, y_cols, -np.ones(k))
    r = rows.add_block(eye, e_cols, t, INF, "l1_below")
    rows.add_entries(r, y_cols, np.ones(k))
    weights = np.ones(k) if output_weights is None else np.asarray(output_weights, float)
    return y_cols, e_cols, weights


def layer_expression(network, milp: MilpMatrices, layer: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """``(M, m)`` with the pre-activation of ``layer`` equal to ``M @ columns + m``."""
    v_cols = milp.x_cols if layer == 0 else milp.h_cols[layer - 1]
    keep = v_cols >= 0
    w = network.layers[layer].weight[:, keep]
    rr, cc = np.nonzero(w)
    M = sp.csr_matrix((w[rr, cc], (rr, v_cols[keep][cc])), shape=(w.shape[0], milp.num_cols))
    return M, network.layers[layer].bias.copy()
