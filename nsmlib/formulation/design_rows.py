r"""Design constraints as rows and columns of the MILP, for one or several targets.

For targets :math:`t^1, \dots, t^k` the program holds one copy of the network per target (its own
design :math:`x^j`, ReLU variables and slacks) and the objective :math:`\sum_j \|F(x^j) -
t^j\|_1`; the copies are coupled only through the design constraints:

.. math::

    \text{selection:}\quad & \underline x_i q_i \le x^j_i \le \overline x_i q_i,\quad
        \textstyle\sum_i q_i \le D,\quad q \in \{0,1\}^n \text{ (shared by all copies)} \\
    \text{grid:}\quad & x^j_i = \underline x_i q_i + s_i k^j_i,\quad
        0 \le k^j_i \le K_i q_i,\ k^j_i \in \mathbb{Z}
        \quad (q_i \equiv 1 \text{ without selection}) \\
    \text{linear:}\quad & \textstyle\sum_i x^j_i = S,\quad A_{ub} x^j \le b_{ub},\quad
        A_{eq} x^j = b_{eq},\quad x^j_i = v_i \text{ (fixed)}.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from nsmlib.formulation.matrix import MilpMatrices, MilpSize, build_milp


@dataclass
class InverseMilp(MilpSize):
    """The MILP of an inverse problem: network copies plus design columns and rows.

    ``copies[j]`` is the :class:`MilpMatrices` of target ``j`` with its column indices already
    shifted into the global column space; ``q_cols`` are the selection binaries (``-1`` where
    absent), ``k_cols[j]`` the grid integers of copy ``j`` (``-1`` for continuous inputs).
    """

    c: np.ndarray
    A: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integrality: np.ndarray
    copies: list[MilpMatrices]
    q_cols: np.ndarray
    k_cols: list[np.ndarray]
    row_kinds: list[tuple[str, int, int]] = field(default_factory=list)
    design_rows_start: int = 0
    offset: float = 0.0

    @property
    def x_cols(self) -> np.ndarray:
        """Design columns, ``(k, n)``."""
        return np.array([m.x_cols for m in self.copies])

    @property
    def y_cols(self) -> np.ndarray:
        """Network output columns, ``(k, K)``."""
        return np.array([m.y_cols for m in self.copies])

    def point(self, network, xs: np.ndarray, targets: np.ndarray, space) -> np.ndarray:
        """The full column vector for designs ``xs`` (one row per target)."""
        col = np.zeros(self.num_cols)
        xs = np.atleast_2d(xs)
        for m, x, t in zip(self.copies, xs, targets, strict=True):
            local = _local_point(m, network, x, t)
            col[m.global_cols] = local
        if (self.q_cols >= 0).any():
            q = (np.abs(xs) > 1e-12).any(axis=0).astype(float)
            col[self.q_cols[self.q_cols >= 0]] = q[self.q_cols >= 0]
        steps = space.steps
        for j, kc in enumerate(self.k_cols):
            g = kc >= 0
            if g.any():
                col[kc[g]] = np.round(
                    (xs[j, g] - space.lower[g] * (np.abs(xs[j, g]) > 1e-12)) / steps[g]
                )
        return col


def _local_point(m: MilpMatrices, network, x, t) -> np.ndarray:
    shifted = (m.x_cols, m.h_cols, m.z_cols, m.y_cols, m.e_cols)
    m.x_cols, m.h_cols, m.z_cols, m.y_cols, m.e_cols = m.local
    try:
        return m.point(network, x, t)
    finally:
        m.x_cols, m.h_cols, m.z_cols, m.y_cols, m.e_cols = shifted


def _shift(m: MilpMatrices, offset: int) -> MilpMatrices:
    def sh(a):
        return np.where(a >= 0, a + offset, -1)

    m.local = (m.x_cols, m.h_cols, m.z_cols, m.y_cols, m.e_cols)
    m.global_cols = np.arange(offset, offset + m.num_cols)
    m.x_cols = sh(m.x_cols)
    m.h_cols = [sh(h) for h in m.h_cols]
    m.z_cols = [sh(z) for z in m.z_cols]
    m.y_cols = sh(m.y_cols)
    m.e_cols = sh(m.e_cols)
    return m


class RowBuilder:
    """Columns and rows appended to a MILP whose first ``ncols`` columns exist already."""

    def __init__(self, ncols: int) -> None:
        self.ncols = ncols
        self.lo: list[float] = []
        self.up: list[float] = []
        self.integ: list[int] = []
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []
        self.rlo: list[float] = []
        self.rup: list[float] = []
        self.kinds: list[tuple[str, int, int]] = []

    def col(self, lo: float, up: float, integer: bool) -> int:
        self.lo.append(lo)
        self.up.append(up)
        self.integ.append(1 if integer else 0)
        self.ncols += 1
        return self.ncols - 1

    def row(self, entries: list[tuple[int, float]], lo: float, up: float) -> None:
        i = len(self.rlo)
        for c, v in entries:
            if v != 0:
                self.r.append(i)
                self.c.append(c)
                self.v.append(v)
        self.rlo.append(lo)
        self.rup.append(up)

    def kind(self, name: str, start: int) -> None:
        if len(self.rlo) > start:
            self.kinds.append((name, start, len(self.rlo)))


def add_design_rows(
    b: RowBuilder, x_cols: np.ndarray, space
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Add design columns and rows for the designs in ``x_cols`` (``(k, n)``)."""
    n = space.n
    lo, up = space.lower, space.upper
    q = np.full(n, -1)
    if space.select is not None:
        q = np.array([b.col(0.0, 1.0, True) for _ in range(n)])
        for i, v in space.fixed.items():
            if v != 0:
                b.lo[q[i] - (b.ncols - len(b.lo))] = 1.0
        s = len(b.rlo)
        for xc in x_cols:
            for i in range(n):
                b.row([(xc[i], 1.0), (q[i], -up[i])], -np.inf, 0.0)
                b.row([(xc[i], 1.0), (q[i], -lo[i])], 0.0, np.inf)
        b.kind("select_link", s)
        s = len(b.rlo)
        b.row([(qi, 1.0) for qi in q], -np.inf, float(space.select))
        b.kind("select_count", s)
    ks: list[np.ndarray] = []
    steps = space.steps
    s = len(b.rlo)
    for xc in x_cols:
        k = np.full(n, -1)
        if space.grid is not None:
            for i in np.flatnonzero(space.grid > 0):
                k[i] = b.col(0.0, float(space.grid[i]), True)
                if q[i] >= 0:
                    b.row([(xc[i], 1.0), (k[i], -steps[i]), (q[i], -lo[i])], 0.0, 0.0)
                    b.row([(k[i], 1.0), (q[i], -float(space.grid[i]))], -np.inf, 0.0)
                else:
                    b.row([(xc[i], 1.0), (k[i], -steps[i])], lo[i], lo[i])
        ks.append(k)
    b.kind("grid", s)
    A, rlo, rup, _ = space.linear_rows()
    s = len(b.rlo)
    for xc in x_cols:
        for a, l_, u_ in zip(A, rlo, rup, strict=True):
            b.row([(xc[i], a[i]) for i in range(n)], float(l_), float(u_))
    b.kind("linear", s)
    return q, ks


