r"""The method ``milp``: the exact big-M MILP, solved by HiGHS from a polished start.

1. bounds on every pre-activation over the design box (:mod:`nsmlib.bounds`; ``auto`` and
   ``lp`` get at most a quarter of the time limit, 5 s at most);
2. a starting design: a short batched gradient search, polished exactly on its linear piece and
   repaired onto the constraints (:func:`nsmlib.heuristics.start.starting_designs`), or the
   caller's design;
3. the MILP (:func:`nsmlib.formulation.design_rows.build_inverse_milp`) solved by highspy from
   the matrices, or the Pyomo model (:mod:`nsmlib.formulation.pyomo_model`) when the caller
   touched it; with ``hybrid`` the neural adjoint runs beside it
   (:mod:`nsmlib.methods.hybrid`) and its designs reach HiGHS during the solve (with
   ``hybrid={"wait": True}`` HiGHS starts from the adjoint's first design, waiting for it
   within the time limit: the hybrid's first incumbent is then the adjoint's by construction);
4. the answer: the MILP's design moved onto the grid (:func:`nsmlib.design.snap_designs`),
   polished on its piece where the constraints allow; the best of it, the start and the
   adjoint's designs is returned with the MILP's dual bound :math:`\beta \ge 0` and the gap
   :math:`(f - \beta) / |f|` of the re-simulated objective :math:`f`.  HiGHS's word
   ``optimal`` is not taken when that gap exceeds the requested one.
"""

from __future__ import annotations

import time
from contextlib import nullcontext

import numpy as np

from nsmlib.errors import InputError
from nsmlib.methods.answer import answer
from nsmlib.methods.budget import (  # the shares of the time: one table, nsmlib.methods.budget
    BOUNDS_CAP,
    BOUNDS_MAX,
    BOUNDS_SHARE,
    START_ALLOWANCE,
    START_MAX,
    START_SHARE,
)
from nsmlib.methods.kinds import INVERSE, WORST, kind_of, solves
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.methods.start import start_design
from nsmlib.result import InversionResult, TracePoint, relative_gap

__all__ = [
    "BOUNDS_CAP",
    "BOUNDS_MAX",
    "BOUNDS_SHARE",
    "BUILD_MARGIN",
    "START_ALLOWANCE",
    "START_MAX",
    "START_SHARE",
    "adjoint_stream",
    "milp_from",
    "solve_milp",
    "uses_pyomo",
]

BUILD_MARGIN = 3.0
"""With several targets, the MILP (one network copy per target) is built only when one copy's
build time, times the targets, times this margin fits in the time left: the build itself
(about 1.5 times the copies' own time, for stacking them) and as long again for HiGHS to take
the model in and presolve it, which it does not interrupt."""


def uses_pyomo(problem, options: SolveOptions) -> bool:
    """The Pyomo path: asked for, or ``auto`` once the caller touched the Pyomo model."""
    return options.path == "pyomo" or (options.path == "auto" and problem.has_model)


def adjoint_stream(problem, options: SolveOptions):
    """The neural adjoint in its own process (:mod:`nsmlib.methods.hybrid`), or a null
    context without ``hybrid``."""
    if not options.hybrid:
        return nullcontext(None)
    from nsmlib.methods.hybrid import AdjointStream

    opts = dict(options.hybrid) if isinstance(options.hybrid, dict) else {}
    opts.setdefault("seed", options.seed)
    return AdjointStream(problem.network, problem.targets, problem.space, opts)


@solves(INVERSE, WORST)
def solve_milp(problem, options: SolveOptions, clock: SolveClock | None = None) -> InversionResult:
    """HiGHS on the exact MILP (with the neural adjoint beside it when ``options.hybrid``; a
    worst case's MILP for a :class:`~nsmlib.methods.worst.WorstCaseProblem`)."""
    clock = clock or SolveClock(options)
    if kind_of(problem) == WORST:
        from nsmlib.methods.worst import solve_worst_milp

        return solve_worst_milp(problem, options, clock)
    if options.hybrid and uses_pyomo(problem, options):
        raise InputError("the hybrid hands designs to highspy; use path='matrix'")
    with adjoint_stream(problem, options) as stream:
        return milp_from(problem, options, clock, options.start, stream)


