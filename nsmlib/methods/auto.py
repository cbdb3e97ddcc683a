r"""The method ``auto``: which exact method answers, stated once.

1. **Enumeration** when every input is on a grid of at most
   :data:`~nsmlib.methods.enumeration.ENUMERATION_LIMIT` points (and the caller did not touch
   the Pyomo model): every design is evaluated, so the optimum is certified outright.
2. Else the **decomposition** (:mod:`nsmlib.methods.decomposition`) when a selection limit
   ``select`` is set, the selection has at most :data:`DECOMPOSITION_MAX_SUBSETS` subsets
   (:func:`~nsmlib.methods.subsets.count_subsets`), each subset's problem has at most
   :data:`BAB_MAX_INPUTS` free inputs, no Pyomo model was touched and no hybrid was asked for:
   every subset bounded at once, the rest by the branch-and-bound, one subset at a time.  On
   the painting benchmark (``benchmarks/selection_decomposition.py``: 2 of 44 inks, 6 pixels,
   2 cores) it certifies in 12-15 s where HiGHS's bound stays below 2 % of its objective after
   60 s (and its pair is wrong on one of three seeds).
3. Else the **branch-and-bound portfolio** when at most :data:`BAB_MAX_INPUTS` inputs are free
   (:func:`free_inputs`: neither fixed nor eliminated by an equality row), or at most
   :data:`BAB_MAX_GRID_INPUTS` when every free input is on a grid, the design space holds no
   selection, no Pyomo model was touched and no hybrid was asked for: nsmlib's branch-and-bound
   (:mod:`nsmlib.methods.bab`) for :data:`BAB_SHARE` of the time limit (all of it on nets of
   :data:`DEEP_LAYERS` hidden layers or more, and for a matrix of targets whose MILP would
   exceed :data:`BAB_ALONE_NEURONS` ReLUs), or less when its bound is still 0 after
   :data:`STALL_SECONDS` (or :data:`STALL_SHARE` of the limit); if it has not
   certified by then, HiGHS on the MILP goes on from its design for the time left, and the
   better of the two dual bounds (each holds for every design) certifies
   (``method="bab+milp"``).  On the
   benchmarks the search certifies the 4- and 8-input problems in seconds where HiGHS's bound
   stays at 0, and loses beyond 8 inputs; on integer stacks with a fixed total (contoning, 10
   free inputs after the total) its designs are several times better than HiGHS's at the same
   time and it certifies where HiGHS stays at 85-99 % gap (``benchmarks/combinatorial.py``), so
   a problem taken by the grid limit gives the search the whole time limit, with no handover.
4. Else the **MILP** (:mod:`nsmlib.methods.milp`).

The **worst case** of a design (a :class:`~nsmlib.methods.worst.WorstCaseProblem`,
``kind="worst"``) follows the same rule, rules 3 and 4: when at most :data:`BAB_MAX_INPUTS`
inputs are free in the perturbation box, the branch-and-bound for :data:`BAB_SHARE` of the
time left, then the MILP from its worst design for the rest, the smaller upper bound
certifying (``bab+milp``); with more free inputs, the MILP alone.  On the authors' photonic net
(4 inputs, 201 outputs) the search certified all 15 cases of :math:`\epsilon = 0.02 \dots
0.08` in at most 4.3 s on two cores, where the MILP certified only :math:`\epsilon = 0.02` (in
11 to 24 s) within 30 s (``benchmarks/results/robustness-2026-12-15.md``).

Every share of the time named here is a stage of :mod:`nsmlib.methods.budget`.
"""

from __future__ import annotations

from nsmlib.methods.bab import bab_for, unsupported
from nsmlib.methods.budget import BAB_SHARE, STALL_SECONDS, STALL_SHARE
from nsmlib.methods.decomposition import DECOMPOSITION_MAX_SUBSETS, solve_decomposition
from nsmlib.methods.enumeration import ENUMERATION_LIMIT, solve_enumeration
from nsmlib.methods.kinds import INVERSE, WORST, kind_of, solves
from nsmlib.methods.milp import milp_from, solve_milp
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.methods.subsets import count_subsets, subset_inputs
from nsmlib.result import InversionResult, TracePoint, relative_gap

__all__ = [
    "BAB_ALONE_NEURONS",
    "BAB_MAX_GRID_INPUTS",
    "BAB_MAX_INPUTS",
    "BAB_SHARE",
    "DEEP_LAYERS",
    "HANDOVER_MIN",
    "STALL_SECONDS",
    "STALL_SHARE",
    "choose",
    "free_inputs",
    "solve_auto",
]

