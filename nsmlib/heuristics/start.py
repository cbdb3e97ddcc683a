"""Starting designs for the MILP: gradient search, exact polishing, repair onto the constraints.

For each target a short batched gradient search over the box (:mod:`nsmlib.heuristics.gradient`) is
polished exactly on its linear piece (:mod:`nsmlib.heuristics.polish`).  Design constraints are then
enforced by repair (the gradient search itself is projected onto the linear rows, such as a
fixed total): with selection, the ``D`` inputs with the largest total magnitude over all
targets are kept and the others fixed at zero (and each design re-polished on that smaller box);
on grids, each input is rounded to its nearest grid value (and a fixed total on a uniform grid is
restored by moving single steps where rounding lost the least).  A repaired design that still
violates a constraint is dropped: the MILP then starts without it.
"""

from __future__ import annotations

import numpy as np

from nsmlib.design.snap import snap_designs
from nsmlib.heuristics.gradient import gradient_search
from nsmlib.heuristics.polish import polish


def starting_designs(network, targets, space, seed=0, budget=2.0, do_polish=True):
    """``(xs, objective)`` with ``xs`` of shape ``(k, n)``, or ``(None, inf)`` if no repaired
    design satisfies the constraints."""
    targets = np.atleast_2d(targets)
    per = max(0.05, budget / len(targets))
    rows = design_rows(space)
    xs = []
    for j, t in enumerate(targets):
        g = gradient_search(
            network, t, space.lower, space.upper, seed=seed + j, time_budget=per, rows=rows
        )
        x = g.x
        if do_polish:
            p = polish(network, x, t, space.lower, space.upper, rows=rows)
            if p.objective <= g.objective:
                x = p.x
        xs.append(x)
    return repair_designs(network, np.array(xs), targets, space, do_polish=do_polish)


def design_rows(space):
    """The space's linear rows (:class:`~nsmlib.design.rows.LinearRows`) for projected
    searches, or ``None`` (no rows, or selection, which projection would not respect)."""
    from nsmlib.design.rows import LinearRows

    if space.select is not None:
        return None
    rows = LinearRows.from_space(space)
    return rows if rows.m else None


def repair_designs(network, xs, targets, space, do_polish=True):
    """Designs of the box moved onto the design constraints: fixed inputs set, the ``D``
    inputs of largest total magnitude kept under selection (each design re-polished on that
    smaller box), grids rounded.  Returns ``(xs, objective)``, or ``(None, inf)`` when the
    repaired designs still violate a constraint."""
    targets = np.atleast_2d(targets)
    xs = np.array(np.atleast_2d(xs), dtype=np.float64)
    lo, up = space.bound_box()
    xs = np.clip(xs, lo, up)
    for i, v in space.fixed.items():
        xs[:, i] = v
    if space.select is not None:
        score = np.abs(xs).sum(axis=0)
        for i, v in space.fixed.items():
            if v != 0:
                score[i] = np.inf
        keep = np.argsort(-score)[: space.select]
        mask = np.zeros(space.n, dtype=bool)
        mask[keep] = True
        xs[:, ~mask] = 0.0
        if do_polish and space.grid is None:
            s_lo = np.where(mask, space.lower, 0.0)
            s_up = np.where(mask, space.upper, 0.0)
            for j, t in enumerate(targets):
                p = polish(network, xs[j], t, s_lo, s_up)
                if p.objective <= np.abs(network.forward(xs[j]) - t).sum():
                    xs[j] = p.x
    if space.grid is not None:
        xs = snap_designs(space, xs)
    rows = design_rows(space)
    if rows is not None and not all(space.contains(x) for x in xs):
        lo_b, up_b = np.broadcast_to(lo, xs.shape), np.broadcast_to(up, xs.shape)
        xs = rows.project(xs, lo_b, up_b, space.lower, space.steps)
    if not all(space.contains(x) for x in xs):
        return None, np.inf
    obj = float(np.abs(network.forward(xs) - targets).sum())
    return xs, obj
