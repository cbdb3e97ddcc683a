"""Plotly figures of a design over its box: one marker per input, the box behind it.

:func:`design_bars` draws a design (and optionally a reference design) over its box
``[lower, upper]``, one row per input.  :func:`design_trace_props` gives the data of its three
traces (``box``, the reference, ``design``) in either orientation, so that
:func:`nsmlib.plots.results.inversion_dashboard` draws the same panel and the workbench apps
update it in place; :func:`design_traces` builds the traces from those data.

Examples
--------
>>> from nsmlib.plots import design as dp
>>> dp.design_bars([0.3, 0.7], 0.0, 1.0, ["a", "b"]).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.plots._style import LEGEND_TOP, as_vector, heading, new_figure

__all__ = [
    "BOX",
    "DESIGN",
    "REFERENCE",
    "design_bars",
    "design_bars_data",
    "design_height",
    "design_trace_props",
    "design_traces",
]

DESIGN_COLOR = "#1f77b4"
REFERENCE_COLOR = "#ff7f0e"
BOX_COLOR = "rgba(127, 127, 127, 0.25)"

#: trace names, as the figures label them (the apps find traces by these)
BOX, REFERENCE, DESIGN = "box", "preset design", "design"


def design_bars_data(
    x: Sequence[float] | np.ndarray | None,
    lower: Sequence[float] | np.ndarray | float,
    upper: Sequence[float] | np.ndarray | float,
    names: Iterable[str] | None = None,
) -> dict[str, list]:
    """The columns :func:`design_bars` draws.

    Returns
    -------
    dict
        ``names``, ``box_base``, ``box_width``, ``box_upper``, ``design`` (empty when ``x`` is
        None), ``design_text`` and ``range`` (the x range, the box padded by 5 %).
    """
    lo = np.atleast_1d(np.asarray(lower, dtype=np.float64)).reshape(-1)
    hi = np.atleast_1d(np.asarray(upper, dtype=np.float64)).reshape(-1)
    xv = as_vector(x)
    n = max(lo.size, hi.size, 0 if xv is None else xv.size)
    lo = np.broadcast_to(lo, (n,)) if lo.size == 1 else lo
    hi = np.broadcast_to(hi, (n,)) if hi.size == 1 else hi
    labels = [f"x{i}" for i in range(n)] if names is None else [str(v) for v in names]
    if len(labels) != n:
        raise ValueError(f"{len(labels)} names for {n} inputs")
    span = max(float(np.max(hi) - np.min(lo)), 1e-9) if n else 1.0
    rng = [float(np.min(lo)) - 0.05 * span, float(np.max(hi)) + 0.05 * span] if n else [0, 1]
    return {
        "names": labels,
        "box_base": lo.tolist(),
        "box_width": (hi - lo).tolist(),
        "box_upper": hi.tolist(),
        "design": [] if xv is None else xv.tolist(),
        "design_text": [] if xv is None else [f"{v:.4g}" for v in xv],
        "range": rng,
    }


def design_height(n_inputs: int) -> int:
    """Default height in pixels of :func:`design_bars` for ``n_inputs`` rows."""
    return 150 + 45 * max(int(n_inputs), 1)


def design_trace_props(
    x: Sequence[float] | np.ndarray | None,
    lower: Sequence[float] | np.ndarray | float,
    upper: Sequence[float] | np.ndarray | float,
    names: Iterable[str] | None = None,
    reference: Sequence[float] | np.ndarray | None = None,
    orientation: str = "h",
    max_labels: int = 12,
) -> dict[str, dict[str, Any]]:
    """The data properties of the ``box``, reference and ``design`` traces.

    Used by :func:`design_bars` and :func:`inversion_dashboard`, and by apps that update those
    traces in place (``trace.update(props)``).

    Parameters
    ----------
    x, lower, upper, names, reference
        See :func:`design_bars`.
    orientation
        ``"h"``: one row per input (names on the y axis); ``"v"``: one column per input.
    max_labels
        Label the design markers with their values only up to this many inputs.

    Returns
    -------
    dict
        ``{trace name: {property: value}}`` plus ``"range"``: the value axis range.
    """
    d = design_bars_data(x, lower, upper, names)
    r = design_bars_data(reference, lower, upper, names)
    cat, val = ("y", "x") if orientation == "h" else ("x", "y")
    labels = d["design_text"] if len(d["names"]) <= max_labels else []
    return {
        BOX: {
            cat: d["names"],
            val: d["box_width"],
            "base": d["box_base"],
            "customdata": d["box_upper"],
            "orientation": orientation,
        },
        REFERENCE: {cat: r["names"] if r["design"] else [], val: r["design"]},
        DESIGN: {cat: d["names"] if d["design"] else [], val: d["design"], "text": labels},
        "range": {"range": d["range"]},
    }


def design_traces(
    props: dict[str, dict[str, Any]], orientation: str = "h", reference_name: str = REFERENCE
) -> list[go.BaseTraceType]:
    """The ``box``, reference and ``design`` traces of the data :func:`design_trace_props` gives.

    Parameters
    ----------
    props
        From :func:`design_trace_props` (with the same ``orientation``).
    orientation
        ``"h"`` or ``"v"`` (see :func:`design_trace_props`).
    reference_name
        Legend name of the reference design.

    Returns
    -------
    list of plotly trace
        A ``go.Bar`` (the box) and two ``go.Scatter`` (reference, design).
    """
    cat = "%{y}" if orientation == "h" else "%{x}"
    val = "%{x" if orientation == "h" else "%{y"
    return [
        go.Bar(
            **props[BOX],
            name=BOX,
            marker={"color": BOX_COLOR, "line": {"color": "rgba(127,127,127,0.8)", "width": 1}},
            hovertemplate=cat + ": box [%{base:.4g}, %{customdata:.4g}]<extra></extra>",
            width=0.5,
            showlegend=False,
        ),
        go.Scatter(
            **props[REFERENCE],
            mode="markers",
            name=reference_name,
            marker={
                "color": "rgba(0,0,0,0)",
                "size": 15,
                "symbol": "circle",
                "line": {"color": REFERENCE_COLOR, "width": 2},
            },
            hovertemplate=cat + ": " + reference_name + " " + val + ":.6g}<extra></extra>",
        ),
        go.Scatter(
            **props[DESIGN],
            mode="markers+text",
            name=DESIGN,
            textposition="top center" if orientation == "h" else "middle right",
            marker={"color": DESIGN_COLOR, "size": 12, "symbol": "diamond"},
            hovertemplate=cat + " = " + val + ":.6g}<extra></extra>",
            cliponaxis=False,
        ),
    ]


def design_bars(
    x: Sequence[float] | np.ndarray | None,
    lower: Sequence[float] | np.ndarray | float,
    upper: Sequence[float] | np.ndarray | float,
    names: Iterable[str] | None = None,
    *,
    reference: Sequence[float] | np.ndarray | None = None,
    reference_name: str = REFERENCE,
    title: str | None = "Design",
    width: int | None = None,
    height: int | None = None,
    widget: bool = False,
) -> go.Figure:
    """The design as markers over its box ``[lower, upper]``, one row per input.

    Parameters
    ----------
    x
        The design (``None`` draws the box alone).
    lower, upper
        The design box (numbers or one value per input).
    names
        Input names (``x0, x1, ...`` by default).
    reference
        Optionally another design to compare with (e.g. the one that generated the target),
        drawn as hollow circles.
    reference_name
        Its legend name.
    title, width, height
        Layout; the height grows with the number of inputs by default.
    widget
        Return a :class:`~plotly.graph_objects.FigureWidget`.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces, in order: ``box`` (grey bars from lower to upper), the reference (hollow
        circles, empty without one), ``design`` (diamonds labelled with their values).
    """
    props = design_trace_props(x, lower, upper, names, reference, orientation="h")
    fig = new_figure(
        widget=widget,
        title=heading(title),
        width=width,
        height=height if height is not None else design_height(len(props[BOX]["y"])),
        xaxis_title="value",
        barmode="overlay",
        legend=LEGEND_TOP,
    )
    fig.add_traces(design_traces(props, "h", reference_name))
    fig.update_yaxes(autorange="reversed", automargin=True)
    fig.update_xaxes(range=props["range"]["range"])
    return fig
