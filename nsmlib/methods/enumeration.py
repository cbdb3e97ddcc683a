r"""Brute-force inversion of tiny networks: every activation pattern, one LP each.

The design box is the union of the closures of the linear pieces
:math:`\{x : (2 s^l - 1) \odot (A^l x + c^l) \ge 0\}` over all patterns :math:`s`, so

.. math::

    \min_x \|F(x) - t\|_1 = \min_s \; \mathrm{LP}(s),

an independent check of the MILP's certified optimum (exponential: tiny networks only).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from nsmlib.errors import InputError
from nsmlib.heuristics.polish import solve_piece


def enumerate_patterns(network, target, lower, upper, max_relus: int = 16):
    """``(best_x, best_objective, feasible_pieces)`` over every activation pattern."""
    sizes = network.hidden_sizes
    n = sum(sizes)
    if n > max_relus:
        raise InputError(f"{n} ReLUs make {2**n} patterns; enumeration is for at most {max_relus}")
    lower = np.broadcast_to(np.asarray(lower, float), (network.input_size,)).copy()
    upper = np.broadcast_to(np.asarray(upper, float), (network.input_size,)).copy()
    best_x, best, feasible = None, np.inf, 0
    for bits in itertools.product([False, True], repeat=n):
        bits = np.array(bits)
        pattern, s = [], 0
        for w in sizes:
            pattern.append(bits[s : s + w])
            s += w
        sol = solve_piece(network, pattern, target, lower, upper)
        if sol is None:
            continue
        feasible += 1
        x, obj = sol
        if obj < best:
            best_x, best = x, obj
    return best_x, best, feasible


ENUMERATION_LIMIT = 200_000
"""Grid designs up to this many points are enumerated exactly by default."""


def grid_values(space) -> list[np.ndarray]:
    """The values each input can take on a fully discrete design space."""
    vals = []
    steps = space.steps
    for i in range(space.n):
        if i in space.fixed:
            v = np.array([space.fixed[i]])
        elif space.grid is None or space.grid[i] == 0:
            raise InputError(f"input {i} is continuous; enumeration needs every input on a grid")
        else:
            v = space.lower[i] + steps[i] * np.arange(space.grid[i] + 1)
            if space.select is not None:
                v = np.union1d(v, [0.0])
        vals.append(v)
    return vals


def grid_size(space) -> int | None:
    """Number of grid points, or ``None`` if some input is continuous (nothing is allocated:
    a grid too large to enumerate is counted, not listed)."""
    size = 1
    for i in range(space.n):
        if i in space.fixed:
            continue
        if space.grid is None or space.grid[i] == 0:
            return None
        size *= int(space.grid[i]) + 1 + (space.select is not None and not _zero_on_grid(space, i))
    return size


def _zero_on_grid(space, i: int) -> bool:
    lo, step = space.lower[i], space.steps[i]
    k = round(-lo / step)
    return 0 <= k <= space.grid[i] and abs(lo + k * step) <= 1e-12 * max(1.0, abs(lo))


def enumerate_grid(network, targets, space, batch: int = 65536, halt=None, info=None):
    r"""Exact minimum of :math:`\sum_j \|F(x^j) - t^j\|_1` over a discrete design space.

    Every grid point satisfying the linear constraints is evaluated in batched forward passes.
    With several targets each gets its own design; with selection they share the set of
    non-zero inputs (every subset of size ``select`` is tried).

    ``halt`` (a callable) is asked before each batch after the first: once it returns true the
    enumeration stops with the best of the points evaluated so far, and ``info`` (a dict, if
    given) gets ``complete`` (whether every point was evaluated) and ``total``.

    Returns
    -------
    (xs, objective, points)
        The optimal designs ``(k, n)``, the optimum, and the number of feasible grid points
        (evaluated, when halted).
    """
    targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    vals = grid_values(space)
    sizes = [v.size for v in vals]
    total = int(np.prod(sizes, dtype=float))
    A, rlo, rup, _ = space.linear_rows()
    best = np.full(targets.shape[0], np.inf)
    pts_all, obj_all, sup_all = [], [], []
    need_support = space.select is not None and targets.shape[0] > 1
    count = 0
    complete = True
    for start in range(0, total, batch):
        if start and halt is not None and halt():
            complete = False
            break
        idx = np.arange(start, min(start + batch, total))
        digits = np.array(np.unravel_index(idx, sizes)).T
        X = np.column_stack([vals[i][digits[:, i]] for i in range(space.n)])
        keep = np.ones(len(X), dtype=bool)
        if A.size:
            ax = X @ A.T
            keep &= np.all(ax >= rlo - 1e-9 * (1 + np.abs(rlo)), axis=1)
            keep &= np.all(ax <= rup + 1e-9 * (1 + np.abs(rup)), axis=1)
        nz = np.abs(X) > 0
        if space.select is not None:
            keep &= nz.sum(axis=1) <= space.select
        X, nz = X[keep], nz[keep]
        if not len(X):
            continue
        count += len(X)
        Y = network.forward(X)
        obj = np.abs(Y[:, None, :] - targets[None, :, :]).sum(axis=2)  # (points, targets)
        if need_support:
            pts_all.append(X)
            obj_all.append(obj)
            sup_all.append(nz)
        else:
            j = np.argmin(obj, axis=0)
            better = obj[j, np.arange(len(j))] < best
            if better.any():
                if not pts_all:
                    pts_all = [np.zeros((targets.shape[0], space.n))]
                for t in np.flatnonzero(better):
                    best[t] = obj[j[t], t]
                    pts_all[0][t] = X[j[t]]
    if info is not None:
        info.update(complete=complete, total=total)
    if count == 0 and complete:
        from nsmlib.design import InfeasibleDesignError

        raise InfeasibleDesignError("infeasible design constraints: no grid point satisfies them")
    if count == 0:  # halted before any feasible point
        return None, np.inf, 0
    if not need_support:
        return pts_all[0], float(best.sum()), count
    X = np.vstack(pts_all)
    obj = np.vstack(obj_all)
    sup = np.vstack(sup_all)
    best_val, best_xs = np.inf, None
    for subset in itertools.combinations(range(space.n), min(space.select, space.n)):
        allowed = np.zeros(space.n, dtype=bool)
        allowed[list(subset)] = True
        inside = ~np.any(sup & ~allowed, axis=1)
        if not inside.any():
            continue
        o = obj[inside]
        j = np.argmin(o, axis=0)
        val = float(o[j, np.arange(len(j))].sum())
        if val < best_val:
            best_val, best_xs = val, X[inside][j]
    return best_xs, best_val, count


def solve_enumeration(problem, options, clock=None):
    """The method ``enumeration``: every grid point of a fully discrete design space, a
    certificate in its own right (``auto`` takes it up to :data:`ENUMERATION_LIMIT` points)."""
    from nsmlib.design import InfeasibleDesignError
    from nsmlib.methods.answer import answer, infeasible
    from nsmlib.methods.options import SolveClock
    from nsmlib.result import TracePoint

    clock = clock or SolveClock(options)
    if problem.enumerable() is None:
        raise InputError("enumeration needs every input on a grid (set grid for all)")
    te = time.perf_counter()
    info: dict = {}

    def halt() -> bool:  # the time limit and a stop (Ctrl-C) hold here too
        return options.stopped or clock.remaining() <= 0.0

    try:
        xs, best, points = enumerate_grid(
            problem.network, problem.targets, problem.space, halt=halt, info=info
        )
    except InfeasibleDesignError as exc:
        return infeasible(problem, clock, exc, "enumeration")
    clock.timings["enumeration"] = time.perf_counter() - te
    if not info.get("complete", True):  # halted: the best point so far, no bound beyond 0
        status = "interrupted" if options.stopped else "time_limit"
        if xs is not None:
            clock.emit(TracePoint(clock.elapsed(), best, 0.0, "enumeration"))
        return answer(
            problem, clock, status, xs, 0.0, "enumeration",
            f"{points} feasible grid points evaluated of {info['total']} before the "
            f"{'stop' if options.stopped else 'time limit'}",
            binaries=0, unstable=[], bounds_method="-",
        )  # fmt: skip
    clock.emit(TracePoint(clock.elapsed(), best, best, "enumeration"))
    return answer(
        problem, clock, "optimal", xs, best, "enumeration",
        f"{points} feasible grid points evaluated", binaries=0, unstable=[], bounds_method="-",
    )  # fmt: skip
