"""The starting design of a solve method, found in one place (the MILP and the branch-and-bound).

``start="gradient"`` runs the problem's short batched gradient search, polished exactly on its
linear piece and repaired onto the constraints (:meth:`nsmlib.InverseProblem.starting_design`),
for the seconds of a :class:`~nsmlib.methods.budget.Window` of the clock's budget; the whole
start ends within :data:`~nsmlib.methods.budget.START_ALLOWANCE` times that window (and never
after ``end``).  A design (or one per target) is validated
(:meth:`nsmlib.InverseProblem.given_start`); ``None`` starts from nothing.  The design found is
one progress event (source ``gradient`` or ``start``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from nsmlib.methods.budget import START_ALLOWANCE, Window
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.result import TracePoint


@dataclass
class StartDesign:
    """A starting design.

    Attributes
    ----------
    xs
        ``(k, n)``, or ``None`` (no start asked for, or none satisfies the constraints).
    objective
        Its re-simulated objective (``inf`` without a design).
    seconds
        Wall seconds the start took.
    source
        ``gradient`` (the search) or ``start`` (the caller's design).
    """

    xs: np.ndarray | None
    objective: float
    seconds: float
    source: str


def is_gradient(start) -> bool:
    """Whether ``start`` asks for the gradient search."""
    return isinstance(start, str) and start == "gradient"


def start_design(
    problem,
    options: SolveOptions,
    clock: SolveClock,
    start,
    window: Window,
    end: float | None = None,
    do_polish: bool = True,
) -> StartDesign:
    """The starting design of ``problem`` (see the module docstring), emitted on ``clock``.

    Parameters
    ----------
    problem
        An :class:`nsmlib.InverseProblem`.
    options
        The solve's options (``seed``, ``stop``).
    clock
        The solve's clock: the design found is emitted on it.
    start
        ``"gradient"``, a design (or one per target), or ``None``.
    window
        The gradient search's :class:`~nsmlib.methods.budget.Window` (its ``seconds``).
    end
        :func:`time.perf_counter` after which nothing of the start begins (default: the
        clock's deadline).
    do_polish
        Polish the gradient designs on their linear pieces.
    """
    end = clock.deadline if end is None else end
    xs0, obj0, source = None, np.inf, "start"
    ts = time.perf_counter()
    if is_gradient(start):
        until = min(ts + START_ALLOWANCE * window.seconds, end)
        xs0, obj0 = problem.starting_design(
            seed=options.seed, budget=window.seconds, do_polish=do_polish, deadline=until,
            stop=options.stop,
        )  # fmt: skip
        source = "gradient"
    elif start is not None:
        xs0, obj0 = problem.given_start(start)
    seconds = time.perf_counter() - ts
    if xs0 is not None:
        clock.emit(TracePoint(clock.elapsed(), obj0, -np.inf, source))
    return StartDesign(xs0, obj0, seconds, source)


__all__ = ["StartDesign", "is_gradient", "start_design"]
