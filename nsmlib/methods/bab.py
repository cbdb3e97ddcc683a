r"""The method ``bab``: nsmlib's input-splitting branch-and-bound (:mod:`nsmlib.bab`).

It starts from a short polished gradient design (reachable targets then certify at once) and,
with ``hybrid``, takes the neural adjoint's designs between batches.  The search handles boxes,
fixed inputs and grids; for any other constraint (:class:`~nsmlib.bab.UnsupportedByBab`) the
MILP answers instead and the result's message says why.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.methods.answer import answer
from nsmlib.methods.milp import START_ALLOWANCE, adjoint_stream, solve_milp
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.result import InversionResult, TracePoint

START_BUDGET = 1.0
"""Seconds of gradient search for the branch-and-bound's starting design (at most a tenth of
the time limit)."""


def unsupported(problem) -> str | None:
    """Why the branch-and-bound cannot take this design space, or ``None`` if it can."""
    from nsmlib.bab import UnsupportedByBab
    from nsmlib.bab.solver import check_supported

    try:
        check_supported(problem.space)
    except UnsupportedByBab as exc:
        return str(exc)
    return None


def solve_bab(problem, options: SolveOptions, clock: SolveClock | None = None) -> InversionResult:
    """The branch-and-bound for the whole time limit, or the MILP where it cannot apply."""
    clock = clock or SolveClock(options)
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

    xs0, start = None, options.start
    timings: dict[str, float] = {}
    if isinstance(start, str) and start == "gradient":
        # short: the search finds its own incumbents; the start matters for reachable
        # targets, where a polished gradient design is exact and certifies at once
        budget = max(0.05, min(START_BUDGET, 0.1 * seconds))
        ts = time.perf_counter()
        until = min(ts + START_ALLOWANCE * budget, clock.t0 + float(seconds))
        xs0, obj0 = problem.starting_design(
            seed=options.seed, budget=budget, deadline=until, stop=options.stop
        )
        timings["start"] = time.perf_counter() - ts
        if xs0 is not None:
            clock.emit(TracePoint(clock.elapsed(), obj0, -np.inf, "gradient"))
    elif start is not None:
        xs0, obj0 = problem.given_start(start)
        if xs0 is not None:
            clock.emit(TracePoint(clock.elapsed(), obj0, -np.inf, "start"))
    offset = clock.elapsed()
    problem.live_tree = Tree()  # filled as the search runs (the branching explorer draws it)
    tb = time.perf_counter()
    res = branch_and_bound(
        problem.network,
        problem.targets,
        problem.space,
        time_limit=max(0.05, float(seconds) - offset),
        stall_after=None if stall_after is None else max(0.0, stall_after - offset),
        mip_gap=options.mip_gap,
        abs_gap=options.abs_gap,
        start=xs0,
        on_progress=clock.relay(offset),
        stop=options.stop,
        seed=options.seed,
        threads=options.threads or 1,
        tree=problem.live_tree,
        inject=None if stream is None else (lambda: (stream.poll() or (None,))[0]),
        polished_start=isinstance(start, str) and start == "gradient",
    )
    clock.timings["bab"] = timings["bab"] = time.perf_counter() - tb
    status = "infeasible" if res.status == "infeasible" and res.x is None else res.status
    return answer(
        problem, clock, status, res.x, np.inf if status == "infeasible" else res.bound, "bab",
        f"{res.message}; {res.nodes} nodes", own=res.outputs, abs_gap=options.abs_gap,
        binaries=0, unstable=_root_unstable(problem, res, clock), bounds_method="crown",
        timings=timings, nodes=res.nodes, tree=res.tree,
    )  # fmt: skip
