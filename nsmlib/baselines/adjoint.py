r"""The neural adjoint (Ren, Padilla, Malof, NeurIPS 2020): gradient descent on the design.

The network :math:`F` is frozen; many starts :math:`x_s` (default 50) descend together, in one
batch, on

.. math::

    \mathcal L(x_s) = \|F(x_s) - t\|_1 \; + \; \beta \,\big\|\max(0, \underline x - x_s)
    + \max(0, x_s - \overline x)\big\|_1,

with Adam.  The design box is kept either by **projection** (clip after every step, the
default) or by the **boundary loss** (the second term, :math:`\beta` = ``boundary_weight``;
the final design is clipped anyway, so a design outside the box is never returned).  A run
stops when no start improved its own best loss by more than ``tol`` for ``patience`` (10)
iterations in a row, or after ``max_iter`` (2000) iterations, or at the time budget.

Initialisation: uniform random starts in the box, or ``"informed"``: the paper's
domain-knowledge start for the gray ramp, here the best point of the box's diagonal
:math:`\underline x + a(\overline x - \underline x)`, :math:`a \in [0, 1]` (equal amounts of
every ink print a near-neutral tone), with the other starts jittered around it.  An array of
starts can be given too.

Several targets are handled in one batch (``targets`` of shape ``(k, K)``: ``k x starts``
rows through the network at once), each its own independent problem.  On grids the best design
is rounded to the grid and re-evaluated; under selection and fixed inputs it is repaired
(:func:`nsmlib.heuristics.start.repair_designs`).  The descent itself is
:func:`nsmlib.heuristics.adjoint.adjoint_search`.  The result is an
:class:`~nsmlib.result.InversionResult`
(``method="adjoint"``, status ``heuristic``, no bound) with the objective re-simulated in
float64, so notebooks compare it with the MILP side by side.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.design import DesignSpace, as_design_space
from nsmlib.heuristics.adjoint import adjoint_search
from nsmlib.io import read_network
from nsmlib.methods.answer import forward_error
from nsmlib.result import InversionResult, TracePoint


def neural_adjoint(
    network,
    target,
    lower=0.0,
    upper=1.0,
    design: DesignSpace | None = None,
    starts: int = 50,
    init="random",
    lr: float = 0.01,
    max_iter: int = 2000,
    patience: int = 10,
    tol: float = 1e-6,
    boundary: str = "projection",
    time_budget: float | None = None,
    seed: int = 0,
    device: str = "cpu",
    **constraints,
) -> InversionResult | list[InversionResult]:
    """Neural-adjoint inverse design of one target or of a batch of targets.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.io.read_network` reads.
    target
        One target, or a ``(k, outputs)`` matrix of targets solved in one batch, each on its
        own (a list of results comes back).
    lower, upper, design, constraints
        The design box or a :class:`~nsmlib.design.DesignSpace` (``grid``, ``select``,
        ``fixed``, ... as in :class:`nsmlib.InverseProblem`); the descent runs in the box and
        its best design is repaired onto the constraints.
    starts
        Starts per target, descended together.
    init
        ``"random"``, ``"informed"`` (diagonal of the box, for gray targets) or an array of
        starting designs.
    lr, max_iter, patience, tol
        Adam's step, the iteration cap, and the early stop (no start improves by ``tol`` for
        ``patience`` iterations).
    boundary
        ``"projection"`` (clip to the box after each step) or ``"loss"`` (boundary penalty).
    time_budget
        Wall seconds after which the descent stops (``None``: no limit).
    device
        ``"cpu"`` (default), ``"cuda"`` or ``"auto"``.
    """
    t0 = time.perf_counter()
    net = read_network(network)
    from nsmlib.design import check_targets

    raw = np.asarray(target, dtype=np.float64)
    targets = check_targets(net, raw)
    space = as_design_space(net, lower, upper, design, **constraints)
    trace: list[TracePoint] = []

    def on_improve(j, x, obj):
        trace.append(TracePoint(time.perf_counter() - t0, obj, -np.inf, "adjoint"))

    xs, objs, iterations = adjoint_search(
        net,
        targets,
        space.lower,
        space.upper,
        starts=starts,
        init=init,
        lr=lr,
        max_iter=max_iter,
        patience=patience,
        tol=tol,
        boundary=boundary,
        time_budget=time_budget,
        seed=seed,
        device=device,
        on_improve=on_improve if len(targets) == 1 else None,
    )
    results = []
    for j, t in enumerate(targets):
        x = xs[j]
        if not space.is_box:
            from nsmlib.heuristics.start import repair_designs

            rx, _ = repair_designs(net, x[None, :], t[None, :], space, do_polish=False)
            x = None if rx is None else rx[0]
        seconds = time.perf_counter() - t0
        results.append(baseline_result(net, x, t, seconds, "adjoint", trace if j == 0 else []))
        results[-1].message = f"{iterations} iterations, {starts} starts"
    return results if raw.ndim == 2 else results[0]


def baseline_result(network, x, target, seconds, method, trace=None) -> InversionResult:
    """An :class:`InversionResult` without a bound (status ``heuristic``)."""
    t = np.asarray(target, dtype=np.float64)
    if x is None:
        return InversionResult(
            "infeasible",
            None,
            None,
            np.inf,
            -np.inf,
            np.inf,
            seconds,
            0,
            [],
            list(trace or []),
            method=method,
            bounds_method="-",
            target=t.copy(),
            message="no repaired design satisfies the constraints",
        )
    x = np.asarray(x, dtype=np.float64)
    pred = network.forward(x[None, :])[0]
    obj = float(np.abs(pred - t).sum())
    return InversionResult(
        status="heuristic",
        x=x,
        prediction=pred,
        objective=obj,
        bound=-np.inf,
        gap=np.inf,
        seconds=float(seconds),
        binaries=0,
        unstable=[],
        trace=list(trace or []),
        method=method,
        bounds_method="-",
        target=t.copy(),
        forward_error=forward_error(network, x[None, :]),
    )
