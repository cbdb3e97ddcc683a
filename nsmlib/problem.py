r"""Inverse design as an exact MILP: the pipeline from a network and targets to a certificate.

.. math::

    \min_{x^1, \dots, x^k \in \mathcal{X}} \sum_{j=1}^k \|F(x^j) - t^j\|_1

over a design space :math:`\mathcal{X}` (:class:`nsmlib.design.DesignSpace`: the box, selection,
grids, linear constraints; several targets share one selection).

1. bounds on every pre-activation over the design box (:mod:`nsmlib.bounds`);
2. a starting design: a short batched gradient search, polished exactly on its linear piece and
   repaired onto the constraints (:mod:`nsmlib.start`);
3. the big-M MILP (:mod:`nsmlib.formulation`), solved by HiGHS from that start; or, for
   small fully discrete design spaces, exact enumeration of every grid point
   (:func:`nsmlib.enumeration.enumerate_grid`), a certified method in its own right; or, for
   few free inputs, nsmlib's own input-splitting branch-and-bound (:mod:`nsmlib.bab`), which
   certifies the paper's 4-ink gray targets in seconds where HiGHS's bound stays at 0;
4. the answer re-simulated through the network; the better of the MILP's design and the start
   (after polishing the MILP's design on its piece where the constraints allow) is returned with
   the MILP's dual bound.

``InverseProblem.model`` is the Pyomo form; touching it makes :meth:`InverseProblem.solve`
solve that model (with whatever the user added), otherwise the same constraints go to highspy as
sparse matrices.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from nsmlib.bounds import NetworkBounds, compute_bounds
from nsmlib.design import DesignSpace, InfeasibleDesignError, as_design_space
from nsmlib.enumeration import ENUMERATION_LIMIT, enumerate_grid, grid_size
from nsmlib.errors import DimensionError, InputError
from nsmlib.formulation.design_rows import InverseMilp, build_inverse_milp
from nsmlib.polish import polish
from nsmlib.problem_bab import BAB_MAX_INPUTS, BAB_SHARE, BAB_START_BUDGET, BabPathMixin
from nsmlib.readers import read_network
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import ABS_GAP, TracePoint, relative_gap, solve_highs
from nsmlib.start import starting_designs

METHODS = ("auto", "milp", "bab", "enumeration")
__all__ = [
    "BAB_MAX_INPUTS",
    "BAB_SHARE",
    "BAB_START_BUDGET",
    "METHODS",
    "InverseProblem",
    "check_targets",
    "invert",
]


def check_targets(network, target) -> np.ndarray:
    """Targets as a ``(k, outputs)`` array, validated."""
    t = np.asarray(target, dtype=np.float64)
    if t.ndim > 2:
        raise DimensionError(f"targets must be a vector or a matrix, got shape {t.shape}")
    t2 = np.atleast_2d(t)
    if t2.shape[1] != network.output_size:
        raise DimensionError(
            f"target has {t2.shape[1]} entries but the network has {network.output_size} outputs"
        )
    if not np.all(np.isfinite(t2)):
        raise InputError("the target holds NaN or infinite values")
    return t2


check_target = check_targets


class InverseProblem(BabPathMixin):
    """``min sum_j ||F(x^j) - t^j||_1`` over a design space, with bounds, a Pyomo model and a
    solver.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.readers.read_network` reads.
    target
        One target (one entry per network output) or a matrix of targets, one per row; several
        targets are solved together (each its own design, one shared selection).
    lower, upper
        The design box: a number or one value per input.
    bounds
        A bound method name (``"auto"``, ``"ibp"``, ``"lp"``, ``"milp"``) or precomputed
        :class:`~nsmlib.bounds.NetworkBounds` on the design space's bound box.
    bounds_budget
        Seconds that LP tightening may spend (``auto``); ``None`` takes 5 s.
    design
        A :class:`~nsmlib.design.DesignSpace` (instead of the box and the keywords below).
    select, grid, total, A_ub, b_ub, A_eq, b_eq, fixed
        Design constraints, see :class:`~nsmlib.design.DesignSpace`.
    """

    def __init__(
        self,
        network,
        target,
        lower=0.0,
        upper=1.0,
        bounds: str | NetworkBounds = "auto",
        bounds_budget: float | None = None,
        design: DesignSpace | None = None,
        **constraints,
    ) -> None:
        self.network = read_network(network)
        raw = np.asarray(target, dtype=np.float64)
        self.targets = check_targets(self.network, raw)
        self.multi = raw.ndim == 2
        self.space = as_design_space(self.network, lower, upper, design, **constraints)
        self.lower, self.upper = self.space.lower, self.space.upper
        self._bounds_spec = bounds
        self._bounds_budget = bounds_budget
        self._bounds: NetworkBounds | None = bounds if isinstance(bounds, NetworkBounds) else None
        self.live_tree = None  # the branch-and-bound's tree while (and after) it runs
        self._milp: InverseMilp | None = None
        self._model = None

    @property
    def target(self) -> np.ndarray:
        """The first (or only) target."""
        return self.targets[0]

    # -- pieces, built lazily ----------------------------------------------------------------
    @property
    def bounds(self) -> NetworkBounds:
        if self._bounds is None:
            opts = {}
            if self._bounds_spec in ("auto", "lp") and self._bounds_budget is not None:
                opts["time_budget"] = self._bounds_budget
            if self._bounds_spec == "milp":
                opts["space"] = self.space
            lo, up = self.space.bound_box()
            self._bounds = compute_bounds(self.network, lo, up, self._bounds_spec, **opts)
        return self._bounds

    @property
    def milp(self) -> InverseMilp:
        if self._milp is None:
            self._milp = build_inverse_milp(self.network, self.bounds, self.targets, self.space)
        return self._milp

    @property
    def model(self):
        """The Pyomo model (built on first access); add constraints to it before solving."""
        if self._model is None:
            if len(self.targets) > 1:
                raise InputError(
                    "the Pyomo model holds one target; solve several targets with path='matrix'"
                )
            from nsmlib.formulation.pyomo_model import build_pyomo

            self._model = build_pyomo(self.network, self.milp)
        return self._model

    def objective_of(self, xs: np.ndarray) -> float:
        """:math:`\\sum_j \\|F(x^j) - t^j\\|_1` re-simulated in float64."""
        xs = np.atleast_2d(xs)
        return float(np.abs(self.network.forward(xs) - self.targets).sum())

    def enumerable(self) -> int | None:
        """Number of grid points when every input is discrete, else ``None``."""
        return grid_size(self.space) if self.space.grid is not None else None

    # -- solving -------------------------------------------------------------------------------
    def starting_design(self, seed: int = 0, budget: float = 2.0, do_polish: bool = True):
        """Gradient search, polishing and repair; returns ``(xs, objective)`` (``xs`` is
        ``(k, n)``, or ``None`` when no repaired design satisfies the constraints)."""
        return starting_designs(
            self.network, self.targets, self.space, seed=seed, budget=budget, do_polish=do_polish
        )

    def _infeasible(self, exc, t0, trace, method) -> InversionResult:
        """The result of a problem whose design constraints admit no design."""
        return self._result(
            "infeasible",
            None,
            np.inf,
            time.perf_counter() - t0,
            trace,
            method,
            str(exc),
            binaries=0,
            unstable=[],
            bounds_method="-",
        )

    def _result(self, status, xs, bound, seconds, trace, method, message="", **kw):
        objective = self.objective_of(xs) if xs is not None else np.inf
        prediction = None if xs is None else self.network.forward(np.atleast_2d(xs))
        selected = None
        if self.space.select is not None and xs is not None:
            selected = [int(i) for i in np.flatnonzero((np.abs(np.atleast_2d(xs)) > 1e-9).any(0))]
        if xs is not None and not self.multi:
            xs, prediction = np.atleast_2d(xs)[0], prediction[0]
        gap = relative_gap(objective, bound, kw.pop("abs_gap", ABS_GAP))
        return InversionResult(
            status=status,
            x=xs,
            prediction=prediction,
            objective=objective,
            bound=bound,
            gap=gap,
            seconds=seconds,
            trace=trace,
            method=method,
            target=self.targets.copy() if self.multi else self.target.copy(),
            message=message,
            selected=selected,
            **kw,
        )

    def solve(
        self,
        time_limit: float = 60.0,
        threads: int | None = None,
        mip_gap: float = 1e-4,
        abs_gap: float = ABS_GAP,
        start: str | np.ndarray | None = "gradient",
        do_polish: bool = True,
        seed: int = 0,
        path: str = "auto",
        solver: str = "highs",
        method: str = "auto",
        on_progress: Callable[[TracePoint], None] | None = None,
        stop: threading.Event | None = None,
        log: bool = False,
        hybrid: bool | dict = False,
    ) -> InversionResult:
        """Solve and certify.

        Parameters
        ----------
        time_limit
            Wall seconds for the whole pipeline (bounds, start, build, solve); honoured.
        threads
            HiGHS threads.
        mip_gap
            Relative gap at which the solve stops (HiGHS's ``mip_rel_gap``).
        abs_gap
            Absolute gap at which the solve stops and below which the gap counts as 0.
        start
            ``"gradient"`` (default), a design (or one per target) to start from, or ``None``.
        do_polish
            Polish the start and the final design on their linear pieces (exact LPs).
        path
            ``"matrix"`` (highspy directly), ``"pyomo"`` (the Pyomo model), or ``"auto"``:
            Pyomo if :attr:`model` was touched, else matrices.
        solver
            ``"highs"`` or the name of any Pyomo solver (Pyomo path only).
        method
            ``"milp"``, ``"bab"`` (:mod:`nsmlib.bab`; boxes, fixed inputs and grids: other
            constraints fall back to the MILP, and the message says so), ``"enumeration"``
            (every grid point; fully discrete spaces only) or ``"auto"``: enumeration when
            every input is on a grid of at most :data:`~nsmlib.enumeration.ENUMERATION_LIMIT`
            points, else the branch-and-bound when at most :data:`BAB_MAX_INPUTS` inputs are
            free and it handles the constraints (for :data:`BAB_SHARE` of the time limit; if
            it has not certified by then, the MILP goes on from its design and the better of
            the two valid bounds is kept: ``method="bab+milp"``), else the MILP (always the
            MILP once a Pyomo model was touched, and for the hybrid).  The result's ``method``
            says which answered.
        on_progress
            Called with each :class:`TracePoint` (incumbent or bound change).
        stop
            Set this event to stop the solve; the best design so far is returned.
        hybrid
            Run the neural adjoint beside the MILP (:mod:`nsmlib.hybrid`) and hand every design
            of it that beats the incumbent to HiGHS during the solve; a dict sets its options
            (``starts``, ``init``, ``lr``, ``max_iter``, ``rounds``, ``polish``).  Matrix path
            only; the trace marks injected incumbents with source ``adjoint``.
        """
        t0 = time.perf_counter()
        if time_limit <= 0:
            raise InputError("time limit must be positive")
        if method not in METHODS:
            raise InputError(f"unknown method {method!r}; choose one of {METHODS}")
        deadline = t0 + float(time_limit)
        timings: dict[str, float] = {}
        trace: list[TracePoint] = []

        def emit(pt: TracePoint) -> None:
            trace.append(pt)
            if on_progress is not None:
                try:
                    on_progress(pt)
                except Exception:
                    pass

        try:
            self.space.check_feasible(time_limit=min(10.0, 0.2 * time_limit))
        except InfeasibleDesignError as exc:
            return self._infeasible(exc, t0, trace, method)

        n_grid = self.enumerable()
        use_enum = method == "enumeration" or (
            method == "auto"
            and n_grid is not None
            and n_grid <= ENUMERATION_LIMIT
            and self._model is None
        )
        if use_enum:
            if n_grid is None:
                raise InputError("enumeration needs every input on a grid (set grid for all)")
            te = time.perf_counter()
            try:
                xs, best, points = enumerate_grid(self.network, self.targets, self.space)
            except InfeasibleDesignError as exc:
                return self._infeasible(exc, t0, trace, "enumeration")
            timings["enumeration"] = time.perf_counter() - te
            seconds = time.perf_counter() - t0
            emit(TracePoint(seconds, best, best, "enumeration"))
            return self._result(
                "optimal",
                xs,
                best,
                seconds,
                trace,
                "enumeration",
                f"{points} feasible grid points evaluated",
                binaries=0,
                unstable=[],
                bounds_method="-",
                timings=timings,
            )

        note = ""
        if method == "bab" or (method == "auto" and self._prefers_bab(hybrid)):
            from nsmlib.bab import UnsupportedByBab
            from nsmlib.bab.solver import check_supported

            try:
                check_supported(self.space)
            except UnsupportedByBab as exc:
                if method == "bab":
                    note = f"{exc}; the MILP answered"
            else:
                portfolio = method == "auto"
                first = self._solve_bab(
                    t0,
                    BAB_SHARE * time_limit if portfolio else time_limit,
                    mip_gap,
                    abs_gap,
                    start,
                    seed,
                    threads,
                    stop,
                    emit,
                    trace,
                    hybrid,
                )
                stopped = stop is not None and stop.is_set()
                if not portfolio or first.certified or first.x is None or stopped:
                    return first
                return self._milp_after_bab(
                    first, t0, time_limit, threads, mip_gap, abs_gap, seed, path, solver,
                    stop, log, trace, emit, timings,
                )  # fmt: skip

        stream = None
        if hybrid:
            if path == "pyomo" or (path == "auto" and self._model is not None):
                raise InputError("the hybrid hands designs to highspy; use path='matrix'")
            stream = self._adjoint_stream(hybrid, seed)
        try:
            result = self._solve_milp(
                t0,
                deadline,
                timings,
                trace,
                emit,
                time_limit,
                threads,
                mip_gap,
                abs_gap,
                start,
                do_polish,
                seed,
                path,
                solver,
                stop,
                log,
                stream,
            )
        finally:
            if stream is not None:
                stream.close()
        if note:
            result.message = f"{note} ({result.message})" if result.message else note
        return result

    def _adjoint_stream(self, hybrid, seed: int):
        """The neural adjoint in its own process (:mod:`nsmlib.hybrid`) when ``hybrid``."""
        if not hybrid:
            return None
        from nsmlib.hybrid import AdjointStream

        opts = dict(hybrid) if isinstance(hybrid, dict) else {}
        opts.setdefault("seed", seed)
        return AdjointStream(self.network, self.targets, self.space, opts)

    def _given_start(self, start) -> tuple[np.ndarray | None, float]:
        """A user's starting design(s), validated: ``(xs, objective)``, or ``(None, inf)``
        when it violates the design constraints."""
        if isinstance(start, str):
            raise InputError(f"unknown start {start!r}; use 'gradient', a design or None")
        xs0 = np.atleast_2d(np.asarray(start, dtype=np.float64))
        if xs0.shape[1] != self.network.input_size:
            raise DimensionError(
                f"start has {xs0.shape[1]} entries but the network takes "
                f"{self.network.input_size} inputs"
            )
        if xs0.shape[0] != len(self.targets):
            raise DimensionError(f"{xs0.shape[0]} starting designs for {len(self.targets)} targets")
        xs0 = np.clip(xs0, *self.space.bound_box())
        if all(self.space.contains(x) for x in xs0):
            return xs0, self.objective_of(xs0)
        return None, np.inf

    def _solve_milp(
        self,
        t0,
        deadline,
        timings,
        trace,
        emit,
        time_limit,
        threads,
        mip_gap,
        abs_gap,
        start,
        do_polish,
        seed,
        path,
        solver,
        stop,
        log,
        stream,
    ) -> InversionResult:
        """Bounds, start, build and the HiGHS solve (with the adjoint stream, if any)."""
        if self._bounds is None and self._bounds_spec in ("auto", "lp"):
            if self._bounds_budget is None:
                self._bounds_budget = min(5.0, 0.25 * time_limit)
        tb = time.perf_counter()
        bounds = self.bounds
        timings["bounds"] = time.perf_counter() - tb

        xs0, obj0, source = None, np.inf, "start"
        ts = time.perf_counter()
        if isinstance(start, str) and start == "gradient":
            budget = max(0.05, min(2.0, 0.1 * time_limit))
            xs0, obj0 = self.starting_design(seed=seed, budget=budget, do_polish=do_polish)
            source = "gradient"
        elif start is not None:
            xs0, obj0 = self._given_start(start)
        timings["start"] = time.perf_counter() - ts
        if xs0 is not None:
            emit(TracePoint(time.perf_counter() - t0, obj0, -np.inf, source))
        if stream is not None:
            got = stream.poll()
            if got is not None and got[1] < obj0 - 1e-12:
                xs0, obj0 = got[0], float(got[1])
                emit(TracePoint(time.perf_counter() - t0, obj0, -np.inf, "adjoint"))

        if stop is not None and stop.is_set():
            return self._result(
                "interrupted",
                xs0,
                0.0,
                time.perf_counter() - t0,
                trace,
                "milp",
                "stopped before the MILP",
                binaries=0,
                unstable=bounds.unstable_per_layer(),
                bounds_method=bounds.method,
                timings=timings,
            )
        tbuild = time.perf_counter()
        use_pyomo = path == "pyomo" or (path == "auto" and self._model is not None)
        milp = self.milp
        if use_pyomo:
            model = self.model
        timings["build"] = time.perf_counter() - tbuild
        remaining = max(0.05, deadline - time.perf_counter())
        offset = time.perf_counter() - t0

        def relay(pt: TracePoint) -> None:
            if pt.source == "start":
                return
            emit(TracePoint(pt.seconds + offset, pt.incumbent, pt.bound, pt.source, pt.nodes))

        tsolve = time.perf_counter()
        start_vec = None
        if xs0 is not None:
            start_vec = milp.point(self.network, xs0, self.targets, self.space)
        inject = None
        if stream is not None:

            def inject():
                got = stream.poll()
                if got is None:
                    return None
                xs, obj = got[0], self.objective_of(got[0])
                return milp.point(self.network, xs, self.targets, self.space), obj, "adjoint"

        common = dict(
            time_limit=remaining,
            threads=threads,
            mip_gap=mip_gap,
            abs_gap=abs_gap,
            on_progress=relay,
            stop=stop,
        )
        if use_pyomo:
            from nsmlib.solvers.pyomo_solve import solve_pyomo

            start_map = None
            if start_vec is not None:
                start_map = {id(v): val for v, val in zip(model.columns, start_vec, strict=True)}
            out = solve_pyomo(model, solver=solver, start=start_map, **common)
            xs_milp = None
            if out.values is not None:
                vals = [model.x[i].value for i in range(self.network.input_size)]
                if all(v is not None for v in vals):
                    xs_milp = np.asarray(vals, dtype=np.float64)[None, :]
        else:
            out = solve_highs(
                milp.c,
                milp.A,
                milp.row_lower,
                milp.row_upper,
                milp.col_lower,
                milp.col_upper,
                milp.integrality,
                start=start_vec,
                inject=inject,
                log=log,
                **common,
            )
            xs_milp = None if out.values is None else out.values[milp.x_cols]
        timings["solve"] = time.perf_counter() - tsolve

        best_xs, best = None, np.inf
        if xs_milp is not None:
            xs_milp = self._snap(xs_milp)
            best_xs, best = xs_milp, self.objective_of(xs_milp)
            polishable = self.space.grid is None and not self.space.linear_rows()[3]
            if do_polish and polishable and not use_pyomo and time.perf_counter() < deadline:
                pol = self._polish_all(xs_milp)
                if pol is not None and self.objective_of(pol) < best:
                    best_xs, best = pol, self.objective_of(pol)
        if xs0 is not None and obj0 < best and not use_pyomo:
            best_xs, best = xs0, obj0
        if stream is not None:
            stream.poll()
            if stream.best is not None and out.status != "infeasible":
                xa = stream.best[0]
                if self.objective_of(xa) < best - 1e-12:
                    best_xs, best = xa, self.objective_of(xa)
        status = out.status
        bound = max(float(out.bound), 0.0)  # an L1 error is never negative
        if status == "infeasible":
            best_xs, best = None, np.inf
        gap = relative_gap(best, bound, abs_gap)
        if status in ("time_limit", "interrupted") and gap == 0.0:
            status = "optimal"
        if status == "optimal" and gap > max(mip_gap, 1e-9) * 1.0001:
            status = "time_limit"  # the final design's gap is what certifies, not HiGHS's word
        seconds = time.perf_counter() - t0
        if best_xs is not None and (not trace or best < trace[-1].incumbent - 1e-12):
            emit(TracePoint(seconds, best, bound, "polish"))
        elif trace and np.isfinite(bound) and bound > trace[-1].bound:
            emit(TracePoint(seconds, trace[-1].incumbent, bound, "milp"))
        return self._result(
            status,
            best_xs,
            bound,
            seconds,
            trace,
            "milp",
            out.message,
            abs_gap=abs_gap,
            binaries=milp.num_binaries,
            unstable=bounds.unstable_per_layer(),
            bounds_method=bounds.method,
            milp_objective=float(out.objective) if np.isfinite(out.objective) else None,
            timings=timings,
            nodes=out.nodes,
        )

    def start(self, on_progress: Callable[[TracePoint], None] | None = None, **options):
        """:meth:`solve` in a background thread: returns a :class:`~nsmlib.progress.SolveRun`
        to iterate for progress events, stop, and ask for the result."""
        from functools import partial

        from nsmlib.progress import SolveRun

        for key in ("on_progress", "stop"):
            if key in options:
                raise InputError(f"{key!r} is managed by the run; use its events and stop()")
        return SolveRun(partial(self.solve, **options), on_progress=on_progress)

    def _snap(self, xs: np.ndarray) -> np.ndarray:
        """Clip MILP designs into the box and onto the grid (removing solver round-off)."""
        lo, up = self.space.bound_box()
        xs = np.clip(np.atleast_2d(xs), lo, up)
        if self.space.select is not None:
            xs = np.where(np.abs(xs) <= 1e-9, 0.0, xs)
        if self.space.grid is not None:
            steps = self.space.steps
            g = steps > 0
            on = xs.copy()
            k = np.round((xs[:, g] - self.space.lower[g]) / steps[g])
            on[:, g] = self.space.lower[g] + k * steps[g]
            if self.space.select is not None:
                on[:, g] = np.where(np.abs(xs[:, g]) <= 1e-9, 0.0, on[:, g])
            xs = on
        return xs

    def _polish_all(self, xs: np.ndarray) -> np.ndarray | None:
        """Polish each design on its piece, keeping unselected inputs at zero."""
        out = xs.copy()
        lo, up = self.space.lower.copy(), self.space.upper.copy()
        if self.space.select is not None:
            on = (np.abs(xs) > 1e-9).any(axis=0)
            lo, up = np.where(on, lo, 0.0), np.where(on, up, 0.0)
        for i, v in self.space.fixed.items():
            lo[i] = up[i] = v
        for j, t in enumerate(self.targets):
            p = polish(self.network, xs[j], t, lo, up, max_pieces=3)
            if p.objective < float(np.abs(self.network.forward(xs[j]) - t).sum()):
                out[j] = p.x
        return out


def invert(network, target, lower=0.0, upper=1.0, bounds="auto", design=None, **options):
    """Certified inverse design: :class:`InverseProblem` built and solved in one call.

    Keywords of :class:`InverseProblem` (``select``, ``grid``, ``total``, ``A_ub``, ``b_ub``,
    ``A_eq``, ``b_eq``, ``fixed``) set design constraints; the rest go to
    :meth:`InverseProblem.solve`.
    """
    keys = ("select", "grid", "total", "A_ub", "b_ub", "A_eq", "b_eq", "fixed", "bounds_budget")
    cons = {k: options.pop(k) for k in keys if k in options}
    budget = cons.pop("bounds_budget", None)
    problem = InverseProblem(
        network, target, lower, upper, bounds=bounds, bounds_budget=budget, design=design, **cons
    )
    return problem.solve(**options)
