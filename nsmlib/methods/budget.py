r"""How one solve's time limit is split into stages, stated once.

Every share of the time limit that a method spends on one stage (the gradient start, bound
tightening, the branch-and-bound of the ``auto`` portfolio, the worst case's ascent, ...) is an
entry of :data:`STAGES`; a method asks the clock's :class:`Budget` (``clock.budget``) for the
:class:`Window` of a stage instead of computing a share itself.  A stage of share :math:`s`,
at least :math:`a` and at most :math:`b` seconds, gets

.. math::

    \text{seconds} = \min(b, \max(a, s \cdot T)),

where :math:`T` is the whole time limit (``basis="limit"``), the time left on the clock
(``basis="left"``) or a window the caller passes (``of=``: the branch-and-bound's own start
counts from its share).  The window opens at the clock's start (``anchor="t0"``: a mark on the
clock, such as "the search hands over at half the limit") or now (``anchor="now"``: a stage
that runs next), and never closes after the clock's deadline.

A method that keeps a share of its own (the decomposition's refinement rounds) asks
``clock.budget.stage("refine", share=REFINE_SHARE)``: the same rule with that share.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

START_SHARE, START_MAX = 0.1, 2.0
"""The MILP's gradient start gets this share of the time limit, at most ``START_MAX`` seconds."""
START_ALLOWANCE = 2.0
"""The whole start (the gradient search, its polish and repair) ends within this many times
its gradient budget: no target's search and no polishing LP starts later (the targets not
reached start from sampled designs, :meth:`nsmlib.InverseProblem.starting_design`)."""
BAB_START_MAX = 1.0
"""Seconds of gradient search for the branch-and-bound's starting design (at most a tenth of
its window)."""
BOUNDS_SHARE, BOUNDS_MAX = 0.25, 5.0
"""LP bound tightening (``auto``, ``lp``) gets this share of the time left, at most
``BOUNDS_MAX`` seconds, unless the problem was given a budget."""
BOUNDS_CAP = 0.5
"""Bound tightening never takes more than this share of the time left on the clock, whatever
budget the problem was given."""
BAB_SHARE = 0.5
"""Under ``auto``, the branch-and-bound gets this share of the time limit (of the time left,
for a worst case); if it has not certified by then, the MILP continues from its design and the
better bound certifies."""
STALL_SECONDS, STALL_SHARE = 3.0, 0.1
"""Under ``auto``, a branch-and-bound whose bound is still 0 after ``max(STALL_SECONDS,
STALL_SHARE * time_limit)`` hands over to the MILP at once, before :data:`BAB_SHARE`
(:mod:`nsmlib.methods.auto`).  On the benchmark suite every search that went on to certify had
a positive bound within 1.9 s, while on a one-layer net (8 -> [100] -> 31, kept as
``tests/data/shallow-8-100-31.onnx``) an unreachable target kept the search at 0 for 14 s where
HiGHS certifies it in 0.5 s."""
FEASIBILITY_SHARE, FEASIBILITY_MAX = 0.2, 10.0
"""The check that the design constraints admit a design gets this share of the time limit, at
most ``FEASIBILITY_MAX`` seconds."""
WORST_START_SHARE = 0.1
"""A worst case's gradient ascent ends at this share of the time limit."""
WORST_BOUNDS_MAX = 5.0
"""A worst case's MILP tightens its bounds for :data:`BOUNDS_SHARE` of the time left (counted
as at least 0.1 s), at most this many seconds."""
LEAST = 0.05
"""Seconds that a stage which must run (a start, a search, a solve) gets at the least."""


@dataclass(frozen=True)
class Stage:
    """One stage's share of the time.

    Attributes
    ----------
    share
        Fraction of the basis.
    least, most
        Seconds at the least and at the most.
    basis
        ``"limit"`` (the whole time limit) or ``"left"`` (the time left on the clock when the
        stage is asked for); ``of=`` of :meth:`Budget.stage` replaces either.
    anchor
        ``"t0"``: the window opens at the clock's start (a mark on the clock); ``"now"``: it
        opens when asked for.
    basis_least
        The basis counts as at least this many seconds.
    """

    share: float
    least: float = 0.0
    most: float = math.inf
    basis: str = "limit"
    anchor: str = "now"
    basis_least: float = 0.0

    def seconds(self, basis: float, share: float | None = None) -> float:
        """:math:`\\min(b, \\max(a, s \\cdot T))` for a basis :math:`T`."""
        s = self.share if share is None else float(share)
        return min(self.most, max(self.least, s * max(float(basis), self.basis_least)))


