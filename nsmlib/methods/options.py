"""The options of one solve, in one dataclass, and the clock and trace that a solve shares.

:class:`SolveOptions` is what every solve method of :data:`nsmlib.methods.METHODS` takes beside
the problem; :class:`SolveClock` holds the wall-clock start, the deadline, the trace and the
per-stage timings of one call of :meth:`nsmlib.InverseProblem.solve` (or of
:func:`nsmlib.robustness.worst_case`), so that a method that runs others (the ``auto``
portfolio) hands them one clock and one trace; its :class:`~nsmlib.methods.budget.Budget`
(``clock.budget``) splits the time limit into stages.  :class:`TreeEvent` is the progress event
that hands the branch-and-bound's live tree to the caller's ``on_progress``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nsmlib import validate
from nsmlib.errors import InputError
from nsmlib.methods.budget import Budget
from nsmlib.result import ABS_GAP, TracePoint


@dataclass
class SolveOptions:
    """Options of :meth:`nsmlib.InverseProblem.solve` (see there for each one), validated by
    :mod:`nsmlib.validate` (``note`` says what was adjusted, e.g. threads capped at the cores).
    """

    time_limit: float = 60.0
    threads: int | None = None
    mip_gap: float = 1e-4
    abs_gap: float = ABS_GAP
    start: str | np.ndarray | None = "gradient"
    do_polish: bool = True
    seed: int = 0
    path: str = "auto"
    solver: str = "highs"
    method: str = "auto"
    on_progress: Callable[[TracePoint], None] | None = None
    stop: threading.Event | None = None
    log: bool = False
    hybrid: bool | dict = False
    client: object | None = None
    """A :class:`distributed.Client` for methods that scale out (``decomposition``: its
    branch-and-bound waves); ``None`` runs everything in this process."""
    note: str = field(default="", init=False)

    def __post_init__(self) -> None:
        self.time_limit = validate.time_limit(self.time_limit, "time limit")
        self.threads, self.note = validate.threads(self.threads)
        self.mip_gap = validate.gap(self.mip_gap)
        self.abs_gap = validate.non_negative(self.abs_gap, "abs_gap")
        self.seed = validate.seed(self.seed)
        wait = self.hybrid.get("wait") if isinstance(self.hybrid, dict) else None
        if wait is not None and not isinstance(wait, bool):
            validate.positive(wait, "hybrid wait (seconds, or True)")
        if self.path not in ("auto", "matrix", "pyomo"):
            raise InputError(f"unknown path {self.path!r}; use 'auto', 'matrix' or 'pyomo'")

    @property
    def stopped(self) -> bool:
        """Whether the caller has asked the solve to stop."""
        return self.stop is not None and self.stop.is_set()


@dataclass
class SolveClock:
    """Wall clock, trace and stage timings of one solve.

    Attributes
    ----------
    t0
        :func:`time.perf_counter` at the start of the pipeline; trace seconds count from it.
    deadline
        ``t0`` plus the time limit.
    trace
        Every :class:`~nsmlib.result.TracePoint` emitted so far.
    timings
        Seconds per stage (``bounds``, ``start``, ``build``, ``solve``, ``bab``, ...).
    budget
        The split of the time limit into stages (:class:`~nsmlib.methods.budget.Budget`).
    """

    options: SolveOptions
    t0: float = field(default_factory=time.perf_counter)
    trace: list[TracePoint] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    transform: Callable[[TracePoint], TracePoint] | None = None
    budget: Budget = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.budget = Budget(self)

    @property
    def deadline(self) -> float:
        return self.t0 + self.options.time_limit

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining(self) -> float:
        return self.deadline - time.perf_counter()

    def emit(self, pt: TracePoint) -> None:
        """Record a progress event and pass it to the caller's ``on_progress``."""
        if self.transform is not None:
            pt = self.transform(pt)
        self.trace.append(pt)
        self.announce(pt)

    def announce(self, pt: TracePoint) -> None:
        """Pass an event to the caller's ``on_progress`` without recording it in the trace
        (a :class:`TreeEvent`, or a search's live event whose trace is merged later)."""
        if self.options.on_progress is not None:
            try:
                self.options.on_progress(pt)
            except Exception:  # a broken progress callback never breaks the solve
                pass

    def relay(self, offset: float, skip: tuple[str, ...] = ()) -> Callable[[TracePoint], None]:
        """A progress callback for a sub-solver whose seconds start ``offset`` after ``t0``."""

        def forward(pt: TracePoint) -> None:
            if pt.source in skip:
                return
            self.emit(TracePoint(pt.seconds + offset, pt.incumbent, pt.bound, pt.source, pt.nodes))

        return forward


@dataclass
class TreeEvent(TracePoint):
    """The progress event that hands over the branch-and-bound's tree as the search starts.

    The tree (:class:`nsmlib.bab.Tree`) is filled while the search runs, so a reader that keeps
    it (the branching explorer, :mod:`nsmlib.apps.explorer`) draws it growing.  It is passed to
    ``on_progress`` only (never recorded in the result's trace); as a
    :class:`~nsmlib.result.TracePoint` it carries no incumbent (``inf``), no bound (``-inf``)
    and the source ``tree``, so readers of plain events can ignore it.
    """

    tree: object = None


def live_tree(events) -> object | None:
    """The tree of the last :class:`TreeEvent` among ``events`` (``None`` if there is none)."""
    for pt in reversed(list(events)):
        if isinstance(pt, TreeEvent):
            return pt.tree
    return None
