"""The Fig. 7 bubble plot (:func:`nsmlib.plots.robustness.robust_bubbles`): one bubble per
design at its place by nominal error, its area the certified deviation, the selection outlined."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib.errors import InputError
from nsmlib.plots import robustness as rb

ROWS = [
    {"index": 0, "objective": 0.05, "worst": 0.20, "bound": 0.21, "gap": 0.05,
     "status": "time_limit", "seconds": 1.5, "method": "milp"},
    {"index": 1, "objective": 0.04, "worst": 0.10, "bound": 0.10, "gap": 0.0,
     "status": "optimal", "seconds": 0.3, "method": "bab"},
    {"index": 2, "objective": 0.06, "worst": 0.07, "bound": 0.07, "gap": 0.0, "status": "optimal"},
    {"index": 3, "objective": 0.065},
    {"index": 4, "objective": 0.07, "status": "stopped"},
    {"index": 5, "objective": 0.08, "worst": 0.3, "bound": float("inf"), "status": "time_limit"},
]  # fmt: skip


def _named(fig: go.Figure) -> dict:
    return {tr.name: tr for tr in fig.data}


def test_one_bubble_per_design_sized_by_the_certified_deviation():
    fig = rb.robust_bubbles(ROWS, 0.02, selected=2)
    assert [tr.name for tr in fig.data] == list(rb.BUBBLE_TRACES)
    t = _named(fig)
    cert, unc, wait = t[rb.CERTIFIED], t[rb.UNCERTIFIED], t[rb.WAITING]
    # x: the place by nominal error (1..N), y: the nominal error
    assert list(cert.customdata) == [1, 2] and list(cert.x) == [1, 3]
    assert np.allclose(cert.y, [0.04, 0.06])
    assert list(unc.customdata) == [0] and list(unc.x) == [2]
    assert list(wait.customdata) == [3, 4, 5] and list(wait.x) == [4, 5, 6]  # no finite bound
    # area proportional to bound - objective, one scale for every bubble trace
    assert cert.marker.sizemode == unc.marker.sizemode == "area"
    assert cert.marker.sizeref == unc.marker.sizeref == t[rb.SIZE_KEY].marker.sizeref
    sizes = np.concatenate([cert.marker.size, unc.marker.size])
    devs = np.array([0.06, 0.01, 0.16])
    assert np.allclose(sizes, devs)
    assert np.all(np.argsort(sizes) == np.argsort(devs))  # monotone in the deviation
    assert cert.marker.color != unc.marker.color
    assert wait.marker.symbol == "circle-open" and np.isscalar(wait.marker.size)
    # hover: nominal, worst attained, certified bound, gap, seconds
    text = cert.text[0]
    for word in ("nominal", "worst attained 0.1", "certified bound 0.1", "gap 0.00 %", "0.30 s"):
        assert word in text, text
    assert "waiting" in wait.text[0] and "stopped" in wait.text[1] and "no finite" in wait.text[2]
    # the size key: reference deviations on the same scale, the largest no larger than the max
    key = t[rb.SIZE_KEY]
    assert key.xaxis == "x2" and 0 < max(key.marker.size) <= 0.16 and key.showlegend is False
    assert "0.02" in fig.layout.title.text
    assert list(fig.layout.xaxis.tickvals) == [1, 2, 3, 4, 5, 6]


def test_the_selected_design_is_outlined():
    t = _named(rb.robust_bubbles(ROWS, 0.02, selected=0))
    ring = t[rb.SELECTED]
    assert list(ring.customdata) == [0] and list(ring.x) == [2] and np.allclose(ring.y, [0.05])
    assert ring.marker.symbol == "circle-open" and ring.marker.line.width >= 2
    assert ring.marker.size[0] > t[rb.UNCERTIFIED].marker.size[0]  # around the bubble
    assert ring.marker.sizeref == t[rb.UNCERTIFIED].marker.sizeref
    waiting = _named(rb.robust_bubbles(ROWS, 0.02, selected=3))[rb.SELECTED]
    assert list(waiting.x) == [4]  # a design still waiting can be selected too
    assert len(_named(rb.robust_bubbles(ROWS, 0.02))[rb.SELECTED].x) == 0


def test_rows_of_rank_designs_and_empty_rows():
    # rank_designs sorts by bound; the plot places by nominal error and names by index
    ranked = sorted(ROWS[:3], key=lambda r: r["bound"])
    t = _named(rb.robust_bubbles(ranked, 0.01, title="mine"))
    assert list(t[rb.CERTIFIED].x) == [1, 3] and list(t[rb.UNCERTIFIED].x) == [2]
    # rows without an index are named by their position
    plain = [{"objective": 0.3, "bound": 0.5, "worst": 0.5, "status": "optimal"}]
    assert list(_named(rb.robust_bubbles(plain, 0.01))[rb.CERTIFIED].customdata) == [0]
    empty = rb.robust_bubbles([], 0.01)
    assert [tr.name for tr in empty.data] == list(rb.BUBBLE_TRACES)
    assert all(len(tr.x) == 0 for tr in empty.data)
    # a zero deviation still draws a (minimum-size) bubble
    flat = [{"index": 0, "objective": 0.2, "worst": 0.2, "bound": 0.2, "status": "optimal"}]
    assert _named(rb.robust_bubbles(flat, 0.01))[rb.CERTIFIED].marker.size[0] > 0


def test_bad_input():
    with pytest.raises(InputError, match="eps"):
        rb.robust_bubbles(ROWS, 0.0)
    with pytest.raises(InputError, match="objective"):
        rb.robust_bubbles([{"index": 0, "bound": 1.0}], 0.01)
    with pytest.raises(InputError, match="no row"):
        rb.robust_bubbles(ROWS, 0.01, selected=42)