def design_only_milp(space):
    """The design constraints alone, over ``x`` (and ``q``, ``k``): a feasibility MILP."""
    n = space.n
    lo, up = space.bound_box()
    b = RowBuilder(0)
    x = np.array([b.col(float(lo[i]), float(up[i]), False) for i in range(n)])
    add_design_rows(b, x[None, :], space)
    A = sp.csr_matrix((b.v, (b.r, b.c)), shape=(len(b.rlo), b.ncols))
    return (
        np.zeros(b.ncols),
        A,
        np.array(b.rlo),
        np.array(b.rup),
        np.array(b.lo),
        np.array(b.up),
        np.array(b.integ, dtype=np.int8),
    )


def build_inverse_milp(network, bounds, targets: np.ndarray, space) -> InverseMilp:
    """Network copies (one per target) plus the design constraints of ``space``."""
    targets = np.atleast_2d(targets)
    copies: list[MilpMatrices] = []
    offset = 0
    for t in targets:
        m = build_milp(network, bounds, target=t)
        copies.append(_shift(m, offset))
        offset += m.num_cols
    if len(copies) == 1:
        A = copies[0].A
    else:
        A = sp.block_diag([m.A for m in copies], format="csr")
    b = RowBuilder(offset)
    x_cols = np.array([m.x_cols for m in copies])
    q, ks = add_design_rows(b, x_cols, space)
    extra = b.ncols - offset
    col_lower = np.concatenate([m.col_lower for m in copies] + [np.array(b.lo, dtype=float)])
    col_upper = np.concatenate([m.col_upper for m in copies] + [np.array(b.up, dtype=float)])
    for m in copies:
        for i, v in space.fixed.items():
            col_lower[m.x_cols[i]] = col_upper[m.x_cols[i]] = v
    D = sp.csr_matrix((b.v, (b.r, b.c)), shape=(len(b.rlo), b.ncols))
    A = sp.vstack([sp.hstack([A, sp.csr_matrix((A.shape[0], extra))]), D], format="csr")
    kinds = []
    start = 0
    for j, m in enumerate(copies):
        for kind, s, e in m.row_kinds:
            kinds.append((kind if len(copies) == 1 else f"copy{j}.{kind}", s + start, e + start))
        start += m.num_rows
    design_start = start
    kinds += [(kind, s + start, e + start) for kind, s, e in b.kinds]
    return InverseMilp(
        c=np.concatenate([m.c for m in copies] + [np.zeros(extra)]),
        A=A,
        row_lower=np.concatenate([m.row_lower for m in copies] + [np.array(b.rlo, dtype=float)]),
        row_upper=np.concatenate([m.row_upper for m in copies] + [np.array(b.rup, dtype=float)]),
        col_lower=col_lower,
        col_upper=col_upper,
        integrality=np.concatenate(
            [m.integrality for m in copies] + [np.array(b.integ, dtype=np.int8)]
        ),
        copies=copies,
        q_cols=q,
        k_cols=ks,
        row_kinds=kinds,
        design_rows_start=design_start,
    )
