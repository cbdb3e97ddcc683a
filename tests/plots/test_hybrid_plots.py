"""Figures of :mod:`nsmlib.plots.hybrid` on hand-made traces (no solver)."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.plots import hybrid as hp
from nsmlib.plots import results as rp
from nsmlib.result import TracePoint

INF = float("inf")

#: MILP alone: a slow first incumbent; the hybrid: an injected design, then HiGHS improves it
ALONE = [TracePoint(0.5, INF, 0.0, "milp"), TracePoint(8.0, 2.0, 0.0, "milp")]
HYBRID = [
    TracePoint(0.5, INF, 0.0, "milp"),
    TracePoint(1.5, 0.5, 0.0, "adjoint"),
    TracePoint(2.0, 0.7, 0.1, "milp"),  # not an improvement: no marker
    TracePoint(3.0, 0.4, 0.2, "milp"),
    TracePoint(4.0, 0.4, 0.4, "milp"),
]


def test_incumbents_by_source_keeps_improvements_only():
    marks = hp.incumbents_by_source(HYBRID)
    assert list(marks) == ["adjoint", "milp"]
    assert marks["adjoint"] == {"x": [1.5], "y": [0.5]}
    assert marks["milp"] == {"x": [3.0], "y": [0.4]}
    assert hp.incumbents_by_source([]) == {}


def test_gap_series():
    d = hp.gap_series(HYBRID, until=5.0)
    assert d["x"] == [1.5, 2.0, 3.0, 4.0, 5.0]
    assert d["y"][0] == pytest.approx(1.0) and d["y"][2] == pytest.approx(0.5)
    assert d["y"][-1] == 0.0
    assert hp.gap_series(ALONE)["x"] == [8.0]


def test_race_draws_every_run_and_the_sources():
    fig = hp.race({"MILP alone": ALONE, "hybrid": HYBRID}, until=10.0)
    names = [tr.name for tr in fig.data]
    assert names[:4] == [
        "MILP alone · incumbent",
        "MILP alone · bound",
        "hybrid · incumbent",
        "hybrid · bound",
    ]
    markers = [tr for tr in fig.data if tr.name.startswith("found by")]
    assert {tr.name for tr in markers} == {"found by milp", "found by adjoint"}
    assert sum(bool(tr.showlegend) for tr in markers) == 2  # one legend entry per source
    adj = next(tr for tr in markers if tr.name == hp.marker_name("adjoint"))
    assert list(adj.x) == [1.5] and adj.marker.symbol == hp.SOURCE_STYLE["adjoint"][1]
    assert fig.data[2].x[-1] == 10.0  # extended to the time limit


def test_race_log_axis_floors_zero():
    trace = [TracePoint(1.0, 1.0, 0.0, "milp"), TracePoint(2.0, 0.0, 0.0, "adjoint")]
    fig = hp.race({"hybrid": trace}, log_y=True)
    assert fig.layout.yaxis.type == "log"
    assert min(fig.data[0].y) == hp.LOG_FLOOR and min(fig.data[1].y) == hp.LOG_FLOOR
    gap = hp.gap_race({"hybrid": trace})
    (line,) = gap.data
    assert gap.layout.yaxis.type == "log" and line.name == "hybrid"
    # gap 1 (incumbent 1, bound 0) until the certified design at 2 s, floored on the log axis
    assert list(line.x) == [1.0, 2.0] and list(line.y) == [1.0, hp.LOG_FLOOR]


def test_ramp_plots_nested_and_flat():
    levels = [0.2, 0.5]
    errs = {"4ink": {"NA": [0.1, 0.2], "MILP": [0.05, 0.1]}, "44ink": {"NA": [1.0, 2.0]}}
    fig = hp.ramp_errors(levels, errs, bound={"4ink": [0.05, 0.1], "44ink": [0.0, 0.0]})
    assert [a.text for a in fig.layout.annotations] == ["4ink", "44ink"]
    assert len(fig.data) == 5  # 2 bounds + 3 method curves
    sums = hp.error_sums(errs)
    by_name = {tr.name: tr for tr in sums.data}
    assert list(by_name["NA"].y) == pytest.approx([0.3, 3.0])
    assert list(by_name["MILP"].x) == ["4ink"]
    flat = hp.error_sums({"NA": np.array([1.0, 2.0]), "MILP": [0.5]})
    assert [float(tr.y[0]) for tr in flat.data] == [3.0, 0.5]
    times = hp.method_times({"4ink": {"NA": 1.5, "MILP": [1.0, 2.0]}})
    assert [float(tr.y[0]) for tr in times.data] == [1.5, 3.0]


def test_gapwatch_dashboard_has_one_marker_trace_per_source():
    fig = hp.gapwatch_dashboard(sources=("milp", "adjoint"))
    names = [tr.name for tr in fig.data]
    assert rp.INCUMBENT in names and rp.DESIGN in names
    for s in ("milp", "adjoint"):
        tr = fig.data[names.index(hp.marker_name(s))]
        assert tr.xaxis == "x2" and tr.yaxis == "y2" and len(tr.x) == 0
    assert fig.layout.legend2.orientation == "v"