BAB_MAX_INPUTS = 8
"""``auto`` picks the branch-and-bound when at most this many inputs are free."""
BAB_MAX_GRID_INPUTS = 12
"""``auto`` picks the branch-and-bound when at most this many inputs are free and all of them
are on grids (the lattice descent and exact leaves make the search strong there)."""
DEEP_LAYERS = 3
"""Under ``auto``, a net with at least this many hidden layers keeps the branch-and-bound for
the whole time limit unless it stalls (its bound still 0 at the stall time): the big-M
relaxation weakens with depth, so HiGHS rarely finishes what the search has started there.
Measured (15 s limits) on the first, plain-trained scaling nets (before the Fig. 8 family was
retrained with one recipe): ``scaling-depth-6``'s gray target, certified by the search alone in
11 s, stayed at 15 % gap under the half-and-half portfolio; a one-layer net (8 -> [100] -> 31,
kept as ``tests/data/shallow-8-100-31.onnx``) where the search's bound crawls is certified by
HiGHS in seconds."""
BAB_ALONE_NEURONS = 20_000
"""Under ``auto``, a matrix of targets whose MILP would hold more ReLUs than this (targets times
hidden neurons: one network copy per target) keeps the branch-and-bound for the whole time
limit: such a MILP takes longer to build than the handover leaves (2,000 targets on
``demo-peaks-2``, 128,000 ReLUs: 7 s to build one), and each target's search is independent."""

HANDOVER_MIN = 0.1
"""Seconds the clock must still hold for ``auto`` to hand an uncertified search to the MILP."""


def free_inputs(space) -> tuple[int, bool]:
    """Inputs the branch-and-bound splits (not fixed, not eliminated by an equality row:
    :mod:`nsmlib.bab.reduce`) and whether all of them are on grids."""
    import numpy as np

    free = np.ones(space.n, dtype=bool)
    free[list(space.fixed)] = False
    eqs = (space.total is not None) + (0 if space.A_eq is None else len(space.A_eq))
    on_grid = bool(np.all(space.steps[free] > 0)) if free.any() else False
    return max(int(free.sum()) - eqs, 0), on_grid


def choose(problem, options: SolveOptions) -> str:
    """The name of the method that ``auto`` runs on this problem: ``enumeration``,
    ``decomposition``, ``bab`` (the portfolio) or ``milp`` (for a worst case ``bab``, the
    portfolio, or ``milp``)."""
    if kind_of(problem) == WORST:
        return "bab" if problem.free_inputs <= BAB_MAX_INPUTS else "milp"
    n_grid = problem.enumerable()
    if n_grid is not None and n_grid <= ENUMERATION_LIMIT and not problem.has_model:
        return "enumeration"
    if _decomposable(problem, options):
        return "decomposition"
    free, all_grid = free_inputs(problem.space)
    limit = BAB_MAX_GRID_INPUTS if all_grid else BAB_MAX_INPUTS
    if (
        not options.hybrid
        and not problem.has_model
        and free <= limit
        and unsupported(problem) is None
    ):
        return "bab"
    return "milp"


def _decomposable(problem, options: SolveOptions) -> bool:
    """Rule 2: a selection small enough to decompose into branch-and-bound problems."""
    space = problem.space
    return (
        space.select is not None
        and not options.hybrid
        and not problem.has_model
        and count_subsets(space) <= DECOMPOSITION_MAX_SUBSETS
        and subset_inputs(space) <= BAB_MAX_INPUTS
    )


@solves(INVERSE, WORST)
def solve_auto(problem, options: SolveOptions, clock: SolveClock | None = None) -> InversionResult:
    """Run the method :func:`choose` names (the branch-and-bound as a portfolio)."""
    clock = clock or SolveClock(options)
    name = choose(problem, options)
    if kind_of(problem) == WORST:
        from nsmlib.methods.worst import solve_worst_milp, solve_worst_portfolio

        run = solve_worst_portfolio if name == "bab" else solve_worst_milp
        return run(problem, options, clock)
    if name == "enumeration":
        return solve_enumeration(problem, options, clock)
    if name == "milp":
        return solve_milp(problem, options, clock)
    if name == "decomposition":
        return solve_decomposition(problem, options, clock)
    lattice = free_inputs(problem.space)[0] > BAB_MAX_INPUTS  # taken by the grid limit
    deep = len(problem.network.hidden_sizes) >= DEEP_LAYERS
    copies = len(problem.targets) * sum(problem.network.hidden_sizes)
    alone = len(problem.targets) > 1 and copies > BAB_ALONE_NEURONS
    budget = clock.budget
    window = budget.stage("bab", share=1.0 if lattice or deep or alone else None)
    stall = None if lattice or alone else budget.seconds("stall")
    first = bab_for(problem, options, clock, window.seconds, stall)
    if first.certified or first.x is None or options.stopped or lattice or alone:
        return first
    if clock.remaining() < HANDOVER_MIN:
        return first  # the search used the whole limit (a deep net): nothing left to hand over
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
