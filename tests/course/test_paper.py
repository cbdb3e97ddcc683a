"""The paper's stated numbers and the table that sets ours beside them: every number says
whether it is certified, bars only where both sides measure the same thing, one unit per
axis with its title, and the hardware of each side in the table and the figure."""

from __future__ import annotations

import html

import numpy as np
import pytest

from nsmlib.course import PAPER, Ours, beside
from nsmlib.course.stated import STATUSES
from nsmlib.result import InversionResult


@pytest.mark.parametrize("key", sorted(PAPER))
def test_every_experiment_is_stated(key) -> None:
    e = PAPER[key]
    assert e.title and e.where and e.hardware and e.numbers
    assert len({n.key for n in e.numbers}) == len(e.numbers)
    for n in e.numbers:
        assert n.text, (key, n.key)
        assert n.value is None or n.value >= 0
        assert n.status in STATUSES, (key, n.key)


@pytest.mark.parametrize(
    ("key", "number", "text"),
    [
        ("integer", "photonics_integer", "19.47"),
        ("integer", "photonics_rounded", "30.30"),
        ("integer", "contoning_integer", "1.14"),
        ("integer", "contoning_rounded", "1.72"),
        ("selection", "seconds", "4,998 s"),
        ("robustness", "seconds_per_design", "~64 s"),
        ("robustness", "bounds_hours", "3.64 h"),
        ("gradient", "na_seconds_a", "62 s"),
        ("gradient", "na_seconds_b", "99 s"),
        ("gradient", "tandem_seconds", "< 1 s"),
    ],
)
def test_the_numbers_the_issue_quotes(key, number, text) -> None:
    assert PAPER[key].number(number).text == text


def test_error_sums_are_not_invented() -> None:
    assert PAPER["gradient"].number("error_sums").value is None


@pytest.mark.parametrize(
    ("key", "number", "status"),
    [
        ("selection", "seconds", "certified"),
        ("hybrid", "gap_max", "stopped"),
        ("hybrid", "seconds_max", "stopped"),
        ("gradient", "na_seconds_a", "heuristic"),
        ("integer", "photonics_rounded", "heuristic"),
        ("robustness", "bounds_hours", "measured"),
        ("gray-ramp", "levels", "setting"),
    ],
)
def test_the_paper_says_what_its_numbers_are(key, number, status) -> None:
    assert PAPER[key].number(number).status == status


def _row(b, key):
    return next(r for r in b.rows if r.key == key)


def _result(status: str, seconds: float, gap: float = 0.0, objective: float = 1.0):
    return InversionResult(
        status, None, None, objective, objective * (1 - gap), gap, seconds, 0, []
    )


def test_a_stopped_solve_gets_no_bar_beside_a_certified_one() -> None:
    """Notebook 05 quick: 4,998 s certified beside our 6.0 s that stopped at gap 100 %."""
    b = beside("selection", {"seconds": Ours.stopped(6.0, gap=1.0), "library": Ours.setting(44)})
    r = _row(b, "seconds")
    assert (r.paper, r.paper_certified) == ("4,998 s", "yes")
    assert r.ours == "6 s" and r.ours_certified == "no: stopped at its limit, gap 100 %"
    assert not r.bar and "stopped at its limit" in r.why and "not a time to certify" in r.why
    assert not _row(b, "library").bar and "setting" in _row(b, "library").why
    assert b.pairs == []
    fig = b.figure()
    assert len(fig.data) == 0  # nothing drawn, and the figure says why
    text = " ".join(a.text for a in fig.layout.annotations)
    assert "Nothing to draw" in text and "not a time to certify" in text
    page = b._repr_html_()
    assert "certified?" in page and "in the figure?" in page and "no: stopped at its limit" in page


def test_certified_against_certified_gets_a_bar_with_units_and_hardware() -> None:
    b = beside("selection", {"seconds": Ours.certified(3.2), "library": Ours.setting(44)})
    assert b.pairs == [("seconds for the painting's selection", 4998.0, 3.2, "s")]
    fig = b.figure()
    assert [list(t.x) for t in fig.data] == [[4998.0], [3.2]]
    assert fig.layout.xaxis.title.text == "time (s)"
    assert fig.layout.xaxis.type == "log"  # 3.2 s to 4,998 s
    # the hardware of each side, in the legend and the title
    assert fig.data[0].name == f"the paper: {PAPER['selection'].hardware}"
    assert fig.data[1].name.startswith("ours: this machine:") and "cores" in fig.data[1].name
    assert "Gurobi" in fig.layout.title.text and "this machine" in fig.layout.title.text
    # and in the table
    page = b._repr_html_()
    assert PAPER["selection"].hardware in page and html.escape(b.ours_setting) in page
    assert "Gurobi" in str(b) and "cores" in str(b)


def test_hours_and_seconds_share_one_unit_on_one_axis() -> None:
    ours = {
        "seconds_4ink": Ours.certified(3.0),
        "hours_ramp": Ours.certified(45.0, unit="min"),  # ours in minutes
        "seconds_44ink": Ours.certified(1.5),
        "levels": Ours.setting(901),
    }
    b = beside("gray-ramp", ours)
    fig = b.figure()
    assert len(fig.data) == 2  # one axis: every bar is a time
    assert fig.layout.xaxis.title.text == "time (s)" and "xaxis2" not in fig.layout
    paper, mine = (dict(zip(t.y, t.x, strict=True)) for t in fig.data)
    assert paper["hours for the 901-target ramp, 4 inks"] == pytest.approx(64 * 3600)
    assert mine["hours for the 901-target ramp, 4 inks"] == pytest.approx(45 * 60)
    assert mine["seconds per gray target, 4 inks"] == pytest.approx(3.0)
    # the table keeps each side's own unit
    assert _row(b, "hours_ramp").paper == "~64 h" and _row(b, "hours_ramp").ours == "45 min"


