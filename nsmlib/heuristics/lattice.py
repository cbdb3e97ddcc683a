r"""Steepest descent on the grid: the discrete counterpart of polishing a design on its piece.

From a design :math:`x` on the grid, the neighbours are the single steps :math:`x \pm s_i e_i`
and the exchanges :math:`x + s_i e_i - s_j e_j` (one layer of ink :math:`j` becomes one of ink
:math:`i`, which keeps a fixed total on a uniform grid).  Neighbours outside the box or off the
linear rows are dropped; the best improving neighbour is taken until none improves (a local
optimum of the lattice) or ``max_moves`` moves were made.  All neighbours of a step are
evaluated in one batch.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def neighbours(x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Single steps and pairwise exchanges of the gridded inputs of ``x``, ``(m, n)``."""
    g = np.flatnonzero(steps > 0)
    n = x.size
    moves = []
    eye = np.eye(n)
    for i in g:
        moves.append(steps[i] * eye[i])
        moves.append(-steps[i] * eye[i])
    for i in g:
        for j in g:
            if i != j:
                moves.append(steps[i] * eye[i] - steps[j] * eye[j])
    if not moves:
        return np.zeros((0, n))
    return x[None, :] + np.array(moves)


def lattice_descent(
    x: np.ndarray,
    value: float,
    objective: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    steps: np.ndarray,
    rows=None,
    max_moves: int = 200,
) -> tuple[np.ndarray, float]:
    """The design reached by steepest descent from ``x`` (objective ``value``) and its value.

    Parameters
    ----------
    objective
        Values ``(m,)`` of designs ``(m, n)``.
    lower, upper
        The box the neighbours must stay in.
    steps
        Grid step per input (0: continuous, never moved).
    rows
        A :class:`~nsmlib.design.rows.LinearRows` the neighbours must satisfy, or ``None``.
    """
    x = np.asarray(x, dtype=np.float64).copy()
    for _ in range(max_moves):
        cand = neighbours(x, steps)
        if not cand.size:
            break
        ok = np.all((cand >= lower - 1e-9) & (cand <= upper + 1e-9), axis=1)
        if rows is not None and rows.m:
            ok &= rows.feasible(cand)
        cand = cand[ok]
        if not cand.size:
            break
        vals = objective(cand)
        i = int(np.argmin(vals))
        if not vals[i] < value - 1e-12:
            break
        x, value = cand[i], float(vals[i])
    return x, value
