r"""The method ``bab``: nsmlib's input-splitting branch-and-bound (:mod:`nsmlib.bab`).

It starts from a short polished gradient design (reachable targets then certify at once) and,
with ``hybrid``, takes the neural adjoint's designs between batches.  Its tree is handed to the
caller's ``on_progress`` as the search starts (one :class:`~nsmlib.methods.options.TreeEvent`)
and grows while the search runs.  The search handles boxes,
fixed inputs and grids; for any other constraint (:class:`~nsmlib.bab.UnsupportedByBab`) the
MILP answers instead and the result's message says why.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.methods.answer import answer
from nsmlib.methods.budget import BAB_START_MAX as START_BUDGET
from nsmlib.methods.kinds import INVERSE, WORST, kind_of, solves
from nsmlib.methods.milp import adjoint_stream, solve_milp
from nsmlib.methods.options import SolveClock, SolveOptions, TreeEvent
from nsmlib.methods.start import is_gradient, start_design
from nsmlib.result import InversionResult

__all__ = ["START_BUDGET", "bab_for", "solve_bab", "unsupported"]


def unsupported(problem) -> str | None:
    """Why the branch-and-bound cannot take this design space, or ``None`` if it can."""
    from nsmlib.bab import UnsupportedByBab
    from nsmlib.bab.solver import check_supported

    try:
        check_supported(problem.space)
    except UnsupportedByBab as exc:
        return str(exc)
    return None


@solves(INVERSE, WORST)
def solve_bab(problem, options: SolveOptions, clock: SolveClock | None = None) -> InversionResult:
    """The branch-and-bound for the whole time limit, or the MILP where it cannot apply (a
    worst case's search, :func:`nsmlib.bab.worst.worst_bab`, for a
    :class:`~nsmlib.methods.worst.WorstCaseProblem`)."""
    clock = clock or SolveClock(options)
    if kind_of(problem) == WORST:
        from nsmlib.methods.worst import solve_worst_bab

        return solve_worst_bab(problem, options, clock)
    why = unsupported(problem)
    if why is not None:
        result = solve_milp(problem, options, clock)
        note = f"{why}; the MILP answered"
        result.message = f"{note} ({result.message})" if result.message else note
        return result
    return bab_for(problem, options, clock, options.time_limit)


def _root_unstable(problem, res=None, clock: SolveClock | None = None) -> list[int]:
    """Unstable ReLUs per layer under CROWN bounds on the whole box (the root node): the
    search's own count when it bounded the root, else CROWN on the bound box, which is skipped
    (``[]``) once the clock has run out."""
    from nsmlib.bounds import compute_bounds

    counts = getattr(res, "root_unstable", None)
    if counts is not None:
        return list(counts)
    if clock is not None and clock.remaining() <= 0.0:
        return []
    try:
        lo, up = problem.space.bound_box()
        return compute_bounds(problem.network, lo, up, "crown").unstable_per_layer()
    except Exception:
        return []


def bab_for(
    problem, options: SolveOptions, clock: SolveClock, seconds: float, stall_after=None
) -> InversionResult:
    """The branch-and-bound for ``seconds`` of the clock (fed by the adjoint with ``hybrid``);
    with ``stall_after``, it stops early when its bound is still 0 by then (seconds of the
    clock)."""
    with adjoint_stream(problem, options) as stream:
        return _run(problem, options, clock, seconds, stream, stall_after)


def _run(problem, options, clock, seconds, stream, stall_after=None) -> InversionResult:
    from nsmlib.bab import Tree, branch_and_bound

    # short: the search finds its own incumbents; the start matters for reachable targets,
    # where a polished gradient design is exact and certifies at once
    window = clock.budget.stage("bab_start", of=float(seconds))
    got = start_design(problem, options, clock, options.start, window, clock.t0 + float(seconds))
    timings: dict[str, float] = {"start": got.seconds} if is_gradient(options.start) else {}
    offset = clock.elapsed()
    tree = Tree()  # filled as the search runs (the branching explorer draws it)
    clock.announce(TreeEvent(offset, np.inf, -np.inf, "tree", 0, tree=tree))
    tb = time.perf_counter()
    res = branch_and_bound(
        problem.network,
        problem.targets,
        problem.space,
        time_limit=max(0.05, float(seconds) - offset),
        stall_after=None if stall_after is None else max(0.0, stall_after - offset),
        mip_gap=options.mip_gap,
        abs_gap=options.abs_gap,
        start=got.xs,
        on_progress=clock.relay(offset),
        stop=options.stop,
        seed=options.seed,
        threads=options.threads or 1,
        tree=tree,
        inject=None if stream is None else (lambda: (stream.poll() or (None,))[0]),
        polished_start=is_gradient(options.start),
    )
    clock.timings["bab"] = timings["bab"] = time.perf_counter() - tb
    status = "infeasible" if res.status == "infeasible" and res.x is None else res.status
    return answer(
        problem, clock, status, res.x, np.inf if status == "infeasible" else res.bound, "bab",
        f"{res.message}; {res.nodes} nodes", own=res.outputs, abs_gap=options.abs_gap,
        binaries=0, unstable=_root_unstable(problem, res, clock), bounds_method="crown",
        timings=timings, nodes=res.nodes, tree=res.tree,
    )  # fmt: skip
