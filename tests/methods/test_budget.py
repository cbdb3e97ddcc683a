"""The clock's budget: every stage's share of the time limit, stated in one table."""

from __future__ import annotations

import pytest

from nsmlib.methods import METHODS, SolveClock, SolveOptions
from nsmlib.methods.budget import STAGES, Budget, Stage
from nsmlib.methods.kinds import kind_of, kinds_of, methods_for, solves


def _clock(limit: float) -> SolveClock:
    return SolveClock(SolveOptions(time_limit=limit))


@pytest.mark.parametrize(
    "limit, stage, seconds",
    [
        (60.0, "start", 2.0),  # a tenth of the limit, at most 2 s
        (5.0, "start", 0.5),
        (0.1, "start", 0.05),  # at least 0.05 s
        (60.0, "bab", 30.0),  # half the limit under auto
        (60.0, "stall", 6.0),
        (10.0, "stall", 3.0),  # at least 3 s
        (100.0, "feasibility", 10.0),
        (20.0, "feasibility", 4.0),
    ],
)
def test_a_stage_of_the_limit(limit, stage, seconds):
    assert _clock(limit).budget.seconds(stage) == pytest.approx(seconds)


def test_stages_of_the_time_left_and_of_a_window():
    budget = _clock(100.0).budget
    assert budget.seconds("bounds") == pytest.approx(5.0)  # a quarter of the time left, <= 5 s
    assert budget.seconds("bounds_cap") <= 50.0
    assert budget.seconds("bounds", of=8.0) == pytest.approx(2.0)
    assert budget.seconds("bab_start", of=4.0) == pytest.approx(0.4)
    assert budget.seconds("bab_start", of=40.0) == pytest.approx(1.0)


def test_a_window_on_the_clock_never_closes_after_its_deadline():
    clock = _clock(10.0)
    half = clock.budget.stage("bab")
    assert half.opens == clock.t0 and half.mark == pytest.approx(5.0)
    whole = clock.budget.stage("bab", share=2.0)
    assert whole.deadline == clock.deadline and whole.mark == pytest.approx(10.0)
    assert clock.budget.stage("refine", share=0.3).mark == pytest.approx(3.0)


def test_a_clock_takes_stages_of_its_own_and_names_the_unknown():
    clock = _clock(10.0)
    budget = Budget(clock, {"start": Stage(0.5)})
    assert budget.seconds("start") == pytest.approx(5.0)
    assert STAGES["start"].share == pytest.approx(0.1)  # the table is untouched
    with pytest.raises(KeyError, match="no stage 'polishing'"):
        clock.budget.stage("polishing")


def test_problem_kinds_pick_the_methods():
    assert methods_for("worst", METHODS) == ("auto", "bab", "milp")
    assert "enumeration" in methods_for("inverse", METHODS)

    @solves("worst")
    def mine(problem, options, clock=None):
        """A method for worst cases only."""

    assert kinds_of(mine) == ("worst",)
    assert methods_for("worst", {"mine": mine, "other": lambda p, o: None}) == ("mine",)
    assert kind_of(object()) == "inverse"
    with pytest.raises(ValueError, match="unknown problem kind"):
        solves("best")
