"""The incumbent and bound of a solve (:mod:`nsmlib.plots.gap`): traces in every accepted form
become the same finite step series."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.plots import gap
from nsmlib.result import TracePoint

POINTS = [TracePoint(0.0, np.inf, -np.inf), TracePoint(1.0, 2.0, 0.5), TracePoint(2.0, 1.0, 1.0)]


@pytest.mark.parametrize(
    "trace",
    [
        POINTS,
        [p.as_dict() for p in POINTS],
        [(p.seconds, p.incumbent, p.bound) for p in POINTS],
    ],
    ids=["points", "dicts", "tuples"],
)
def test_every_form_of_trace_gives_the_same_series(trace):
    s, inc, bnd = gap.trace_columns(trace)
    assert s.tolist() == [0.0, 1.0, 2.0]
    assert inc[1:].tolist() == [2.0, 1.0] and not np.isfinite(inc[0])
    data = gap.gap_trace_data(trace, until=3.0)
    assert data["incumbent_x"] == [1.0, 2.0, 3.0] and data["incumbent_y"] == [2.0, 1.0, 1.0]
    assert data["bound_x"] == [1.0, 2.0, 3.0] and data["bound_y"] == [0.5, 1.0, 1.0]


def test_gap_title_and_figure():
    data = gap.gap_trace_data(POINTS[:2])
    assert gap.gap_title(data) == "Incumbent and bound (gap 75.00 %)"
    assert gap.gap_title(gap.gap_trace_data([])) == "Incumbent and bound"
    fig = gap.gap_trace(POINTS, title="")
    assert [t.name for t in fig.data] == [gap.INCUMBENT, gap.BOUND]
    assert [t.line.shape for t in fig.data] == ["hv", "hv"]
    assert gap.gap_trace(POINTS).layout.title.text == "Incumbent and bound (gap 0.00 %)"
