r"""The one branch-and-bound core: frontier, incumbent, tolerance, stop rule, trace, certificate.

Every search of the package (the inversion's input and ReLU splitting,
:mod:`nsmlib.bab.search`; the worst case, :mod:`nsmlib.bab.worst`; the phase branching,
:mod:`nsmlib.bab.phases`; the subset decomposition, :mod:`nsmlib.methods.decomposition`) is
best-first branch-and-bound over its own kind of node, with the same bookkeeping, kept here:

* the **frontier**, open nodes in a heap by bound (:class:`Frontier`), least bound first for a
  minimum, largest for a maximum (the ``sense``, :data:`~nsmlib.result.MINIMISE` or
  :data:`~nsmlib.result.MAXIMISE`; below everything is written for a minimum);
* the **incumbent** :math:`f^\star` with its design and where it came from (:class:`Incumbent`);
* the **tolerance** :math:`\tau = \max(\epsilon_{abs}, \epsilon_{rel} |f^\star|)`
  (:class:`Tolerance`): a node with :math:`\beta \ge f^\star - \tau` is pruned, and the search
  is certified when the certified bound :math:`\underline\beta = \min(f^\star, \min \beta)` over
  the open and closed leaves has :math:`f^\star - \underline\beta \le \tau`, or nothing is open;
* the **stop rule** (:class:`StopRule`): gap closed, frontier empty, a deadline, a node limit,
  a ``stop`` event;
* the **trace** (:class:`Trace`): a :class:`~nsmlib.result.TracePoint` whenever the incumbent
  or the bound improves;
* the **certificate** (:meth:`BranchAndBound.certificate`, a
  :class:`~nsmlib.result.Certificate`).

A search supplies only what is its own (:class:`Search`): how to **bound** a batch of new nodes
(:meth:`Search.bound`, the *one* node-bound hook: every node bound of every search is computed
through :meth:`BranchAndBound.bound_nodes`), how to **branch** a batch of popped nodes into
children (:meth:`Search.branch`), and an optional **candidate** (primal) step after each
round (:meth:`Search.candidates`).  The hook bounds the nodes it is given, offers the designs it
evaluates (:meth:`BranchAndBound.offer`) and hands each node back open
(:meth:`BranchAndBound.push`) or closed (:meth:`BranchAndBound.close`, or
:meth:`BranchAndBound.settle`: pruned if its bound allows, pushed otherwise).
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nsmlib.result import ABS_GAP, MAXIMISE, MINIMISE, Certificate, TracePoint

STOP_REASONS = ("stopped", "time limit", "node limit", "stalled")
"""What a :class:`StopRule` may answer (``""``: nothing stopped the search)."""


def stop_status(certified: bool, reason: str) -> tuple[str, str]:
    """A search's ``(status, message)`` from whether it certified and what stopped it
    (one of :data:`STOP_REASONS`, or ``""``)."""
    if certified:
        return "optimal", "certified: gap within tolerance"
    if reason == "stopped":
        return "interrupted", "stopped from outside"
    if reason == "stalled":
        return "time_limit", "stalled: the bound was still 0"
    return "time_limit", "node limit reached" if reason == "node limit" else "time limit reached"


def _check_sense(sense: int) -> int:
    if sense not in (MINIMISE, MAXIMISE):
        raise ValueError(f"sense must be MINIMISE (1) or MAXIMISE (-1), got {sense!r}")
    return sense


@dataclass
class Tolerance:
    r"""When a bound is close enough: :math:`\tau = \max(\epsilon_{abs}, \epsilon_{rel}
    |f^\star|)` (:math:`\epsilon_{abs}` alone while there is no incumbent)."""

    rel_gap: float = 1e-4
    abs_gap: float = ABS_GAP

    def __call__(self, incumbent: float) -> float:
        rel = self.rel_gap * abs(incumbent) if np.isfinite(incumbent) else 0.0
        return max(self.abs_gap, rel)


class Incumbent:
    """The best design found: its ``value``, design ``x`` and ``source`` (``None`` before the
    first; ``value`` is then :math:`+\\infty` for a minimum, :math:`-\\infty` for a maximum)."""

    def __init__(self, sense: int = MINIMISE) -> None:
        self.sense = _check_sense(sense)
        self.value = sense * np.inf
        self.x: Any = None
        self.source = ""

    def improves(self, value: float, eps: float = 0.0) -> bool:
        """Whether ``value`` beats the incumbent by more than ``eps``."""
        return bool(self.sense * value < self.sense * self.value - eps)

    def take(self, x: Any, value: float, source: str = "") -> None:
        self.x, self.value, self.source = x, float(value), source

    @property
    def found(self) -> bool:
        return bool(np.isfinite(self.value))


class Frontier:
    """Open nodes in a heap by bound, the most promising first (ties: the first pushed)."""

    def __init__(self, sense: int = MINIMISE) -> None:
        self.sense = _check_sense(sense)
        self._heap: list[tuple[float, int]] = []
        self._items: dict[int, tuple[float, Any]] = {}
        self._tick = itertools.count()

    def push(self, bound: float, item: Any) -> None:
        key = next(self._tick)
        self._items[key] = (float(bound), item)
        heapq.heappush(self._heap, (self.sense * float(bound), key))

    def pop(self) -> tuple[float, Any]:
        """``(bound, item)`` of the most promising open node, taken off the frontier."""
        _, key = heapq.heappop(self._heap)
        return self._items.pop(key)

    def best(self) -> float:
        """The most promising open bound (:math:`\\pm\\infty` when empty)."""
        return self.sense * self._heap[0][0] if self._heap else self.sense * np.inf

    def items(self) -> Iterator[Any]:
        """The open items, in no particular order."""
        return (item for _, item in self._items.values())

    def entries(self) -> Iterator[tuple[float, Any]]:
        """``(bound, item)`` of every open node, in no particular order."""
        return iter(self._items.values())

    def __len__(self) -> int:
        return len(self._heap)


@dataclass
class StopRule:
    r"""What ends a run besides a closed gap and an empty frontier.

    Attributes
    ----------
    deadline
        A :func:`time.perf_counter` time (``"time limit"``).
    max_nodes
        Stop before a round would bring the nodes past this (``"node limit"``).
    stop
        Once set, ``"stopped"``.
    step_nodes
        Nodes a round adds at the least: a round starts only while ``nodes + step_nodes`` is at
        most ``max_nodes`` (1: stop once the limit is reached; the phase search, whose round
        adds two, uses 2).
    checks
        Further rules, each returning a reason or ``""`` (the inversion's ``stalled``).
    """

    deadline: float = np.inf
    max_nodes: int | None = None
    stop: threading.Event | None = None
    step_nodes: int = 1
    checks: tuple[Callable[[], str], ...] = ()

    def reason(self, nodes: int) -> str:
        """Why to stop now with ``nodes`` bounded (``""``: go on)."""
        if self.stop is not None and self.stop.is_set():
            return "stopped"
        if time.perf_counter() >= self.deadline:
            return "time limit"
        if self.max_nodes is not None and nodes + self.step_nodes > self.max_nodes:
            return "node limit"
        for check in self.checks:
            why = check()
            if why:
                return why
        return ""


@dataclass
class Trace:
    """Trace points whenever the incumbent or the bound improves (by more than ``eps``).

    Attributes
    ----------
    sense
        :data:`~nsmlib.result.MINIMISE` or :data:`~nsmlib.result.MAXIMISE`.
    clock
        Seconds for a point (default: since ``t0``).
    source
        The points' default source.
    emit
        Called with each new point (a progress callback, or a solve clock's ``emit``).
    points
        Every point recorded.
    """

    sense: int = MINIMISE
    t0: float = field(default_factory=time.perf_counter)
    source: str = "bab"
    emit: Callable[[TracePoint], None] | None = None
    eps: float = 0.0
    clock: Callable[[], float] | None = None
    points: list[TracePoint] = field(default_factory=list)

    def __post_init__(self) -> None:
        _check_sense(self.sense)
        self._best = [self.sense * np.inf, -self.sense * np.inf]

    def record(
        self, incumbent: float, bound: float, nodes: int, source: str | None = None,
        force: bool = False,
    ) -> TracePoint | None:  # fmt: skip
        """A point if ``incumbent`` or ``bound`` improved (or ``force``); ``None`` otherwise."""
        sg, (inc0, bnd0) = self.sense, self._best
        improved = sg * incumbent < sg * inc0 - self.eps or sg * bound > sg * bnd0 + self.eps
        if not (improved or force):
            return None
        if improved:  # the best incumbent and bound seen, each on its own side
            better, higher = (min, max) if sg == MINIMISE else (max, min)
            self._best = [better(incumbent, inc0), higher(bound, bnd0)]
        secs = self.clock() if self.clock is not None else time.perf_counter() - self.t0
        point = TracePoint(secs, incumbent, bound, source or self.source, int(nodes))
        self.points.append(point)
        if self.emit is not None:
            self.emit(point)
        return point


class Search:
    """What a search supplies to :class:`BranchAndBound` (subclass it and override).

    ``branch`` and ``bound`` work on batches: the core pops up to ``batch`` open items, prunes
    those whose bound allows it (:meth:`pruned` is told), hands the others to :meth:`branch` as
    ``(bound, item)`` pairs, and the children it returns to :meth:`bound` through
    :meth:`BranchAndBound.bound_nodes`.
    """

    def bound(self, core: BranchAndBound, nodes: list) -> None:
        """The node-bound hook: bound ``nodes``, offer the designs evaluated on the way and
        hand every node back with :meth:`BranchAndBound.push`, :meth:`~BranchAndBound.close`
        or :meth:`~BranchAndBound.settle`."""
        raise NotImplementedError

    def branch(self, core: BranchAndBound, parents: list[tuple[float, Any]]) -> list:
        """Children of the popped ``(bound, item)`` pairs (to be bounded)."""
        raise NotImplementedError

    def candidates(self, core: BranchAndBound) -> None:
        """The primal step after each round (default: none)."""

    def pruned(self, core: BranchAndBound, item: Any, bound: float) -> None:
        """``item`` left the frontier pruned (default: nothing to record)."""


class OnCore:
    """The state a search reads back from its own core (``self.core``, a
    :class:`BranchAndBound`): the incumbent's value and design, and the nodes bounded."""

    core: BranchAndBound

    @property
    def incumbent(self) -> float:
        return self.core.incumbent.value

    @property
    def x(self) -> np.ndarray | None:
        return self.core.incumbent.x

    @property
    def nodes(self) -> int:
        return self.core.nodes


class BranchAndBound:
    r"""Best-first branch-and-bound state and loop over the nodes of one :class:`Search`.

    Parameters
    ----------
    search
        The node bound, branching and candidate step.
    sense
        :data:`~nsmlib.result.MINIMISE` or :data:`~nsmlib.result.MAXIMISE`.
    tol
        The :class:`Tolerance`.
    batch
        Open nodes taken per round.
    floor
        A bound the objective can never pass (0 for a norm's minimum): the certified bound is
        kept on its side.
    trace
        Where :meth:`run` records points: after each round where the incumbent or the bound
        improved, or with ``every`` after each round that branched, improved or not (the
        phase search's trace); ``None``: no trace.
    every
        See ``trace``.
    """

    def __init__(
        self,
        search: Search,
        *,
        sense: int = MINIMISE,
        tol: Tolerance | None = None,
        batch: int = 1,
        floor: float | None = None,
        trace: Trace | None = None,
        every: bool = False,
    ) -> None:
        self.search = search
        self.sense = _check_sense(sense)
        self.tol = tol if tol is not None else Tolerance()
        self.batch = int(batch)
        self.floor = floor
        self.trace, self.every = trace, every
        self.frontier = Frontier(sense)
        self.incumbent = Incumbent(sense)
        self.closed = sense * np.inf
        """The most promising bound of the closed leaves (pruned or solved)."""
        self.nodes = 0

    # -- state --------------------------------------------------------------------------------
    def tau(self) -> float:
        """The tolerance at the current incumbent."""
        return self.tol(self.incumbent.value)

    def prunable(self, bound):
        r"""Whether a node of this bound cannot hold a design better than :math:`f^\star`
        by more than :math:`\tau` (the prune rule of every search; elementwise for an array
        of bounds)."""
        hit = self.sense * np.asarray(bound) >= self.sense * self.incumbent.value - self.tau()
        return bool(hit) if hit.ndim == 0 else hit

    def bound(self) -> float:
        r"""The certified bound :math:`\min(f^\star, \text{closed}, \text{open})` (for a
        maximum the largest), kept on the ``floor``'s side."""
        pick = min if self.sense == MINIMISE else max
        b = float(pick(self.closed, self.incumbent.value, self.frontier.best()))
        if self.floor is not None:
            b = max(b, self.floor) if self.sense == MINIMISE else min(b, self.floor)
        return b

    def certified(self) -> bool:
        """An incumbent, and nothing open or the gap within the tolerance."""
        if not self.incumbent.found:
            return False
        if not self.frontier:
            return True
        return bool(self.sense * (self.incumbent.value - self.bound()) <= self.tau())

    # -- what the hooks call ------------------------------------------------------------------
    def offer(self, x: Any, value: float, source: str = "", eps: float = 0.0) -> bool:
        """Take ``x`` as incumbent if its ``value`` beats it by more than ``eps``."""
        if not self.incumbent.improves(value, eps):
            return False
        self.incumbent.take(x, value, source)
        return True

    def close(self, bound: float) -> None:
        """A leaf closed with this bound (pruned, or solved exactly)."""
        pick = min if self.sense == MINIMISE else max
        self.closed = float(pick(self.closed, bound))

    def push(self, bound: float, item: Any) -> None:
        """An open node."""
        self.frontier.push(bound, item)

    def settle(self, bound: float, item: Any) -> bool:
        """Close the node pruned when its bound allows it (``True``), else push it."""
        if self.prunable(bound):
            self.close(bound)
            return True
        self.push(bound, item)
        return False

    def bound_nodes(self, nodes: list) -> None:
        """The one place node bounds are computed: counts ``nodes`` and calls
        :meth:`Search.bound`."""
        self.nodes += len(nodes)
        if nodes:
            self.search.bound(self, nodes)

    # -- the loop -----------------------------------------------------------------------------
    def step(self) -> bool:
        """One round: pop up to ``batch`` open nodes, prune or branch them, bound the children,
        then the search's candidate step; ``True`` when something was branched."""
        parents = []
        while self.frontier and len(parents) < self.batch:
            b, item = self.frontier.pop()
            if self.prunable(b):
                self.close(b)
                self.search.pruned(self, item, b)
                continue
            parents.append((b, item))
        if parents:
            self.bound_nodes(self.search.branch(self, parents))
        self.search.candidates(self)
        return bool(parents)

    def record(self, source: str | None = None, force: bool = False) -> None:
        """A trace point of the current incumbent and bound (when improved, or ``force``)."""
        if self.trace is not None:
            self.trace.record(self.incumbent.value, self.bound(), self.nodes, source, force)

    def run(
        self,
        rule: StopRule | None = None,
        *,
        nodes: Callable[[], int] | None = None,
        before: Callable[[], None] | None = None,
        after: Callable[[], None] | None = None,
    ) -> str:
        """Rounds until certified, the frontier is empty or ``rule`` says stop; returns the
        rule's reason (``""``: certified or exhausted).  ``nodes`` counts the nodes the rule's
        limit sees (default :attr:`nodes`); ``before`` and ``after`` run around each round
        (after it, the trace is recorded first)."""
        rule = rule or StopRule()
        while self.frontier and not self.certified():
            why = rule.reason(self.nodes if nodes is None else nodes())
            if why:
                return why
            if before is not None:
                before()
            branched = self.step()
            if branched or not self.every:
                self.record(force=self.every)
            if after is not None:
                after()
        return ""

    def status(self, reason: str) -> tuple[str, str]:
        """``(status, message)`` of the search as it stands, stopped by ``reason``."""
        return stop_status(self.certified(), reason)

    def certificate(
        self, reason: str, seconds: float, objective: float | None = None,
        bound: float | None = None, abs_gap: float | None = None,
    ) -> Certificate:  # fmt: skip
        """The :class:`~nsmlib.result.Certificate` of the search stopped by ``reason``
        (``objective`` and ``bound`` default to the incumbent and :meth:`bound`)."""
        status, _ = self.status(reason)
        f = self.incumbent.value if objective is None else objective
        b = self.bound() if bound is None else bound
        a = self.tol.abs_gap if abs_gap is None else abs_gap
        gap = Certificate.gap_of(f, b, a, self.sense)
        return Certificate(status, f, b, gap, float(seconds), int(self.nodes))


__all__ = [
    "STOP_REASONS",
    "BranchAndBound",
    "Frontier",
    "Incumbent",
    "OnCore",
    "Search",
    "StopRule",
    "Tolerance",
    "Trace",
    "stop_status",
]
