r"""The worst case's MILP as matrices (:mod:`nsmlib.methods.worst` states it).

The inversion's network rows (:func:`nsmlib.formulation.matrix.build_milp`, bounds computed on
the perturbation box :math:`B`) with the objective negated (HiGHS minimises), plus

* two rows per output whose sign the bounds leave open, pinning :math:`e_k = |y_k - t_k|` with
  a sign binary :math:`s_k` and :math:`M_k = 2 \max(|\underline y_k - t_k|,
  |\overline y_k - t_k|)`; one row :math:`e_k = \pm (y_k - t_k)` per output of fixed sign;
* one integer column :math:`k_i` and one row :math:`x_i - s_i k_i = o_i` per gridded input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from nsmlib.bounds import compute_bounds
from nsmlib.formulation.matrix import build_milp
from nsmlib.solvers.highs import solve_highs


def _sign_rows(m, free, M, t, y_lo) -> tuple:
    """The rows pinning :math:`e_k = |y_k - t_k|` and the sign binaries' columns."""
    ncol = m.num_cols
    s_cols = np.arange(ncol, ncol + free.size)
    rows, cols, vals, rlo, rup = [], [], [], [], []
    r = 0
    for idx, kk in enumerate(free):
        e, y, s = m.e_cols[kk], m.y_cols[kk], s_cols[idx]
        # e - y + M s <= M - t  (e <= y - t + M (1 - s))
        rows += [r, r, r]
        cols += [e, y, s]
        vals += [1.0, -1.0, M[kk]]
        rlo.append(-np.inf)
        rup.append(M[kk] - t[kk])
        r += 1
        # e + y - M s <= t  (e <= t - y + M s)
        rows += [r, r, r]
        cols += [e, y, s]
        vals += [1.0, 1.0, -M[kk]]
        rlo.append(-np.inf)
        rup.append(t[kk])
        r += 1
    fixed = np.setdiff1d(np.arange(t.size), free)
    for kk in fixed:
        e, y = m.e_cols[kk], m.y_cols[kk]
        sign = 1.0 if y_lo[kk] >= 0 else -1.0  # e = sign (y - t)
        rows += [r, r]
        cols += [e, y]
        vals += [1.0, -sign]
        rlo.append(-np.inf)
        rup.append(-sign * t[kk])
        r += 1
    return rows, cols, vals, rlo, rup, r


def _grid_rows(m, box, first_col: int, first_row: int) -> tuple:
    r"""Integer columns :math:`k_i` and rows :math:`x_i - s_i k_i = o_i` of the gridded inputs."""
    g = np.flatnonzero(box.steps > 0)
    k_lo = np.round((box.lower[g] - box.origin[g]) / box.steps[g])
    k_up = np.round((box.upper[g] - box.origin[g]) / box.steps[g])
    k_cols = first_col + np.arange(g.size)
    r = first_row + np.arange(g.size)
    rows = np.concatenate([r, r]).tolist()
    cols = np.concatenate([m.x_cols[g], k_cols]).tolist()
    vals = np.concatenate([np.ones(g.size), -box.steps[g]]).tolist()
    rhs = box.origin[g].tolist()
    return rows, cols, vals, rhs, k_lo, k_up


@dataclass
class WorstMilp:
    """The worst-case MILP: ``min c x`` over ``row_lower <= A x <= row_upper`` and the column
    bounds, integrality per column; ``inner`` is the network's MILP it extends."""

    problem: object
    inner: object
    free: np.ndarray
    c: np.ndarray
    A: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integrality: np.ndarray

    @property
    def x_cols(self) -> np.ndarray:
        return self.inner.x_cols

    @property
    def binaries(self) -> int:
        """Integer columns (ReLU phases, output signs, grid steps)."""
        return int(self.integrality.sum())

    def point(self, start: np.ndarray) -> np.ndarray:
        """The column vector of the design ``start`` (a feasible MIP start)."""
        net, t, box = self.problem.network, self.problem.target, self.problem.box
        d = net.forward(start) - t
        g = box.steps > 0
        k_start = np.round((start[g] - box.origin[g]) / box.steps[g])
        return np.concatenate(
            [self.inner.point(net, start, t), (d[self.free] >= 0).astype(float), k_start]
        )

    def solve(self, start: np.ndarray, **highs):
        """HiGHS from ``start`` (keywords of :func:`nsmlib.solvers.highs.solve_highs`)."""
        return solve_highs(
            self.c, self.A, self.row_lower, self.row_upper, self.col_lower, self.col_upper,
            self.integrality, start=self.point(start), **highs,
        )  # fmt: skip


def worst_milp(problem, seconds: float, stop=None) -> WorstMilp:
    """The MILP of a :class:`~nsmlib.methods.worst.WorstCaseProblem`, its bounds tightened for
    at most ``seconds`` (stopping once ``stop`` is set)."""
    net, t, box, method = problem.network, problem.target, problem.box, problem.bounds_method
    budget: dict = {"time_budget": seconds}
    if method in ("auto", "lp"):
        budget["outputs"] = True
    if stop is not None and method in ("auto", "lp", "milp"):
        budget["stop"] = stop
    b = compute_bounds(net, box.lower, box.upper, method, cache=False, **budget)
    m = build_milp(net, b, target=t)
    y_lo, y_up = b.lower[-1] - t, b.upper[-1] - t
    free = np.flatnonzero((y_lo < 0) & (y_up > 0))
    M = 2 * np.maximum(np.abs(y_lo), np.abs(y_up))
    rows, cols, vals, rlo, rup, r = _sign_rows(m, free, M, t, y_lo)
    ncol = m.num_cols + free.size
    g_rows, g_cols, g_vals, g_rhs, k_lo, k_up = _grid_rows(m, box, ncol, r)
    rows, cols, vals = rows + g_rows, cols + g_cols, vals + g_vals
    rlo, rup = rlo + g_rhs, rup + g_rhs
    nk = k_lo.size
    extra = sp.csr_matrix((vals, (rows, cols)), shape=(r + nk, ncol + nk))
    A = sp.vstack(
        [sp.hstack([m.A, sp.csr_matrix((m.num_rows, free.size + nk))]), extra], format="csr"
    )
    return WorstMilp(
        problem=problem,
        inner=m,
        free=free,
        c=np.concatenate([-m.c, np.zeros(free.size + nk)]),
        A=A,
        row_lower=np.concatenate([m.row_lower, rlo]),
        row_upper=np.concatenate([m.row_upper, rup]),
        col_lower=np.concatenate([m.col_lower, np.zeros(free.size), k_lo]),
        col_upper=np.concatenate([m.col_upper, np.ones(free.size), k_up]),
        integrality=np.concatenate([m.integrality, np.ones(free.size + nk, dtype=np.int8)]),
    )


__all__ = ["WorstMilp", "worst_milp"]
