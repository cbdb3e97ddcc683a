r"""The worst case of a design as a problem kind: :class:`WorstCaseProblem` (``kind="worst"``).

For a design :math:`\hat x`, a target :math:`t` and a tolerance :math:`\epsilon`, the worst case
is (the paper's eq. 9)

.. math::

    \max_{x \in B} \|F(x) - t\|_1, \qquad
    B = [\max(\underline x, \hat x - \epsilon),\ \min(\overline x, \hat x + \epsilon)],

a maximisation of a convex function, so the absolute values need binaries too: with
:math:`d_k = y_k - t_k`, slack :math:`e_k` and :math:`s_k \in \{0, 1\}`,

.. math::

    e_k \ge d_k,\quad e_k \ge -d_k,\quad e_k \le d_k + M_k (1 - s_k),\quad
    e_k \le -d_k + M_k s_k,\qquad M_k = 2 \max(|\underline y_k - t_k|, |\overline y_k - t_k|),

which pins :math:`e_k = |d_k|` (outputs whose sign is fixed by the bounds need no binary).  The
network's bounds are computed on :math:`B`, which is small, so they are tight and few ReLUs stay
unstable.

The methods of :data:`nsmlib.methods.METHODS` that handle this kind (``kinds`` includes
``"worst"``: ``milp``, ``bab``, ``auto``) dispatch here on ``problem.kind``, with the same
:class:`~nsmlib.methods.options.SolveOptions` and :class:`~nsmlib.methods.options.SolveClock`
as an inversion, and return a :class:`WorstCase`:

* :func:`solve_worst_milp`: that MILP with HiGHS;
* :func:`solve_worst_bab`: the input-splitting search :func:`nsmlib.bab.worst.worst_bab`;
* :func:`solve_worst_portfolio`: the branch-and-bound for the budget's ``worst_bab`` stage,
  then, if it has not certified, the MILP from its worst design for the rest of the time; the
  smaller of the two upper bounds (each holds for every :math:`x \in B`) certifies
  (``bab+milp``).  ``auto`` runs it or the MILP by the rule of :mod:`nsmlib.methods.auto`.

Each starts from the worst of :math:`\hat x` and a short gradient ascent inside :math:`B` (the
budget's ``worst_start`` stage).  :func:`nsmlib.robustness.worst_case` is the public entry.

**Grids.** With ``grid``, perturbed designs stay on the design space's grid: the box
:math:`B` shrinks onto the grid points inside it, the branch-and-bound splits between grid
points, and the MILP gets integer columns :math:`x_i = \underline x_i + s_i k_i`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from nsmlib import validate
from nsmlib.bab.worst import Grid, ascent, worst_bab
from nsmlib.bounds.base import check_box
from nsmlib.design import DesignSpace, check_targets
from nsmlib.errors import DimensionError, InputError
from nsmlib.methods.kinds import WORST
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.network import NetworkDefinition
from nsmlib.result import TracePoint, relative_gap


@dataclass
class Box:
    """The perturbation box :math:`B` (shrunk onto the grid points inside it) and its grid."""

    lower: np.ndarray
    upper: np.ndarray
    grid: Grid

    @property
    def steps(self) -> np.ndarray:
        return self.grid.steps

    @property
    def origin(self) -> np.ndarray:
        return self.grid.origin

    def snap(self, X: np.ndarray) -> np.ndarray:
        """Designs (rows, or one) clipped into the box and rounded onto the grid."""
        X = np.asarray(X, dtype=np.float64)
        out = self.grid.snap(np.atleast_2d(X).copy(), self.lower[None], self.upper[None])
        return out[0] if X.ndim == 1 else out


class WorstCaseProblem:
    r""":math:`\max_{x \in B} \|F(x) - t\|_1` over the perturbation box of a design.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    design
        :math:`\hat x`, ``(n,)``, inside ``[lower, upper]``.
    target
        :math:`t`, ``(K,)``.
    eps
        The perturbation per coordinate, :math:`\epsilon > 0` (with ``relative`` a fraction
        of each input's range).
    lower, upper
        The design box; :math:`B` is clipped to it.
    bounds
        Bound method of the MILP's big-M constants (:func:`nsmlib.bounds.compute_bounds`).
    grid
        Grid steps per input (``0``: continuous): :math:`x \in B \cap \mathcal G`.
    relative
        ``eps`` is a fraction of each input's range.

    Attributes
    ----------
    kind
        ``"worst"``: the methods of :data:`nsmlib.methods.METHODS` dispatch on it.
    design, target, eps, box, note
        :math:`\hat x`, :math:`t`, the validated ``eps``, :math:`B` (:class:`Box`) and a note
        (``eps`` reaching past the design box on every side), all read-only by the methods.
    """

    kind = WORST

    def __init__(
        self,
        network: NetworkDefinition,
        design,
        target,
        eps: float,
        lower=0.0,
        upper=1.0,
        bounds: str = "auto",
        grid=None,
        relative: bool = False,
    ) -> None:
        self.network = network
        self.target = check_targets(network, target)[0]
        self.design, self.eps, self.box, self.note = perturbation_box(
            network, design, eps, lower, upper, grid, relative
        )
        self.bounds_method = bounds
        self.relative = bool(relative)

    @property
    def free_inputs(self) -> int:
        """Inputs that :math:`B` leaves free (a positive width)."""
        return int(np.sum(self.box.upper > self.box.lower))

    def objective_of(self, x: np.ndarray) -> float:
        """:math:`\\|F(x) - t\\|_1`, re-simulated."""
        return float(np.abs(self.network.forward(x) - self.target).sum())


def perturbation_box(net, design, eps, lower, upper, grid, relative=False) -> tuple:
    """Validate the design, ``eps`` and the box; return :math:`\\hat x`, eps, :math:`B`, a note.
    With ``relative`` the radius per input is ``eps`` times that input's range."""
    x0 = np.asarray(design, dtype=np.float64).reshape(-1)
    if x0.size != net.input_size:
        raise DimensionError(f"design has {x0.size} entries but the network takes {net.input_size}")
    if not np.all(np.isfinite(x0)):
        raise InputError("the design holds NaN or infinite values")
    eps = validate.positive(eps, "eps")
    lo_box, up_box = check_box(net, lower, upper)
    if np.any(x0 < lo_box - 1e-9) or np.any(x0 > up_box + 1e-9):
        raise InputError("the design lies outside the design box")
    note = ""
    radius = eps * (up_box - lo_box) if relative else eps
    if np.all(x0 - radius <= lo_box) and np.all(x0 + radius >= up_box):
        note = (
            f"eps {eps:g} reaches past the design box on every side: "
            "the worst case is over the whole box"
        )
    steps = DesignSpace.create(net.input_size, lo_box, up_box, grid=grid).steps
    g = Grid(lo_box.copy(), np.asarray(steps, dtype=np.float64))
    lo, up = g.shrink(np.maximum(lo_box, x0 - radius), np.minimum(up_box, x0 + radius))
    return x0, eps, Box(lo, up, g), note


@dataclass
class Part:
    """What one method returned: its status, worst design and upper bound."""

    method: str
    status: str
    x: np.ndarray | None
    bound: float
    binaries: int
    trace: list[TracePoint]
    nodes: int
    message: str


@dataclass
class WorstCase:
    """The certified worst case, as the methods return it (:func:`nsmlib.robustness.worst_case`
    makes it a :class:`~nsmlib.robustness.RobustnessResult`, whose fields these are).

    ``nominal`` is :math:`\\|F(\\hat x) - t\\|_1`; ``bound`` the least upper bound of the parts
    that ran; ``method`` their names joined by ``+``.
    """

    status: str
    nominal: float
    objective: float
    bound: float
    gap: float
    worst_design: np.ndarray
    prediction: np.ndarray
    seconds: float
    binaries: int
    trace: list[TracePoint] = field(default_factory=list)
    message: str = ""
    method: str = "milp"
    nodes: int = 0


def worst_start(problem: WorstCaseProblem, options: SolveOptions, clock: SolveClock) -> np.ndarray:
    """The worst of the design itself and a short gradient ascent inside the box (until the
    budget's ``worst_start`` stage ends)."""
    net, t, box = problem.network, problem.target, problem.box
    until = clock.budget.stage("worst_start").deadline
    found = ascent(net, t, box.lower, box.upper, seed=options.seed, deadline=until)
    cands = box.snap(np.vstack([problem.design, found]))
    vals = np.abs(net.forward(cands) - t).sum(axis=1)
    return cands[int(np.argmax(vals))]


def _live(clock: SolveClock, trace: list[TracePoint] | None, offset: float, sign: float = 1.0):
    """A progress callback of a search that started ``offset`` seconds after the clock: each
    event (negated for the MILP, which minimises) is kept in ``trace`` (unless ``None``) and
    passed to the caller's ``on_progress``."""

    def forward(p: TracePoint) -> None:
        pt = TracePoint(p.seconds + offset, sign * p.incumbent, sign * p.bound, p.source, p.nodes)
        if trace is not None:
            trace.append(pt)
        clock.announce(pt)

    return forward


def milp_part(problem, options, clock, start: np.ndarray, deadline: float) -> Part:
    """The worst-case MILP (module docstring) on the box with HiGHS, from ``start``, until
    ``deadline`` (:func:`time.perf_counter`)."""
    from nsmlib.methods.worst_milp import worst_milp

    t0 = time.perf_counter()
    m = worst_milp(problem, clock.budget.seconds("worst_bounds"), options.stop)
    trace: list[TracePoint] = []
    out = m.solve(
        start,
        time_limit=max(0.01, deadline - time.perf_counter()),
        threads=options.threads,
        mip_gap=options.mip_gap,
        stop=options.stop,
        on_progress=_live(clock, trace, t0 - clock.t0, sign=-1.0),
    )
    x = None if out.values is None else problem.box.snap(out.values[m.x_cols])
    bound = -out.bound if np.isfinite(out.bound) else np.inf
    return Part("milp", out.status, x, bound, m.binaries, trace, 0, out.message)


def bab_part(problem, options, clock, start: np.ndarray, deadline: float) -> Part:
    """The input-splitting search :func:`nsmlib.bab.worst.worst_bab` on the box, until
    ``deadline``."""
    box = problem.box
    t0 = time.perf_counter()
    offset = t0 - clock.t0
    r = worst_bab(
        problem.network,
        problem.target,
        box.lower,
        box.upper,
        steps=box.steps,
        origin=box.origin,
        time_limit=max(deadline - t0, 1e-3),
        mip_gap=options.mip_gap,
        threads=options.threads or 1,
        seed=options.seed,
        starts=start[None],
        ascent_starts=0,
        stop=options.stop,
        on_progress=_live(clock, None, offset),
    )
    trace = [
        TracePoint(p.seconds + offset, p.incumbent, p.bound, p.source, p.nodes) for p in r.trace
    ]
    return Part("bab", r.status, r.x, r.bound, 0, trace, r.nodes, r.message)


def solve_worst_milp(problem, options: SolveOptions, clock: SolveClock) -> WorstCase:
    """The MILP alone, for the whole time limit."""
    start = worst_start(problem, options, clock)
    return combine(
        problem, options, clock, start, [milp_part(problem, options, clock, start, clock.deadline)]
    )


def solve_worst_bab(problem, options: SolveOptions, clock: SolveClock) -> WorstCase:
    """The branch-and-bound alone, for the whole time limit."""
    start = worst_start(problem, options, clock)
    return combine(
        problem, options, clock, start, [bab_part(problem, options, clock, start, clock.deadline)]
    )


def solve_worst_portfolio(problem, options: SolveOptions, clock: SolveClock) -> WorstCase:
    """The branch-and-bound for the budget's ``worst_bab`` stage, then the MILP from its worst
    design for the time left unless the search certified (or the caller stopped it)."""
    start = worst_start(problem, options, clock)
    share = clock.budget.stage("worst_bab").deadline
    parts = [bab_part(problem, options, clock, start, share)]
    if parts[0].status != "optimal" and not options.stopped:
        parts.append(milp_part(problem, options, clock, parts[0].x, clock.deadline))
    return combine(problem, options, clock, start, parts)


def merged_trace(parts: list[Part]) -> list[TracePoint]:
    """The parts' traces in order, each later point kept no worse than what came before it
    (the worst design found and the smallest bound so far both hold)."""
    out: list[TracePoint] = []
    inc, bnd = -np.inf, np.inf
    for p in parts:
        for pt in p.trace:
            inc, bnd = max(inc, pt.incumbent), min(bnd, pt.bound)
            out.append(TracePoint(pt.seconds, inc, bnd, pt.source, pt.nodes))
    return out


def combine(problem, options, clock, start, parts: list[Part]) -> WorstCase:
    """One answer from the searches that ran: the worst design, the least bound."""
    net, mip_gap = problem.network, options.mip_gap
    cands = [start] + [p.x for p in parts if p.x is not None]
    vals = [problem.objective_of(x) for x in cands]
    i = int(np.argmax(vals))
    worst, objective = cands[i], vals[i]
    bound = max(min(p.bound for p in parts), objective)
    gap = relative_gap(bound, objective) if np.isfinite(bound) else float("inf")
    status = parts[-1].status
    if status in ("time_limit", "interrupted") and gap <= max(mip_gap, 1e-9) * 1.0001:
        status = "optimal"
    if status == "optimal" and gap > max(mip_gap, 1e-9) * 1.0001:
        status = "time_limit"
    note = "; ".join(v for v in (options.note, problem.note) if v)
    if len(parts) == 2:
        first = parts[0]
        how = "the MILP certified it" if status == "optimal" else "neither certified it"
        msg = f"branch-and-bound ({first.nodes} nodes, {first.message}), then the MILP; {how}"
        note = f"{note}; {msg}" if note else msg
    clock.trace[:] = merged_trace(parts)
    return WorstCase(
        status=status,
        nominal=problem.objective_of(problem.design),
        objective=objective,
        bound=bound,
        gap=gap,
        worst_design=worst,
        prediction=net.forward(worst),
        seconds=clock.elapsed(),
        binaries=int(sum(p.binaries for p in parts)),
        trace=clock.trace,
        message=note,
        method="+".join(p.method for p in parts),
        nodes=int(sum(p.nodes for p in parts)),
    )


__all__ = [
    "Box",
    "WorstCase",
    "WorstCaseProblem",
    "bab_part",
    "milp_part",
    "perturbation_box",
    "solve_worst_bab",
    "solve_worst_milp",
    "solve_worst_portfolio",
]
