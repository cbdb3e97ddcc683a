r"""Inverse design as an exact MILP: the pipeline from a network and targets to a certificate.

.. math::

    \min_{x^1, \dots, x^k \in \mathcal{X}} \sum_{j=1}^k \|F(x^j) - t^j\|_1

over a design space :math:`\mathcal{X}` (:class:`nsmlib.design.DesignSpace`: the box, selection,
grids, linear constraints; several targets share one selection).

1. bounds on every pre-activation over the design box (:mod:`nsmlib.bounds`);
2. a starting design: a short batched gradient search, polished exactly on its linear piece and
   repaired onto the constraints (:mod:`nsmlib.heuristics.start`);
3. a solve method from the registry :data:`nsmlib.methods.METHODS`: the big-M MILP
   (:mod:`nsmlib.formulation`) solved by HiGHS from that start, exact enumeration of every grid
   point of small fully discrete spaces, or nsmlib's own input-splitting branch-and-bound
   (:mod:`nsmlib.bab`); ``auto`` chooses by the rule of :mod:`nsmlib.methods.auto`;
4. the answer re-simulated through the network and checked against the method's own outputs
   (:mod:`nsmlib.methods.answer`).

``InverseProblem.model`` is the Pyomo form; touching it makes :meth:`InverseProblem.solve`
solve that model (with whatever the user added), otherwise the same constraints go to highspy as
sparse matrices.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from nsmlib.bounds import NetworkBounds, compute_bounds
from nsmlib.design import DesignSpace, InfeasibleDesignError, as_design_space, check_targets
from nsmlib.errors import DimensionError, InputError
from nsmlib.heuristics.gradient import gradient_search
from nsmlib.heuristics.polish import polish
from nsmlib.heuristics.start import design_rows, repair_designs, starting_designs
from nsmlib.methods import BAB_MAX_INPUTS, BAB_SHARE, METHODS, SolveClock, SolveOptions
from nsmlib.methods.answer import infeasible
from nsmlib.methods.enumeration import grid_size
from nsmlib.methods.interrupt import sigint_stops
from nsmlib.methods.kinds import INVERSE
from nsmlib.result import ABS_GAP, InversionResult, TracePoint
from nsmlib.shipped import read_network

SAMPLED_STARTS = 256
"""Seeded uniform designs whose best is the start of a target that the gradient start had no
time for (:meth:`InverseProblem.starting_design`)."""

GRADIENT_STEP_COST = 30.0
"""One step of the gradient start (64 designs, forward and backward) costs about this many
forward passes of one design; when that exceeds a target's budget (the convolutional
``metasurface-8cyl``, whose layers the search multiplies densely, under a short time limit),
the start takes the best sampled design instead (:meth:`InverseProblem.sampled_designs`)."""

if TYPE_CHECKING:  # the formulation (scipy.sparse) loads when a MILP is built
    from nsmlib.formulation.design_rows import InverseMilp

__all__ = [
    "BAB_MAX_INPUTS",
    "BAB_SHARE",
    "METHODS",
    "InverseProblem",
    "check_targets",
    "invert",
]


class InverseProblem:
    """``min sum_j ||F(x^j) - t^j||_1`` over a design space, with bounds, a Pyomo model and a
    solver.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
    target
        One target (one entry per network output) or a matrix of targets, one per row; several
        targets are solved together (each its own design, one shared selection).
    lower, upper
        The design box: a number or one value per input.
    bounds
        A bound method name (``"auto"``, ``"ibp"``, ``"lp"``, ``"milp"``) or precomputed
        :class:`~nsmlib.bounds.NetworkBounds` on the design space's bound box.
    bounds_budget
        Seconds that LP or MILP tightening may spend (``auto``, ``lp``, ``milp``); ``None``
        takes the solve's ``bounds`` stage (:mod:`nsmlib.methods.budget`: a quarter of the
        time left, at most 5 s; the MILP's remaining neurons keep their LP bounds: compute
        longer ones with :func:`~nsmlib.bounds.compute_bounds` and pass them as ``bounds``).
    design
        A :class:`~nsmlib.design.DesignSpace` (instead of the box and the keywords below).
    methods
        Entries that add to or replace :data:`nsmlib.methods.METHODS` for this problem: a
        name mapped to a callable ``method(problem, options) -> InversionResult``.
    select, grid, total, A_ub, b_ub, A_eq, b_eq, fixed
        Design constraints, see :class:`~nsmlib.design.DesignSpace`.

    Attributes
    ----------
    kind
        ``"inverse"``: the problem kind that the methods of :data:`nsmlib.methods.METHODS`
        dispatch on (:mod:`nsmlib.methods.kinds`; the worst case of a design is ``"worst"``).
        A method never assigns attributes of the problem: the problem builds its bounds, MILP
        and Pyomo model itself on first use, and the branch-and-bound's live tree reaches the
        caller through ``on_progress`` (:class:`~nsmlib.methods.options.TreeEvent`).
    """

    kind = INVERSE

    def __init__(
        self,
        network,
        target,
        lower=0.0,
        upper=1.0,
        bounds: str | NetworkBounds = "auto",
        bounds_budget: float | None = None,
        design: DesignSpace | None = None,
        methods: dict[str, Callable] | None = None,
        **constraints,
    ) -> None:
        self.network = read_network(network)
        raw = np.asarray(target, dtype=np.float64)
        self.targets = check_targets(self.network, raw)
        self.multi = raw.ndim == 2
        self.space = as_design_space(self.network, lower, upper, design, **constraints)
        self.lower, self.upper = self.space.lower, self.space.upper
        self.methods = METHODS.extended(methods)  # a copy, labels and descriptions kept
        self._bounds_spec = bounds
        self._bounds_budget = bounds_budget
        self._bounds: NetworkBounds | None = bounds if isinstance(bounds, NetworkBounds) else None
        self._milp: InverseMilp | None = None
        self._model = None

    @property
    def target(self) -> np.ndarray:
        """The first (or only) target."""
        return self.targets[0]

    # -- pieces, built lazily ----------------------------------------------------------------
    @property
    def bounds(self) -> NetworkBounds:
        """Pre-activation bounds on the design space's bound box (computed on first use)."""
        return self.bounds_within()

    def bounds_within(
        self,
        seconds: float | None = None,
        stop: threading.Event | None = None,
        default_budget: float | None = None,
    ) -> NetworkBounds:
        """:attr:`bounds`, computed (on first use) within ``seconds`` at most: a time-budgeted
        method (``auto``, ``lp``, ``milp``) gets the smaller of its budget and ``seconds``, and
        stops early once ``stop`` is set (the neurons left keep sound looser bounds).  Its
        budget is the problem's ``bounds_budget``, or ``default_budget`` when the problem was
        built without one (a solve passes its clock's ``bounds`` stage,
        :mod:`nsmlib.methods.budget`)."""
        if self._bounds is None:
            opts = {}
            budget = self._bounds_budget if self._bounds_budget is not None else default_budget
            if seconds is not None:
                budget = max(0.0, seconds) if budget is None else min(budget, max(0.0, seconds))
            if self._bounds_spec in ("auto", "lp", "milp"):
                if budget is not None:
                    opts["time_budget"] = max(budget, 1e-3)
                if stop is not None:
                    opts["stop"] = stop
            if self._bounds_spec == "milp":
                opts["space"] = self.space
            lo, up = self.space.bound_box()
            self._bounds = compute_bounds(self.network, lo, up, self._bounds_spec, **opts)
        return self._bounds

    @property
    def bounds_pending(self) -> bool:
        """Whether the bounds are still to be computed by a time-budgeted method."""
        return self._bounds is None and self._bounds_spec in ("auto", "lp", "milp")

    @property
    def milp(self) -> InverseMilp:
        """The MILP as sparse matrices (built on first use)."""
        if self._milp is None:
            from nsmlib.formulation.design_rows import build_inverse_milp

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

    @property
    def has_model(self) -> bool:
        """Whether the Pyomo model was built (then ``auto`` solves it, with what was added)."""
        return self._model is not None

    def objective_of(self, xs: np.ndarray) -> float:
        """:math:`\\sum_j \\|F(x^j) - t^j\\|_1` re-simulated in float64."""
        xs = np.atleast_2d(xs)
        return float(np.abs(self.network.forward(xs) - self.targets).sum())

    def enumerable(self) -> int | None:
        """Number of grid points when every input is discrete, else ``None``."""
        return grid_size(self.space) if self.space.grid is not None else None

    # -- designs --------------------------------------------------------------------------------
    def starting_design(
        self,
        seed: int = 0,
        budget: float = 2.0,
        do_polish: bool = True,
        deadline: float | None = None,
        stop: threading.Event | None = None,
    ):
        """Gradient search, polishing and repair; returns ``(xs, objective)`` (``xs`` is
        ``(k, n)``, or ``None`` when no repaired design satisfies the constraints).

        Each target gets ``budget / k`` seconds of gradient search (at least 0.05), then its
        polish.  With a ``deadline`` (:func:`time.perf_counter`), or once ``stop`` is set, no
        target's search or polishing piece starts after it: the targets not reached take the
        best of :data:`SAMPLED_STARTS` seeded designs of the box, all evaluated in one batched
        forward pass (a matrix of 2,000 targets gets its starts in well under a second instead
        of 2,000 searches).
        """
        if deadline is None and stop is None:
            return starting_designs(
                self.network, self.targets, self.space, seed=seed, budget=budget,
                do_polish=do_polish,
            )  # fmt: skip
        until = np.inf if deadline is None else float(deadline)
        network, space, targets = self.network, self.space, self.targets
        k = len(targets)
        per = max(0.05, budget / k)
        rows = design_rows(space)
        xs = np.empty((k, network.input_size))
        probe = time.perf_counter()
        network.forward(0.5 * (space.lower + space.upper)[None])
        searching = GRADIENT_STEP_COST * (time.perf_counter() - probe) < per
        reached = 0
        for j, t in enumerate(targets):
            now = time.perf_counter()
            if now >= until or (stop is not None and stop.is_set()):
                break
            if searching:
                g = gradient_search(
                    network, t, space.lower, space.upper, seed=seed + j,
                    time_budget=min(per, until - now), rows=rows,
                )  # fmt: skip
                x, value = g.x, g.objective
            else:  # one gradient step would take longer than the budget: sampled designs
                x = self.sampled_designs(seed, t[None])[0]
                value = float(np.abs(network.forward(x[None])[0] - t).sum())
            if do_polish:
                p = polish(network, x, t, space.lower, space.upper, rows=rows, deadline=until)
                if p.objective <= value:
                    x = p.x
            xs[j] = x
            reached += 1
        if reached < k:
            xs[reached:] = self.sampled_designs(seed, targets[reached:])
        late = time.perf_counter() >= until
        return repair_designs(network, xs, targets, space, do_polish=do_polish and not late)

    def sampled_designs(self, seed: int, targets: np.ndarray | None = None) -> np.ndarray:
        """For each target (default: all), the best of the box centre and
        :data:`SAMPLED_STARTS` seeded uniform designs of the design box, ``(k, n)`` (one
        forward pass; the designs are moved onto the constraints by the caller's repair)."""
        from nsmlib.bounds.crown import array_net

        targets = self.targets if targets is None else np.atleast_2d(targets)
        lo, up = self.space.bound_box()
        rng = np.random.default_rng([int(seed), 7919])
        U = lo + rng.random((SAMPLED_STARTS, lo.size)) * (up - lo)
        U[0] = 0.5 * (lo + up)
        Y = array_net(self.network).forward(U)  # convolutions as sparse products
        out = np.empty((len(targets), lo.size))
        chunk = max(1, 2_000_000 // max(1, Y.size))
        for a in range(0, len(targets), chunk):
            d = np.abs(Y[None, :, :] - targets[a : a + chunk, None, :]).sum(-1)
            out[a : a + chunk] = U[np.argmin(d, axis=1)]
        return out

    def given_start(self, start) -> tuple[np.ndarray | None, float]:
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

    def polish_all(self, xs: np.ndarray, deadline: float | None = None) -> np.ndarray | None:
        """Polish each design on its piece, keeping unselected inputs at zero; with a
        ``deadline`` (:func:`time.perf_counter`) the designs not reached by then stay as
        they are."""
        out = xs.copy()
        lo, up = self.space.lower.copy(), self.space.upper.copy()
        if self.space.select is not None:
            on = (np.abs(xs) > 1e-9).any(axis=0)
            lo, up = np.where(on, lo, 0.0), np.where(on, up, 0.0)
        for i, v in self.space.fixed.items():
            lo[i] = up[i] = v
        for j, t in enumerate(self.targets):
            if deadline is not None and time.perf_counter() >= deadline:
                break
            p = polish(self.network, xs[j], t, lo, up, max_pieces=3, deadline=deadline)
            if p.objective < float(np.abs(self.network.forward(xs[j]) - t).sum()):
                out[j] = p.x
        return out

    # -- solving -------------------------------------------------------------------------------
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
            A name of :data:`nsmlib.methods.METHODS`: ``"milp"``, ``"bab"`` (boxes, fixed
            inputs and grids: other constraints fall back to the MILP, and the message says
            so), ``"enumeration"`` (fully discrete spaces only) or ``"auto"``, whose rule is
            stated once, in :mod:`nsmlib.methods.auto`.  The result's ``method`` says which
            answered.
        on_progress
            Called with each :class:`TracePoint` (incumbent or bound change).
        stop
            Set this event to stop the solve; the best design so far is returned with status
            ``interrupted`` (unless it is certified by then).  In the main thread Ctrl-C
            (SIGINT) sets it too, while the solve runs (:mod:`nsmlib.methods.interrupt`; a
            second Ctrl-C raises ``KeyboardInterrupt``).
        hybrid
            Run the neural adjoint beside the MILP (:mod:`nsmlib.methods.hybrid`) and hand every
            design of it that beats the incumbent to HiGHS during the solve; a dict sets its options
            (``starts``, ``init``, ``lr``, ``max_iter``, ``rounds``, ``polish``, and
            ``wait``: ``True`` or seconds, HiGHS starts only once the adjoint's first design has
            arrived, within the time limit, so that it starts from it).  Matrix path only; the
            trace marks injected incumbents with source ``adjoint``.
        """
        options = SolveOptions(
            time_limit=time_limit, threads=threads, mip_gap=mip_gap, abs_gap=abs_gap,
            start=start, do_polish=do_polish, seed=seed, path=path, solver=solver,
            method=method, on_progress=on_progress, stop=stop, log=log, hybrid=hybrid,
        )  # fmt: skip
        return self.solve_with(options)

    def solve_with(self, options: SolveOptions) -> InversionResult:
        """:meth:`solve` with its options in one :class:`~nsmlib.methods.SolveOptions`."""
        run = self.methods.get(options.method)
        if run is None:
            raise InputError(
                f"unknown method {options.method!r}; choose one of {tuple(self.methods)}"
            )
        clock = SolveClock(options)
        try:
            self.space.check_feasible(time_limit=clock.budget.seconds("feasibility"))
        except InfeasibleDesignError as exc:
            return infeasible(self, clock, exc, options.method)
        own_stop = options.stop is None
        with sigint_stops(options.stop) as stop:  # Ctrl-C: the best design, "interrupted"
            options.stop = stop
            try:
                result = run(self, options, clock)
            finally:
                if own_stop:
                    options.stop = None
        if stop.is_set() and result.status == "time_limit":
            result.status = "interrupted"  # stopped by the caller, not by the clock
        return result

    def start(self, on_progress: Callable[[TracePoint], None] | None = None, **options):
        """:meth:`solve` in a background thread: returns a :class:`~nsmlib.methods.run.SolveRun`
        to iterate for progress events, stop, and ask for the result."""
        from functools import partial

        from nsmlib.methods.run import SolveRun

        for key in ("on_progress", "stop"):
            if key in options:
                raise InputError(f"{key!r} is managed by the run; use its events and stop()")
        return SolveRun(partial(self.solve, **options), on_progress=on_progress)


def invert(network, target, lower=0.0, upper=1.0, bounds="auto", design=None, **options):
    """Certified inverse design: :class:`InverseProblem` built and solved in one call.

    Keywords of :class:`InverseProblem` (``select``, ``grid``, ``total``, ``A_ub``, ``b_ub``,
    ``A_eq``, ``b_eq``, ``fixed``, ``methods``) set design constraints and methods; the rest go
    to :meth:`InverseProblem.solve`.
    """
    keys = ("select", "grid", "total", "A_ub", "b_ub", "A_eq", "b_eq", "fixed", "bounds_budget")
    cons = {k: options.pop(k) for k in keys if k in options}
    budget = cons.pop("bounds_budget", None)
    methods = options.pop("methods", None)
    problem = InverseProblem(
        network, target, lower, upper, bounds=bounds, bounds_budget=budget, design=design,
        methods=methods, **cons,
    )  # fmt: skip
    return problem.solve(**options)
