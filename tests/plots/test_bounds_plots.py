"""Figure helpers of notebooks 04 and 06 (:mod:`nsmlib.plots.bounds`): every builder draws what
it is given, with the documented traces, and refuses inconsistent input."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib import compute_bounds, random_mlp
from nsmlib.bounds import NetworkBounds
from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import bounds as bp


@pytest.fixture(scope="module")
def net():
    return random_mlp([2, 6, 5, 3], seed=3, name="plot-toy")


@pytest.fixture(scope="module")
def bounds(net):
    return {m: compute_bounds(net, -1.0, 1.0, m, cache=False) for m in ("ibp", "lp")}


@pytest.fixture(scope="module")
def pre(net):
    X = np.random.default_rng(0).uniform(-1.0, 1.0, size=(400, 2))
    return net.pre_activations(X)


def test_sampled_unstable_is_a_floor(bounds, pre):
    floor = bp.sampled_unstable(pre)
    assert len(floor) == 2
    for b in bounds.values():
        assert all(f <= u for f, u in zip(floor, b.unstable_per_layer(), strict=True))
    # a neuron of one sign on every sample does not count
    a = [np.array([[1.0, -1.0], [2.0, 1.0]]), np.zeros((2, 1))]
    assert bp.sampled_unstable(a) == [1]


def test_stability_by_layer_stacks_counts_per_layer_and_method(bounds):
    fig = bp.stability_by_layer(bounds, floor=[1, 2])
    assert isinstance(fig, go.Figure)
    bars = [t for t in fig.data if isinstance(t, go.Bar)]
    assert len(bars) == 3 and fig.layout.barmode == "stack"
    # two layers x two methods, layer-major
    assert list(bars[0].x[0]) == ["layer 0", "layer 0", "layer 1", "layer 1"]
    assert list(bars[0].x[1]) == ["ibp", "lp", "ibp", "lp"]
    unstable = bars[2].y
    assert list(unstable) == [
        bounds["ibp"].counts()[0]["unstable"],
        bounds["lp"].counts()[0]["unstable"],
        bounds["ibp"].counts()[1]["unstable"],
        bounds["lp"].counts()[1]["unstable"],
    ]
    total = np.add(np.add(bars[0].y, bars[1].y), bars[2].y)
    assert list(total) == [6, 6, 5, 5]
    (floor,) = [t for t in fig.data if isinstance(t, go.Scatter)]
    assert list(floor.y) == [1, 1, 2, 2]
    with pytest.raises(DimensionError):
        bp.stability_by_layer(bounds, floor=[1])


def test_stability_by_layer_takes_one_bounds_object(bounds):
    fig = bp.stability_by_layer(bounds["lp"])
    assert list(fig.data[0].x[1]) == ["lp", "lp"]
    with pytest.raises(InputError):
        bp.stability_by_layer({})


def test_interval_widths_per_layer_and_samples(bounds, pre):
    fig = bp.interval_widths(bounds, pre)
    bars = [t for t in fig.data if isinstance(t, go.Bar)]
    assert [b.name for b in bars] == ["ibp", "lp"]
    assert list(bars[0].x) == ["layer 0", "layer 1", "output"]
    ibp = bounds["ibp"]
    assert np.allclose(
        bars[0].y, [np.mean(u - l) for l, u in zip(ibp.lower, ibp.upper, strict=True)]
    )
    # LP bounds are never wider than interval bounds
    assert np.all(np.asarray(bars[1].y) <= np.asarray(bars[0].y) + 1e-9)
    (sampled,) = [t for t in fig.data if isinstance(t, go.Scatter)]
    assert np.all(np.asarray(sampled.y) <= np.asarray(bars[1].y) + 1e-9)
    assert fig.layout.yaxis.type == "log"
    hidden = bp.interval_widths(bounds, statistic="sum", include_output=False, log=False)
    assert list(hidden.data[0].x) == ["layer 0", "layer 1"]
    assert np.isclose(hidden.data[0].y[0], np.sum(ibp.upper[0] - ibp.lower[0]))
    with pytest.raises(InputError):
        bp.interval_widths(bounds, statistic="max")
    with pytest.raises(DimensionError):
        bp.interval_widths(bounds, pre[:2])


def test_bounds_of_different_networks_are_refused(bounds):
    other = NetworkBounds([np.zeros(2)], [np.ones(2)], np.zeros(1), np.ones(1))
    with pytest.raises(DimensionError):
        bp.interval_widths({"a": bounds["ibp"], "b": other})


ROWS = [
    {"method": "ibp", "binaries": 40, "seconds": 5.0, "status": "time_limit", "gap": 1.0},
    {"method": "lp", "binaries": 20, "seconds": 1.5, "status": "optimal", "gap": 0.0},
    {"method": "ibp", "binaries": 40, "seconds": 4.0, "status": "optimal", "gap": 0.0},
    {"method": "milp", "binaries": 15, "seconds": float("inf"), "status": "time_limit"},
]


def test_binaries_vs_time_one_trace_per_method():
    fig = bp.binaries_vs_time(ROWS)
    assert [t.name for t in fig.data] == ["ibp", "lp", "milp"]
    ibp = fig.data[0]
    assert list(ibp.x) == [40, 40] and list(ibp.y) == [5.0, 4.0]
    assert list(ibp.marker.symbol) == ["x", "circle"]
    assert fig.data[2].y == (None,)  # a non-finite value is left out
    gap = bp.binaries_vs_time(ROWS, y="gap", log_y=True)
    assert gap.layout.yaxis.type == "log"
    with pytest.raises(InputError):
        bp.binaries_vs_time([])
    with pytest.raises(InputError):
        bp.binaries_vs_time([{"method": "lp", "binaries": 1}])


def test_integer_vs_rounded_two_rows():
    fig = bp.integer_vs_rounded(
        ["t0", "t1"],
        {"integer optimum": [1.0, 2.0], "rounded": [1.5, 3.0]},
        {"integer optimum": [1.2, 2.2], "rounded": [1.4, float("nan")]},
    )
    assert len(fig.data) == 4
    assert [t.showlegend for t in fig.data] == [True, True, False, False]
    assert fig.data[0].marker.color == fig.data[2].marker.color
    assert fig.data[2].yaxis == "y2" and list(fig.data[0].x) == ["t0", "t1"]
    one = bp.integer_vs_rounded(["t0"], {"integer optimum": [1.0]})
    assert len(one.data) == 1
    with pytest.raises(DimensionError):
        bp.integer_vs_rounded(["t0", "t1"], {"integer optimum": [1.0]})
    with pytest.raises(InputError):
        bp.integer_vs_rounded(["t0"], {"a": [1.0]}, {"b": [1.0]})
    with pytest.raises(InputError):
        bp.integer_vs_rounded(["t0"], {})


def test_table_formats_cells():
    fig = bp.table(
        {
            "case": ["paper", "ours"],
            "error": [19.47, float("nan")],
            "n": [16, 8],
            "ok": [True, False],
        },
        formats={"error": ".2f"},
        shade=["#ffffff", "#eeeeee"],
        title="comparison",
    )
    (tab,) = fig.data
    assert list(tab.header.values) == ["case", "error", "n", "ok"]
    assert [list(c) for c in tab.cells.values] == [
        ["paper", "ours"],
        ["19.47", "-"],
        ["16", "8"],
        ["yes", "no"],
    ]
    with pytest.raises(DimensionError):
        bp.table({"a": [1], "b": [1, 2]})
    with pytest.raises(InputError):
        bp.table({"a": [1]}, shade=["#fff", "#000"])
    with pytest.raises(InputError):
        bp.table({})
