"""The house style of :mod:`nsmlib.plots`: the figure factory, shared colours and small checks.

Every plot module builds its figures with these, so that they share one look (the
``plotly_white`` template, one margin, one palette) and refuse bad input with the same errors:

* layout: :func:`new_figure` (an empty figure or widget, styled), :func:`styled` (the same
  layout on a figure made elsewhere, e.g. by ``make_subplots``), :func:`heading` (a title),
  :func:`time_axes` (axes against wall seconds), :func:`table_figure` (a one-table figure);
* colours: :data:`PALETTE` and :func:`colour_at` (series colours, cycled), the colours of
  incumbent and bound, of sampled values and of the three ReLU states;
* input checks: :func:`labels_for`, :func:`as_matrix`, :func:`as_vector`,
  :func:`finite_or_none`, :func:`named_bounds`, :func:`trace_points`;
* text: :func:`number_text`, :func:`status_text`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.colors import qualitative

from nsmlib.errors import DimensionError, InputError

TEMPLATE = "plotly_white"
MARGIN: dict[str, int] = {"l": 60, "r": 15, "t": 50, "b": 45}
"""Margins in pixels of every figure that does not ask for others."""
LEGEND_TOP: dict[str, Any] = {
    "orientation": "h",
    "yanchor": "bottom",
    "y": 1.0,
    "xanchor": "right",
    "x": 1.0,
}
"""A horizontal legend above the top-right corner of the plot."""

PALETTE: list[str] = list(qualitative.Plotly)
"""Colours of series (designs, bound methods, pieces), cycled by :func:`colour_at`."""
INCUMBENT_COLOR = "#d62728"
"""The incumbent (best objective found) of a solve."""
BOUND_COLOR = "#2ca02c"
"""The dual bound of a solve (no design does better)."""
SAMPLED_COLOUR = "black"
"""What sampled designs reach: the floor under every sound bound."""
STABILITY_COLOURS: dict[str, str] = {
    "active": "#2ca02c",
    "inactive": "#9e9e9e",
    "unstable": "#d62728",
}
"""Bar colours of the three ReLU states under pre-activation bounds."""
TABLE_HEADER = "#e8e8e8"
"""Fill of the header row of tables."""
OBJECTIVE_TITLE = "objective ‖F(x) − t‖₁"
"""Axis title of the inversion objective."""


# --------------------------------------------------------------------------------------------
# layout
# --------------------------------------------------------------------------------------------


def heading(text: str | None) -> dict | None:
    """The layout ``title`` of ``text``; ``None`` (no title) for an empty or missing text."""
    return {"text": text} if text else None


def styled(fig: go.Figure, **layout: Any) -> go.Figure:
    """Apply the house template and margin, then ``layout`` (``None`` values skipped).

    Parameters
    ----------
    fig
        Any figure, e.g. one from ``plotly.subplots.make_subplots``.
    **layout
        Layout properties; ``margin`` replaces :data:`MARGIN`.

    Returns
    -------
    plotly.graph_objects.Figure
        ``fig`` itself.
    """
    base: dict[str, Any] = {"template": TEMPLATE, "margin": dict(MARGIN)}
    base.update({k: v for k, v in layout.items() if v is not None})
    fig.update_layout(**base)
    return fig


def new_figure(*, widget: bool = False, **layout: Any) -> go.Figure:
    """An empty figure in the house style (see :func:`styled`).

    Parameters
    ----------
    widget
        Return a :class:`~plotly.graph_objects.FigureWidget` (for apps that update it in place).
    **layout
        Layout properties; ``None`` values are skipped.
    """
    from nsmlib.plots._widget import figure_widget

    return styled(figure_widget() if widget else go.Figure(), **layout)


def time_axes(yaxis_title: str = OBJECTIVE_TITLE, log_y: bool = False) -> dict[str, Any]:
    """Layout of a figure against wall seconds from zero (incumbent, bound, gap).

    Parameters
    ----------
    yaxis_title
        Title of the value axis.
    log_y
        Logarithmic value axis.

    Returns
    -------
    dict
        Keyword arguments for :func:`new_figure`.
    """
    return {
        "xaxis_title": "seconds",
        "yaxis_title": yaxis_title,
        "yaxis_type": "log" if log_y else None,
        "xaxis_rangemode": "tozero",
    }


def table_figure(
    columns: Mapping[str, Sequence[Any]],
    *,
    fill: Any = "white",
    title: str | None = None,
    width: int | None = None,
    height: int | None = None,
    top: int = 10,
    columnwidth: Sequence[float] | None = None,
) -> go.Figure:
    """A figure of one left-aligned ``go.Table``: column name -> cell texts.

    Parameters
    ----------
    columns
        Header -> the column's cells, top to bottom.
    fill
        Cell fill: one colour, or per column a list of per-row colours.
    title, width, height
        Layout.
    top
        Top margin in pixels (room for the title).
    columnwidth
        Relative column widths.
    """
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        margin={"l": 10, "r": 10, "t": top, "b": 10},
    )
    fig.add_table(
        header={"values": [str(k) for k in columns], "fill_color": TABLE_HEADER, "align": "left"},
        cells={"values": [list(v) for v in columns.values()], "align": "left", "fill_color": fill},
        columnwidth=columnwidth,
    )
    return fig


# --------------------------------------------------------------------------------------------
# colours
# --------------------------------------------------------------------------------------------


def colour_at(i: int, palette: Sequence[str] = PALETTE) -> str:
    """Colour ``i`` of ``palette``, cycled."""
    return palette[i % len(palette)]


# --------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------


def labels_for(labels: Sequence[Any] | None, count: int, stem: str) -> list[str]:
    """``count`` labels as strings: ``labels`` checked, or ``"<stem> 0"``, ``"<stem> 1"``, ...

    Raises
    ------
    InputError
        If ``labels`` does not hold ``count`` entries.
    """
    if labels is None:
        return [f"{stem} {i}" for i in range(count)]
    out = [str(v) for v in labels]
    if len(out) != count:
        raise InputError(f"{len(out)} labels for {count} {stem}s")
    return out


def as_matrix(values: Any, name: str) -> np.ndarray:
    """One curve ``(K,)`` or several ``(m, K)`` as a float ``(m, K)`` array.

    Raises
    ------
    DimensionError
        If ``values`` has more than two dimensions.
    """
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2:
        raise DimensionError(f"{name} must be one curve (K,) or several (m, K), got {a.shape}")
    return a


def as_vector(v: Any, name: str = "values", size: int | None = None) -> np.ndarray | None:
    """A flat float array (``None`` stays ``None``), of ``size`` entries when given.

    Raises
    ------
    DimensionError
        If ``size`` is given and the array has another number of entries.
    """
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if size is not None and a.size != size:
        raise DimensionError(f"{name} has {a.size} entries, expected {size}")
    return a


def finite_or_none(v: Any) -> float | None:
    """``float(v)``, or ``None`` for a missing or non-finite value (plotly leaves it out)."""
    if v is None:
        return None
    f = float(v)
    return f if np.isfinite(f) else None


def named_bounds(bounds: Any) -> dict:
    """``{name: NetworkBounds}`` from a mapping or one bounds object (named by its method).

    Raises
    ------
    InputError
        If no bounds are given.
    DimensionError
        If the bounds cover different numbers of layers (different networks).
    """
    if isinstance(bounds, Mapping):
        named = dict(bounds)
    else:
        named = {getattr(bounds, "method", "bounds"): bounds}
    if not named:
        raise InputError("give at least one set of bounds")
    layers = {len(b.lower) for b in named.values()}
    if len(layers) != 1:
        raise DimensionError(f"the bounds cover different numbers of layers: {sorted(layers)}")
    return named


def trace_points(trace: Any) -> list:
    """The points of a solve trace: a list as given, or the ``trace`` of a result."""
    if hasattr(trace, "trace") and not isinstance(trace, list | tuple):
        trace = trace.trace
    return list(trace or [])


# --------------------------------------------------------------------------------------------
# text
# --------------------------------------------------------------------------------------------


def number_text(v: Any, fmt: str) -> str:
    """``format(v, fmt)``, or ``"-"`` for a missing or non-finite value."""
    f = finite_or_none(v)
    return "-" if f is None else format(f, fmt)


def status_text(status: Any) -> str:
    """A solver status for display (plotly tables draw underscores below the cell's clip)."""
    return str(status).replace("_", " ")
