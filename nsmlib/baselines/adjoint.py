r"""The neural adjoint (Ren, Padilla, Malof, NeurIPS 2020) as a baseline: gradient descent on
the design, returned as an :class:`~nsmlib.result.InversionResult`.

The descent, its starts, its box handling and its early stop are those of the engine,
:func:`nsmlib.heuristics.adjoint.adjoint_search` (its module docstring states the loss).
:func:`neural_adjoint` runs it for one target or a batch, repairs the best design onto the
design constraints (:func:`nsmlib.heuristics.start.repair_designs`) and re-simulates it in
float64: ``method="adjoint"``, status ``heuristic``, no bound, so notebooks compare it with the
MILP side by side.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.design import DesignSpace, as_design_space
from nsmlib.heuristics.adjoint import adjoint_search
from nsmlib.methods.answer import forward_error
from nsmlib.result import InversionResult, TracePoint
from nsmlib.shipped import read_network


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
    threads: int | None = 1,
    **constraints,
) -> InversionResult | list[InversionResult]:
    """Neural-adjoint inverse design of one target or of a batch of targets.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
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
    threads
        torch's threads for the descent (default 1: more only slow these small batches, and
        badly on a busy machine; ``None`` leaves torch's setting, :mod:`nsmlib.torch_threads`).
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
        threads=threads,
        on_improve=on_improve if len(targets) == 1 else None,
        rows=_rows(space),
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


def _rows(space):
    from nsmlib.heuristics.start import design_rows

    return design_rows(space)