def _first_adjoint(stream, clock, options):
    """The adjoint's best design so far, ``(xs, objective, stamp)`` or ``None``; with
    ``hybrid={"wait": ...}`` (``True``: up to the deadline; a number: at most that many
    seconds) it waits for the first one, unless the adjoint ends, the caller stops the solve or
    the time runs out."""
    got = stream.poll()
    wait = options.hybrid.get("wait", False) if isinstance(options.hybrid, dict) else False
    if got is not None or wait is False or wait is None:
        return got
    until = clock.deadline if wait is True else min(clock.deadline, time.perf_counter() + wait)
    while got is None and not stream.finished and not options.stopped:
        if time.perf_counter() >= until:
            break
        time.sleep(0.02)
        got = stream.poll()
    return got


def _start(problem, options, clock, start, stream):
    """The starting design ``(xs, objective)`` (:func:`nsmlib.methods.start.start_design`,
    for the budget's ``start`` stage), bettered by the adjoint's first design with ``hybrid``."""
    got = start_design(
        problem, options, clock, start, clock.budget.stage("start"), do_polish=options.do_polish
    )
    clock.timings["start"] = got.seconds
    xs0, obj0 = got.xs, got.objective
    if stream is not None:
        got = _first_adjoint(stream, clock, options)
        if got is not None and got[1] < obj0 - 1e-12:
            xs0, obj0 = got[0], float(got[1])
            clock.emit(TracePoint(clock.elapsed(), obj0, -np.inf, "adjoint"))
    return xs0, obj0


def _run_solver(problem, options, clock, milp, pyomo, start_vec, stream):
    """One HiGHS solve (highspy or Pyomo): ``(output, designs, own outputs)``."""
    network = problem.network
    inject = None
    if stream is not None:

        def inject():
            got = stream.poll()
            if got is None:
                return None
            xs = got[0]
            point = milp.point(network, xs, problem.targets, problem.space)
            return point, problem.objective_of(xs), "adjoint"

    common = dict(
        time_limit=clock.budget.seconds("solve"),
        threads=options.threads,
        mip_gap=options.mip_gap,
        abs_gap=options.abs_gap,
        on_progress=clock.relay(clock.elapsed(), skip=("start",)),
        stop=options.stop,
    )
    if pyomo:
        from nsmlib.solvers.pyomo_solve import solve_pyomo

        model = problem.model
        start_map = None
        if start_vec is not None:
            start_map = {id(v): val for v, val in zip(model.columns, start_vec, strict=True)}
        out = solve_pyomo(model, solver=options.solver, start=start_map, **common)
        if out.values is None:
            return out, None, None
        xs = [model.x[i].value for i in range(network.input_size)]
        ys = [model.y[k].value for k in range(network.output_size)]
        if any(v is None for v in xs):
            return out, None, None
        own = None if any(v is None for v in ys) else np.asarray(ys, dtype=np.float64)[None]
        return out, np.asarray(xs, dtype=np.float64)[None, :], own
    from nsmlib.solvers.highs import solve_highs

    out = solve_highs(
        milp.c, milp.A, milp.row_lower, milp.row_upper, milp.col_lower, milp.col_upper,
        milp.integrality, start=start_vec, inject=inject, log=options.log, **common,
    )  # fmt: skip
    if out.values is None:
        return out, None, None
    return out, out.values[milp.x_cols], out.values[milp.y_cols]


def _no_time_for_milp(problem, clock, pyomo: bool) -> str:
    """Why the MILP is not even built (the clock has run out, or building one network copy per
    target would take longer than the time left), or ``""``."""
    if clock.remaining() <= 0.0:
        return "time limit reached before the MILP"
    k = len(problem.targets)
    if k == 1 or pyomo or problem._milp is not None:
        return ""
    from nsmlib.formulation.matrix import build_milp

    t = time.perf_counter()
    build_milp(problem.network, problem.bounds, target=problem.targets[0])
    estimate = (time.perf_counter() - t) * k * BUILD_MARGIN
    if estimate < clock.remaining():
        return ""
    return (
        f"time limit: no time left to build the MILP of {k} targets (about {estimate:.1f} s); "
        "the starting designs are returned"
    )


