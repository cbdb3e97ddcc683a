r"""Designs moved onto the design space's grid: the one rounding rule of the package.

Every input :math:`i` on a grid takes the nearest value :math:`\underline x_i + s_i k_i`,
:math:`k_i \in \{0, \dots, K_i\}`, after clipping into the bound box; under selection an input
that is (numerically) zero stays exactly zero.  With a fixed total :math:`\sum_i x_i = S` on a
uniform grid, single steps are then moved where rounding lost the least until the total holds
again.  MILP answers pass through it to shed solver round-off, and repaired gradient designs to
land on the grid.
"""

from __future__ import annotations

import numpy as np

ZERO = 1e-9
"""Magnitude below which a selected input counts as switched off."""


def snap_designs(space, xs: np.ndarray) -> np.ndarray:
    """Designs ``(k, n)`` (or one design) clipped into the box and rounded onto the grid."""
    xs = np.array(np.atleast_2d(xs), dtype=np.float64)
    lo, up = space.bound_box()
    xs = np.clip(xs, lo, up)
    if space.select is not None:
        xs[np.abs(xs) <= ZERO] = 0.0
    if space.grid is not None:
        xs = np.array([_round_one(x, space) for x in xs])
    return xs


def _round_one(x: np.ndarray, space) -> np.ndarray:
    steps = space.steps
    g = steps > 0
    out = x.copy()
    if not g.any():
        return out
    k = np.clip(np.round((x[g] - space.lower[g]) / steps[g]), 0, space.grid[g])
    out[g] = space.lower[g] + k * steps[g]
    if space.select is not None:
        out[g & (np.abs(x) <= ZERO)] = 0.0
    if space.total is not None and g.all() and np.allclose(steps, steps[0]):
        _restore_total(out, x, space, steps[0])
    return out


def _restore_total(out: np.ndarray, x: np.ndarray, space, s: float) -> None:
    """Move single grid steps (in place) until ``out`` sums to the space's total again."""
    frac = (x - out) / s  # positive: rounded down
    for _ in range(int(np.ceil(np.abs(out.sum() - space.total) / s)) + 1):
        diff = space.total - out.sum()
        if abs(diff) < 0.5 * s:
            break
        if diff > 0:
            room = out + s <= space.upper + 1e-9
            i = int(np.argmax(np.where(room, frac, -np.inf)))
            out[i] += s
            frac[i] -= 1
        else:
            room = out - s >= space.lower - 1e-9
            i = int(np.argmin(np.where(room, frac, np.inf)))
            out[i] -= s
            frac[i] += 1


def snap_boxes(X: np.ndarray, lo: np.ndarray, up: np.ndarray, origin, steps) -> np.ndarray:
    r"""Rows of ``X`` clipped into their boxes (rows of ``lo``/``up``, or one box) with each
    gridded input (``steps[i] > 0``) rounded to the nearest :math:`o_i + s_i k_i`,
    :math:`k_i \in \mathbb Z`, and clipped into its box again.

    The grid rule of the branch-and-bound searches (:mod:`nsmlib.bab.search`,
    :mod:`nsmlib.bab.worst`, :mod:`nsmlib.methods.decomposition`), whose boxes end on grid
    points; :func:`snap_designs` is the same rule on a whole design space (with its selection
    and total).  Returns a new array.
    """
    X = np.clip(X, lo, up)
    steps = np.asarray(steps)
    g = steps > 0
    if g.any():
        lo, up = np.broadcast_to(lo, X.shape), np.broadcast_to(up, X.shape)
        origin = np.asarray(origin)
        k = np.round((X[:, g] - origin[g]) / steps[g])
        X[:, g] = np.clip(origin[g] + k * steps[g], lo[:, g], up[:, g])
    return X
