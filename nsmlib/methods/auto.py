r"""The method ``auto``: which exact method answers, stated once.

1. **Enumeration** when every input is on a grid of at most
   :data:`~nsmlib.methods.enumeration.ENUMERATION_LIMIT` points (and the caller did not touch
   the Pyomo model): every design is evaluated, so the optimum is certified outright.
2. Else the **branch-and-bound portfolio** when at most :data:`BAB_MAX_INPUTS` inputs are free,
   the design space holds only a box, fixed inputs and grids, no Pyomo model was touched and no
   hybrid was asked for: nsmlib's branch-and-bound (:mod:`nsmlib.methods.bab`) for
   :data:`BAB_SHARE` of the time limit; if it has not certified by then, HiGHS on the MILP goes
   on from its design for the time left, and the better of the two dual bounds (each holds for
   every design) certifies (``method="bab+milp"``).  On the benchmarks the search certifies the
   4- and 8-input problems in seconds where HiGHS's bound stays at 0, and loses beyond 8 inputs.
3. Else the **MILP** (:mod:`nsmlib.methods.milp`).
"""

from __future__ import annotations

from nsmlib.methods.bab import bab_for, unsupported
from nsmlib.methods.enumeration import ENUMERATION_LIMIT, solve_enumeration
from nsmlib.methods.milp import milp_from, solve_milp
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.result import InversionResult, TracePoint, relative_gap

BAB_MAX_INPUTS = 8
"""``auto`` picks the branch-and-bound when at most this many inputs are free."""
BAB_SHARE = 0.5
"""Under ``auto``, the branch-and-bound gets this share of the time limit; if it has not
certified by then, the MILP continues from its design and the better bound certifies."""


def choose(problem, options: SolveOptions) -> str:
    """The name of the method that ``auto`` runs on this problem: ``enumeration``, ``bab``
    (the portfolio) or ``milp``."""
    n_grid = problem.enumerable()
    if n_grid is not None and n_grid <= ENUMERATION_LIMIT and not problem.has_model:
        return "enumeration"
    free = problem.space.n - len(problem.space.fixed)
    if (
        not options.hybrid
        and not problem.has_model
        and free <= BAB_MAX_INPUTS
        and unsupported(problem) is None
    ):
        return "bab"
    return "milp"


def solve_auto(problem, options: SolveOptions, clock: SolveClock | None = None) -> InversionResult:
    """Run the method :func:`choose` names (the branch-and-bound as a portfolio)."""
    clock = clock or SolveClock(options)
    name = choose(problem, options)
    if name == "enumeration":
        return solve_enumeration(problem, options, clock)
    if name == "milp":
        return solve_milp(problem, options, clock)
    first = bab_for(problem, options, clock, BAB_SHARE * options.time_limit)
    if first.certified or first.x is None or options.stopped:
        return first
    return _milp_after_bab(problem, options, clock, first)


def _milp_after_bab(problem, options, clock, first: InversionResult) -> InversionResult:
    """The portfolio's second half: the MILP from the branch-and-bound's design, for the time
    left; both dual bounds are valid everywhere, so the better one certifies."""
    import numpy as np

    floor, best = first.bound, first.objective

    def merged(pt: TracePoint) -> TracePoint:
        return TracePoint(
            pt.seconds, min(pt.incumbent, best), max(pt.bound, floor), pt.source, pt.nodes
        )

    clock.transform = merged
    try:
        res = milp_from(problem, options, clock, np.atleast_2d(first.x))
    finally:
        clock.transform = None
    bound = max(res.bound, floor)
    gap = relative_gap(res.objective, bound, options.abs_gap)
    status = res.status
    if gap <= max(options.mip_gap, 1e-9) * 1.0001 and res.x is not None:
        status = "optimal"
    how = "the MILP certified it" if status == "optimal" else "neither certified it"
    res.message = (
        f"branch-and-bound for {first.seconds:.1f} s ({first.nodes} nodes, gap "
        f"{100 * first.gap:.3g} %), then the MILP from its design; {how} ({res.message})"
    )
    res.status, res.bound, res.gap, res.method = status, bound, gap, "bab+milp"
    res.tree = first.tree
    res.timings["bab"] = first.timings.get("bab", first.seconds)
    return res
