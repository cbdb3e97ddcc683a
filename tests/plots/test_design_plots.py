"""A design over its box (:mod:`nsmlib.plots.design`): the data of the three traces, in either
orientation, and the figure built from them."""

from __future__ import annotations

import pytest

from nsmlib.plots import design as dp


def test_design_bars_data_broadcasts_the_box():
    d = dp.design_bars_data([0.2, 0.8], 0.0, 1.0)
    assert d["names"] == ["x0", "x1"] and d["box_base"] == [0.0, 0.0]
    assert d["box_width"] == [1.0, 1.0] and d["design_text"] == ["0.2", "0.8"]
    assert d["range"] == pytest.approx([-0.05, 1.05])
    assert dp.design_bars_data(None, [0.0, 0.0], 1.0)["design"] == []
    with pytest.raises(ValueError, match="1 names for 2 inputs"):
        dp.design_bars_data([0.1, 0.2], 0.0, 1.0, names=["only one"])


@pytest.mark.parametrize(("orientation", "cat", "val"), [("h", "y", "x"), ("v", "x", "y")])
def test_design_trace_props_in_both_orientations(orientation, cat, val):
    props = dp.design_trace_props([0.5], 0.0, 1.0, ["a"], orientation=orientation)
    assert props[dp.BOX][cat] == ["a"] and props[dp.BOX][val] == [1.0]
    assert props[dp.DESIGN][val] == [0.5] and props[dp.REFERENCE][cat] == []
    traces = dp.design_traces(props, orientation)
    assert [t.name for t in traces] == [dp.BOX, dp.REFERENCE, dp.DESIGN]


def test_design_bars_figure():
    fig = dp.design_bars([0.3, 0.7], 0.0, 1.0, reference=[0.5, 0.5], reference_name="ref")
    assert [t.name for t in fig.data] == [dp.BOX, "ref", dp.DESIGN]
    assert fig.layout.height == dp.design_height(2)
    assert list(fig.layout.xaxis.range) == pytest.approx([-0.05, 1.05])