STAGES: dict[str, Stage] = {
    "feasibility": Stage(FEASIBILITY_SHARE, most=FEASIBILITY_MAX),
    "start": Stage(START_SHARE, least=LEAST, most=START_MAX),
    "bab_start": Stage(0.1, least=LEAST, most=BAB_START_MAX),
    "bounds": Stage(BOUNDS_SHARE, most=BOUNDS_MAX, basis="left"),
    "bounds_cap": Stage(BOUNDS_CAP, basis="left"),
    "bab": Stage(BAB_SHARE, anchor="t0"),
    "stall": Stage(STALL_SHARE, least=STALL_SECONDS, anchor="t0"),
    "solve": Stage(1.0, least=LEAST, basis="left"),
    "worst_start": Stage(WORST_START_SHARE, anchor="t0"),
    "worst_bab": Stage(BAB_SHARE, basis="left"),
    "worst_bounds": Stage(BOUNDS_SHARE, most=WORST_BOUNDS_MAX, basis="left", basis_least=0.1),
    "refine": Stage(1.0, anchor="t0"),
}
"""Every stage of a solve and its share of the time (the module docstring's rule)."""


@dataclass(frozen=True)
class Window:
    """The time one stage may take.

    Attributes
    ----------
    name
        The stage.
    seconds
        Its length by the rule (:meth:`Stage.seconds`).
    opens
        :func:`time.perf_counter` when it opens (the clock's start or when asked for).
    deadline
        :func:`time.perf_counter` when it closes: ``opens + seconds``, never after the clock's
        deadline.
    mark
        ``deadline`` as seconds of the clock (from its start).
    """

    name: str
    seconds: float
    opens: float
    deadline: float
    mark: float

    def until(self, allowance: float = 1.0, end: float | None = None) -> float:
        """``opens + allowance * seconds``, at most ``end`` (default: the clock's deadline,
        which :attr:`deadline` already respects when ``allowance`` is 1)."""
        stop = self.opens + allowance * self.seconds
        return stop if end is None else min(stop, end)


class Clock(Protocol):
    """What a budget reads of its clock (:class:`~nsmlib.methods.options.SolveClock`)."""

    t0: float
    options: object

    @property
    def deadline(self) -> float: ...

    def remaining(self) -> float: ...


class Budget:
    """The split of one clock's time limit into stages (:data:`STAGES`).

    Parameters
    ----------
    clock
        The :class:`~nsmlib.methods.options.SolveClock` whose limit is split.
    stages
        Entries that replace those of :data:`STAGES` for this clock.
    """

    def __init__(self, clock: Clock, stages: dict[str, Stage] | None = None) -> None:
        self.clock = clock
        self.stages = {**STAGES, **(stages or {})}

    @property
    def limit(self) -> float:
        """The whole time limit, seconds."""
        return float(self.clock.options.time_limit)

    def left(self) -> float:
        """Seconds left on the clock (never negative)."""
        return max(self.clock.remaining(), 0.0)

    def stage(self, name: str, share: float | None = None, of: float | None = None) -> Window:
        """The :class:`Window` of stage ``name`` (with ``share`` instead of its own, or a
        basis of ``of`` seconds instead of its own)."""
        try:
            st = self.stages[name]
        except KeyError:
            raise KeyError(f"no stage {name!r}; stages: {', '.join(self.stages)}") from None
        now = time.perf_counter()
        if of is not None:
            basis = float(of)
        elif st.basis == "left":
            basis = max(self.clock.deadline - now, 0.0)
        else:
            basis = self.limit
        seconds = st.seconds(basis, share)
        opens = self.clock.t0 if st.anchor == "t0" else now
        deadline = min(opens + seconds, self.clock.deadline)
        return Window(name, seconds, opens, deadline, deadline - self.clock.t0)

    def seconds(self, name: str, share: float | None = None, of: float | None = None) -> float:
        """:attr:`Window.seconds` of :meth:`stage`."""
        return self.stage(name, share, of).seconds


__all__ = ["STAGES", "Budget", "Stage", "Window"]
