r"""Results of the solve methods: every design re-simulated, every answer checked against itself.

A method hands over its designs :math:`x^j`, its dual bound :math:`\beta` and, where it has
them, its own values :math:`\hat y^j` of the outputs at those designs (the MILP's :math:`y`
columns, the search's forward pass).  The result's objective is always re-simulated,
:math:`\sum_j \|F(x^j) - t^j\|_1` by :meth:`~nsmlib.network.NetworkDefinition.forward` in
float64, and its ``forward_error`` is :math:`\max_{j,k} |\hat y^j_k - F(x^j)_k|` (gurobi-
machinelearning's ``get_error()``); without own values, those of the design's linear piece
(:func:`~nsmlib.heuristics.polish.piece_outputs`) stand in.
"""

from __future__ import annotations

import numpy as np

from nsmlib.heuristics.polish import piece_outputs
from nsmlib.methods.options import SolveClock
from nsmlib.result import ABS_GAP, InversionResult, relative_gap


def forward_error(network, xs: np.ndarray, own: np.ndarray | None = None) -> float:
    """:math:`\\max |\\hat y - F(x)|` over all designs and outputs (``own`` is :math:`\\hat y`)."""
    xs = np.atleast_2d(xs)
    y = network.forward(xs)
    own = piece_outputs(network, xs) if own is None else np.atleast_2d(own)
    return float(np.max(np.abs(own - y))) if y.size else 0.0


def answer(
    problem,
    clock: SolveClock,
    status: str,
    xs: np.ndarray | None,
    bound: float,
    method: str,
    message: str = "",
    own: np.ndarray | None = None,
    abs_gap: float = ABS_GAP,
    **fields,
) -> InversionResult:
    """The :class:`~nsmlib.result.InversionResult` of designs ``xs`` (``(k, n)`` or ``None``)."""
    network = problem.network
    objective = problem.objective_of(xs) if xs is not None else np.inf
    prediction = None if xs is None else network.forward(np.atleast_2d(xs))
    error = None if xs is None else forward_error(network, xs, own)
    selected = None
    if problem.space.select is not None and xs is not None:
        selected = [int(i) for i in np.flatnonzero((np.abs(np.atleast_2d(xs)) > 1e-9).any(0))]
    if xs is not None and not problem.multi:
        xs, prediction = np.atleast_2d(xs)[0], prediction[0]
    fields.setdefault("timings", clock.timings)
    note = clock.options.note
    if note and note not in message:
        message = f"{message}; {note}" if message else note
    return InversionResult(
        status=status,
        x=xs,
        prediction=prediction,
        objective=objective,
        bound=bound,
        gap=relative_gap(objective, bound, abs_gap),
        seconds=clock.elapsed(),
        trace=clock.trace,
        method=method,
        target=problem.targets.copy() if problem.multi else problem.target.copy(),
        message=message,
        selected=selected,
        forward_error=error,
        **fields,
    )


def infeasible(problem, clock: SolveClock, exc: Exception, method: str) -> InversionResult:
    """The result of a problem whose design constraints admit no design."""
    return answer(
        problem, clock, "infeasible", None, np.inf, method, str(exc),
        binaries=0, unstable=[], bounds_method="-",
    )  # fmt: skip