def test_all_hours_stay_in_hours() -> None:
    b = beside("robustness", {"bounds_hours": Ours.measured(2.0, unit="h", comparable=True)})
    fig = b.figure()
    assert fig.layout.xaxis.title.text == "time (h)"
    assert [list(t.x) for t in fig.data] == [[3.64], [2.0]]


def test_different_units_are_not_compared() -> None:
    """Notebook 06: the paper's Fig. 5 errors are not our L1 on our surrogates."""
    unit = "L1 on our surrogate (1e5 nm²)"
    b = beside(
        "integer",
        {
            "photonics_integer": Ours.certified(5.25, unit=unit),
            "photonics_rounded": Ours.heuristic(7.0, unit=unit),
            "photonics_seconds": Ours.certified(0.4),
        },
    )
    r = _row(b, "photonics_integer")
    assert not r.bar and r.why.startswith("different units") and unit in r.why
    assert r.ours == f"5.25 {unit}" and r.paper == "19.47"
    assert not _row(b, "photonics_rounded").bar
    assert [q for q, *_ in b.pairs] == ["nanospheres: seconds per target"]
    fig = b.figure()
    assert fig.layout.xaxis.title.text == "time (s)"
    assert all(unit not in str(t.y) for t in fig.data)


@pytest.mark.parametrize(
    ("ours", "why"),
    [
        (Ours.heuristic(3.0), "heuristic"),
        (Ours.stopped(3.0, gap=0.5), "stopped at its limit"),
        (Ours.measured(3.0), "not marked comparable"),
        (Ours(3.0), "does not say whether it is certified"),
        (3.0, "does not say whether it is certified"),  # a plain number
        (Ours.certified("3 of 4"), "not a number"),
        (None, "did not measure"),
    ],
)
def test_no_bar_unless_both_are_certified(ours, why) -> None:
    b = beside("selection", {"seconds": ours})
    r = _row(b, "seconds")
    assert not r.bar and why in r.why and r.figure_text == f"no: {r.why}"


def test_no_bar_where_the_paper_stopped_unless_marked_comparable() -> None:
    b = beside("hybrid", {"gap_min": Ours.certified(0.0, unit="%"), "gap_max": Ours.stopped(40.0)})
    assert "the paper's run stopped" in _row(b, "gap_min").why
    assert _row(b, "gap_min").paper_certified.startswith("no: stopped")
    b = beside(
        "hybrid",
        {
            "gap_max": Ours.stopped(40.0, gap=0.4, unit="%").derived(40.0),
            "seconds_max": Ours(30.0, "stopped", comparable=True),
            "gap_min": Ours(5.0, "stopped", comparable=True),
        },
    )
    assert not _row(b, "gap_max").bar
    assert _row(b, "seconds_max").bar and _row(b, "gap_min").bar
    fig = b.figure()  # two units: two axes, each with its title
    titles = {fig.layout.xaxis.title.text, fig.layout.xaxis2.title.text}
    assert titles == {"gap (%)", "time (s)"}
    assert [t.showlegend for t in fig.data] == [True, True, False, False]


def test_ours_of_solve_results() -> None:
    done = [_result("optimal", 2.0), _result("optimal", 4.0), _result("optimal", 9.0)]
    o = Ours.of(done)
    assert (o.status, o.value, o.unit) == ("certified", 4.0, "s")
    assert o.detail == "median of 3, all certified"
    mixed = [*done[:2], _result("time_limit", 10.0, gap=0.3)]
    o = Ours.of(mixed, how="mean")
    assert o.status == "stopped" and o.gap == pytest.approx(0.3)
    assert o.value == pytest.approx(16 / 3) and "2 of 3 certified" in o.detail
    one = Ours.of(_result("time_limit", 6.0, gap=1.0))
    assert (one.status, one.value, one.gap, one.detail) == ("stopped", 6.0, 1.0, "")
    err = Ours.of(done, "objective", how="mean", unit="L1")
    assert err.status == "certified" and err.unit == "L1" and err.value == 1.0
    hours = o.derived(o.value * 901 / 3600, unit="h")
    assert hours.status == "stopped" and hours.unit == "h" and hours.detail == o.detail
    r = _row(beside("gray-ramp", {"hours_ramp": hours}), "hours_ramp")
    assert not r.bar and "2 of 3 certified" in r.ours_certified
    assert Ours.of([]).value is None
    with pytest.raises(ValueError, match="status"):
        Ours(1.0, "proven")


def test_texts_need_no_certificate() -> None:
    b = beside("architectures", {"photonics": "4 -> 100 -> 100 -> 201: 200 ReLUs"})
    r = _row(b, "photonics")
    assert r.ours_certified == "—" and r.paper_certified == "—" and not r.bar


def test_numpy_numbers_are_numbers() -> None:
    b = beside("selection", {"seconds": Ours.certified(np.float64(2.5))})
    assert b.pairs == [("seconds for the painting's selection", 4998.0, 2.5, "s")]


@pytest.mark.parametrize(
    ("experiment", "ours", "match"),
    [
        ("no-such", {}, "no experiment 'no-such'"),
        ("integer", {"error": 1.0}, r"states no \['error'\]"),
    ],
)
def test_beside_rejects_what_the_paper_does_not_state(experiment, ours, match) -> None:
    with pytest.raises(KeyError, match=match):
        beside(experiment, ours)