def _bounds(problem, options, clock):
    """The problem's bounds, tightened (when still to be computed by a time-budgeted method)
    for the budget's ``bounds`` stage unless the problem was given a budget, and never longer
    than its ``bounds_cap`` stage."""
    default = clock.budget.seconds("bounds") if problem.bounds_pending else None
    tb = time.perf_counter()
    cap = clock.budget.seconds("bounds_cap")
    bounds = problem.bounds_within(cap, options.stop, default_budget=default)
    clock.timings["bounds"] = time.perf_counter() - tb
    return bounds


def milp_from(problem, options, clock, start, stream=None) -> InversionResult:
    """Bounds, start, build and the HiGHS solve, from ``start`` (``"gradient"``, designs or
    ``None``) and with an adjoint ``stream`` (or ``None``)."""
    bounds = _bounds(problem, options, clock)
    xs0, obj0 = _start(problem, options, clock, start, stream)
    info = dict(unstable=bounds.unstable_per_layer(), bounds_method=bounds.method)
    if options.stopped:
        return answer(
            problem, clock, "interrupted", xs0, 0.0, "milp", "stopped before the MILP",
            binaries=0, **info,
        )  # fmt: skip
    pyomo = uses_pyomo(problem, options)
    short = _no_time_for_milp(problem, clock, pyomo)
    if short:
        if xs0 is not None:
            clock.emit(TracePoint(clock.elapsed(), obj0, 0.0, "start"))
        return answer(
            problem, clock, "time_limit", xs0, 0.0, "milp", short, binaries=0, **info
        )  # fmt: skip
    tbuild = time.perf_counter()
    milp = problem.milp
    if pyomo:
        problem.model  # noqa: B018  (built now, so its time counts as build time)
    clock.timings["build"] = time.perf_counter() - tbuild
    tsolve = time.perf_counter()
    start_vec = None
    if xs0 is not None:
        start_vec = milp.point(problem.network, xs0, problem.targets, problem.space)
    out, xs_milp, own_milp = _run_solver(problem, options, clock, milp, pyomo, start_vec, stream)
    clock.timings["solve"] = time.perf_counter() - tsolve

    best_xs, best, own = None, np.inf, None
    if xs_milp is not None:
        from nsmlib.design import snap_designs

        best_xs = snap_designs(problem.space, xs_milp)
        best, own = problem.objective_of(best_xs), own_milp
        polishable = problem.space.grid is None and not problem.space.linear_rows()[3]
        if options.do_polish and polishable and not pyomo and time.perf_counter() < clock.deadline:
            pol = problem.polish_all(best_xs, deadline=clock.deadline)
            if pol is not None and problem.objective_of(pol) < best:
                best_xs, best, own = pol, problem.objective_of(pol), None
    if xs0 is not None and obj0 < best and not pyomo:
        best_xs, best, own = xs0, obj0, None
    if stream is not None:
        stream.poll()
        if stream.best is not None and out.status != "infeasible":
            xa = stream.best[0]
            if problem.objective_of(xa) < best - 1e-12:
                best_xs, best, own = xa, problem.objective_of(xa), None
    status = out.status
    bound = max(float(out.bound), 0.0)  # an L1 error is never negative
    if status == "infeasible":
        best_xs, best, own = None, np.inf, None
    gap = relative_gap(best, bound, options.abs_gap)
    if status in ("time_limit", "interrupted") and gap == 0.0:
        status = "optimal"
    if status == "optimal" and gap > max(options.mip_gap, 1e-9) * 1.0001:
        status = "time_limit"  # the final design's gap is what certifies, not HiGHS's word
    trace = clock.trace
    if best_xs is not None and (not trace or best < trace[-1].incumbent - 1e-12):
        clock.emit(TracePoint(clock.elapsed(), best, bound, "polish"))
    elif trace and np.isfinite(bound) and bound > trace[-1].bound:
        clock.emit(TracePoint(clock.elapsed(), trace[-1].incumbent, bound, "milp"))
    return answer(
        problem, clock, status, best_xs, bound, "milp", out.message, own=own,
        abs_gap=options.abs_gap, binaries=milp.num_binaries,
        milp_objective=float(out.objective) if np.isfinite(out.objective) else None,
        nodes=out.nodes, **info,
    )  # fmt: skip
