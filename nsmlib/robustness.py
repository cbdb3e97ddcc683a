r"""Provable robustness of a design under fabrication perturbation (the paper's eq. 9).

For a design :math:`\hat x`, a target :math:`t` and a tolerance :math:`\epsilon`, the worst case is

.. math::

    \max_{x \in B} \|F(x) - t\|_1, \qquad
    B = [\max(\underline x, \hat x - \epsilon),\ \min(\overline x, \hat x + \epsilon)],

a maximisation of a convex function, whose MILP (absolute values pinned by sign binaries, the
network's bounds computed on the small box :math:`B`) is stated in :mod:`nsmlib.methods.worst`.
The result is certified like an inversion: the worst design found (re-simulated) and the dual
bound above which no perturbation can go.

**A problem kind.** :func:`worst_case` builds a
:class:`~nsmlib.methods.worst.WorstCaseProblem` (``kind="worst"``) and runs it through the
solve methods' registry :data:`nsmlib.methods.METHODS`, with the same
:class:`~nsmlib.methods.options.SolveOptions` and :class:`~nsmlib.methods.options.SolveClock`
as an inversion; this module keeps no method list or rule of its own.  ``milp`` solves the
MILP with HiGHS.  ``bab`` runs nsmlib's input-splitting branch-and-bound
(:mod:`nsmlib.bab.worst`), whose bound of a sub-box is

.. math::

    \max_{x \in [l, u]} \|F(x) - t\|_1 \;\le\; \sum_k \max(U_k - t_k,\ t_k - L_k),
    \qquad L_k \le F_k(x) \le U_k \text{ on } [l, u] \text{ (CROWN)},

tightened at the box's vertices.  ``auto`` follows the inversion's rule, stated in
:mod:`nsmlib.methods.auto` (the branch-and-bound for a share of the time left when few inputs
are free in :math:`B`, then the MILP from its worst design, ``method`` ``bab+milp``; with more
free inputs, the MILP alone); the shares of the time are stages of
:mod:`nsmlib.methods.budget`.

**Grids.** With ``grid``, perturbed designs stay on the design space's grid: the box
:math:`B` shrinks onto the grid points inside it, the branch-and-bound splits between grid
points, and the MILP gets integer columns :math:`x_i = \underline x_i + s_i k_i`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import field

import numpy as np

from nsmlib import validate
from nsmlib.errors import InputError
from nsmlib.methods import METHODS as SOLVE_METHODS
from nsmlib.methods import SolveClock, SolveOptions
from nsmlib.methods.interrupt import sigint_stops
from nsmlib.methods.kinds import WORST, methods_for
from nsmlib.methods.worst import WorstCaseProblem
from nsmlib.result import Certificate, TracePoint, certificate
from nsmlib.shipped import read_network


def __getattr__(name: str):
    if name == "METHODS":
        # the registry's methods for the worst case, as the registry is now
        return methods_for(WORST, SOLVE_METHODS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@certificate
class RobustnessResult(Certificate):
    """The certified worst case of a design (a :class:`~nsmlib.result.Certificate` of a
    maximum: ``bound`` is above ``objective``).

    Attributes
    ----------
    objective
        :math:`\\|F(x_w) - t\\|_1` at the worst design found (re-simulated).
    bound
        No perturbation in the box exceeds this: the MILP's dual bound, the branch-and-bound's
        largest open bound, or the smaller of the two (``bab+milp``).
    nominal
        :math:`\\|F(\\hat x) - t\\|_1` of the design itself.
    message
        Notes on the options (threads capped at the cores, an ``eps`` that covers the box) and
        on the methods that ran.
    method
        Which method answered: ``bab``, ``milp`` or ``bab+milp`` (the ``auto`` portfolio).
    nodes
        Boxes the branch-and-bound bounded (0 for the MILP alone).
    relative
        Whether ``eps`` is a fraction of each input's range.
    """

    status: str
    design: np.ndarray
    nominal: float
    objective: float
    bound: float
    gap: float
    worst_design: np.ndarray
    prediction: np.ndarray
    seconds: float
    eps: float
    binaries: int
    trace: list[TracePoint] = field(default_factory=list)
    message: str = ""
    method: str = "milp"
    nodes: int = 0
    relative: bool = False

    def to_dict(self) -> dict:
        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        return {
            "status": self.status,
            "objective": num(self.objective),
            "bound": num(self.bound),
            "gap": num(self.gap),
            "nominal": num(self.nominal),
            "worst_design": [float(v) for v in self.worst_design],
            "prediction": [float(v) for v in self.prediction],
            "seconds": float(self.seconds),
            "eps": float(self.eps),
            "eps_relative": bool(self.relative),
            "binaries": int(self.binaries),
            "trace": [p.as_dict() for p in self.trace],
            "message": self.message,
            "method": self.method,
        }


def worst_case(
    network,
    design,
    target,
    eps: float,
    lower=0.0,
    upper=1.0,
    time_limit: float = 60.0,
    threads: int | None = None,
    mip_gap: float = 1e-4,
    bounds: str = "auto",
    seed: int = 0,
    method: str = "auto",
    grid=None,
    relative: bool = False,
    stop: threading.Event | None = None,
    on_progress: Callable[[TracePoint], None] | None = None,
) -> RobustnessResult:
    r"""The provably worst L1 deviation from ``target`` within ``eps`` of ``design``.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`, a model file or a shipped surrogate's name.
    design
        :math:`\hat x`, ``(n,)``, inside ``[lower, upper]``.
    target
        :math:`t`, ``(K,)``.
    eps
        The perturbation per coordinate, :math:`\epsilon > 0`.
    lower, upper
        The design box (scalars or ``(n,)``); :math:`B` is clipped to it.
    time_limit
        Wall seconds for everything (bounds, starting designs and the solve).
    threads
        Solver threads (HiGHS; BLAS threads for the branch-and-bound), capped at the cores.
    mip_gap
        Relative gap at which the worst case counts as certified.
    bounds
        Bound method of the MILP's big-M constants (:func:`nsmlib.bounds.compute_bounds`).
    seed
        Seeds the gradient ascent that gives the first worst design.
    method
        A method of :data:`nsmlib.methods.METHODS` that answers worst cases
        (:func:`nsmlib.methods.kinds.methods_for` ``("worst", METHODS)``): ``auto`` (the rule of
        :mod:`nsmlib.methods.auto`), ``bab`` (:mod:`nsmlib.bab.worst` only) or ``milp`` (HiGHS
        on the MILP only).
    grid
        Grid steps per input over ``[lower, upper]`` as in :func:`nsmlib.invert` (``0``:
        continuous): perturbed designs stay on the grid, :math:`x \in B \cap \mathcal G`.
    relative
        ``eps`` is a fraction of each input's range: the box is
        :math:`\hat x \pm \epsilon (\overline x - \underline x)` (inputs in different units).
    stop
        Set this event to stop the search: the worst design found so far comes back with its
        bound and status ``interrupted`` (unless certified by then).  In the main thread
        Ctrl-C (SIGINT) sets it too (:mod:`nsmlib.methods.interrupt`).
    on_progress
        Called with each :class:`~nsmlib.result.TracePoint` (worst design found, bound) as
        the searches run, seconds from the call's start.
    """
    t0 = time.perf_counter()
    time_limit = validate.time_limit(time_limit, "time limit")
    names = methods_for(WORST, SOLVE_METHODS)
    if method not in names:
        raise InputError(f"method must be one of {', '.join(names)}, got {method!r}")
    net = read_network(network)
    problem = WorstCaseProblem(net, design, target, eps, lower, upper, bounds, grid, relative)
    options = SolveOptions(
        time_limit=time_limit, threads=threads, mip_gap=mip_gap, seed=seed, method=method,
        on_progress=on_progress,
    )  # fmt: skip
    clock = SolveClock(options, t0=t0)
    with sigint_stops(stop) as event:  # Ctrl-C: the worst design so far, "interrupted"
        options.stop = event
        found = SOLVE_METHODS[method](problem, options, clock)
    res = RobustnessResult(
        status=found.status,
        design=problem.design,
        nominal=found.nominal,
        objective=found.objective,
        bound=found.bound,
        gap=found.gap,
        worst_design=found.worst_design,
        prediction=found.prediction,
        seconds=found.seconds,
        eps=float(problem.eps),
        binaries=found.binaries,
        trace=found.trace,
        message=found.message,
        method=found.method,
        nodes=found.nodes,
    )
    if event.is_set() and res.status == "time_limit":
        res.status = "interrupted"  # stopped by the caller, not by the clock
    res.relative = bool(relative)
    return res


def _worst_case_row(item, network, target, eps, lower, upper, options) -> dict:
    i, x = item
    r = worst_case(network, x, target, eps, lower, upper, **options)
    return {
        "index": i,
        "objective": r.nominal,
        "worst": r.objective,
        "bound": r.bound,
        "gap": r.gap,
        "status": r.status,
        "result": r,
    }


def rank_designs(
    network, designs, target, eps, lower=0.0, upper=1.0, client=None, **options
) -> list[dict]:
    """Certified worst cases of several candidate designs, most robust first.

    Returns one row per design: ``index``, ``objective`` (nominal L1 error), ``worst`` (certified
    worst case), ``bound``, ``gap``, ``status``.  With a Dask ``client`` each design is one task
    on its workers (:func:`nsmlib.scaleout.run_tasks`).
    """
    from nsmlib.tasks import run_tasks

    net = read_network(network)
    items = list(enumerate(np.atleast_2d(np.asarray(designs, dtype=np.float64))))
    shared = dict(network=net, target=target, eps=eps, lower=lower, upper=upper, options=options)
    rows = [row for _, row in run_tasks(_worst_case_row, items, client, shared)]
    return sorted(rows, key=lambda row: (row["bound"], row["worst"], row["index"]))
