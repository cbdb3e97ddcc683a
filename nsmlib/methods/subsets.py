r"""The subsets of a selection problem (the paper's eq. 6) that :mod:`nsmlib.methods.decomposition`
searches one at a time: which subsets, how many, and each one's design space :math:`B_S`."""

from __future__ import annotations

import itertools
import math

import numpy as np

from nsmlib.errors import InputError


def _zero_allowed(space, i: int) -> bool:
    """Whether 0 is a value of input ``i`` inside its box (on its grid, if it has one)."""
    lo, up, step = space.lower[i], space.upper[i], space.steps[i]
    if not lo <= 0.0 <= up or step == 0:
        return lo <= 0.0 <= up
    return abs(lo + round(-lo / step) * step) <= 1e-12 * max(1.0, abs(lo))


def subset_layout(space) -> tuple[tuple[int, ...], list[int], list[int]]:
    """``(inputs fixed non-zero, candidate inputs, subset sizes)`` of a selection space: the
    candidates are the inputs not fixed; sizes are ``[d]`` when 0 is feasible for every
    candidate, else ``0 .. d``, with ``d = min(select - fixed non-zero, candidates)``."""
    if space.select is None:
        raise InputError("the decomposition needs a selection limit (select=D)")
    on = tuple(sorted(int(i) for i, v in space.fixed.items() if v != 0.0))
    cand = [i for i in range(space.n) if i not in space.fixed]
    d = min(max(space.select - len(on), 0), len(cand))
    if all(_zero_allowed(space, i) for i in cand):
        return on, cand, [d]
    return on, cand, list(range(d + 1))


def count_subsets(space) -> int:
    r"""The number of subsets :math:`\sum_d \binom{|C|}{d}` the decomposition bounds."""
    _, cand, sizes = subset_layout(space)
    return sum(math.comb(len(cand), d) for d in sizes)


def subset_inputs(space) -> int:
    """The most free (not fixed) inputs one subset's problem has."""
    return max(subset_layout(space)[2])


def candidate_subsets(space) -> list[tuple[int, ...]]:
    """Every subset :math:`S` of :func:`subset_layout`, sorted, the fixed non-zero inputs in."""
    on, cand, sizes = subset_layout(space)
    return [tuple(sorted(on + c)) for d in sizes for c in itertools.combinations(cand, d)]


def subset_space(space, members):
    """The design space :math:`B_S`: inputs outside ``members`` at 0, no selection, the other
    constraints (grid, fixed, total, ``A_ub``, ``A_eq``) passed on."""
    from nsmlib.design import DesignSpace

    inside = np.isin(np.arange(space.n), list(members))
    lo, up = np.where(inside, space.lower, 0.0), np.where(inside, space.upper, 0.0)
    grid = None if space.grid is None else np.where(inside, space.grid, 0)
    fixed = {i: v for i, v in space.fixed.items() if v != 0.0}
    return DesignSpace.create(
        space.n, lo, up, grid=grid, total=space.total, A_ub=space.A_ub, b_ub=space.b_ub,
        A_eq=space.A_eq, b_eq=space.b_eq, fixed=fixed,
    )  # fmt: skip


def subset_boxes(space, subsets) -> tuple[np.ndarray, np.ndarray]:
    """The bound boxes of all subsets, ``(S, n)`` each: fixed inputs collapsed."""
    lo, up = np.zeros((len(subsets), space.n)), np.zeros((len(subsets), space.n))
    for s, members in enumerate(subsets):
        idx = list(members)
        lo[s, idx], up[s, idx] = space.lower[idx], space.upper[idx]
    for i, v in space.fixed.items():
        lo[:, i] = up[:, i] = v
    return lo, up
