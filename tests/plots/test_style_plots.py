"""The shared style of the figures (:mod:`nsmlib.plots._style`): one template and margin, one
palette, and the same checks and errors in every plot module."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
import pytest

from nsmlib import compute_bounds, random_mlp
from nsmlib.bounds import NetworkBounds
from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import _style as st
from nsmlib.result import TracePoint


@pytest.mark.parametrize(("text", "expected"), [("a title", {"text": "a title"}), ("", None)])
def test_heading(text, expected):
    assert st.heading(text) == expected
    assert st.heading(None) is None


@pytest.mark.parametrize(("widget", "kind"), [(False, go.Figure), (True, go.FigureWidget)])
def test_new_figure_in_the_house_style(widget, kind):
    fig = st.new_figure(widget=widget, height=300, width=None, title=st.heading("t"))
    assert isinstance(fig, kind)
    assert fig.layout.template == pio.templates[st.TEMPLATE]
    assert fig.layout.margin.l == st.MARGIN["l"] and fig.layout.height == 300
    assert fig.layout.width is None and fig.layout.title.text == "t"
    other = st.styled(go.Figure(), margin={"l": 1, "r": 2, "t": 3, "b": 4})
    assert (other.layout.margin.l, other.layout.margin.b) == (1, 4)


def test_table_figure_header_cells_and_fill():
    fig = st.table_figure({"a": ["1", "2"], "b": ["x", "y"]}, fill=[["red", "blue"]], top=40)
    (tab,) = fig.data
    assert list(tab.header.values) == ["a", "b"]
    assert [list(c) for c in tab.cells.values] == [["1", "2"], ["x", "y"]]
    assert tab.header.fill.color == st.TABLE_HEADER
    assert fig.layout.margin.t == 40 and fig.layout.title.text is None


def test_colour_at_cycles_the_palette():
    n = len(st.PALETTE)
    assert st.colour_at(0) == st.colour_at(n) == st.PALETTE[0]
    assert st.colour_at(3, ["a", "b"]) == "b"


def test_labels_for_defaults_and_checks():
    assert st.labels_for(None, 2, "design") == ["design 0", "design 1"]
    assert st.labels_for([1, "b"], 2, "design") == ["1", "b"]
    with pytest.raises(InputError, match="1 labels for 2 designs"):
        st.labels_for(["a"], 2, "design")


def test_as_matrix_and_as_vector():
    assert st.as_matrix([1.0, 2.0], "curve").shape == (1, 2)
    assert st.as_matrix(np.zeros((3, 2)), "curves").shape == (3, 2)
    with pytest.raises(DimensionError, match="curves must be one curve"):
        st.as_matrix(np.zeros((2, 2, 2)), "curves")
    assert st.as_vector(None) is None
    assert st.as_vector([[1, 2], [3, 4]]).tolist() == [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(DimensionError, match="eps has 2 entries, expected 3"):
        st.as_vector([0.1, 0.2], "eps", 3)


@pytest.mark.parametrize(
    ("value", "finite", "text"),
    [(None, None, "-"), (float("inf"), None, "-"), (float("nan"), None, "-"), (2, 2.0, "2.00")],
)
def test_finite_or_none_and_number_text(value, finite, text):
    assert st.finite_or_none(value) == finite
    assert st.number_text(value, ".2f") == text


def test_status_text():
    assert st.status_text("time_limit") == "time limit"


def test_named_bounds_from_one_or_many():
    net = random_mlp([2, 3, 1], seed=0)
    lp = compute_bounds(net, -1.0, 1.0, "lp", cache=False)
    assert st.named_bounds(lp) == {"lp": lp}
    assert list(st.named_bounds({"a": lp, "b": lp})) == ["a", "b"]
    with pytest.raises(InputError):
        st.named_bounds({})
    other = NetworkBounds([np.zeros(2)], [np.ones(2)], np.zeros(1), np.ones(1))
    with pytest.raises(DimensionError):
        st.named_bounds({"a": lp, "b": other})


def test_trace_points_of_lists_and_results():
    pts = [TracePoint(0.0, 1.0, 0.0), TracePoint(1.0, 0.5, 0.5)]
    assert st.trace_points(pts) == pts
    assert st.trace_points(tuple(pts)) == pts
    assert st.trace_points(SimpleNamespace(trace=pts)) == pts
    assert st.trace_points(None) == []
