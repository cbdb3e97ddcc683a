"""Plotly figures for the result of an inversion: target vs prediction, the gap, the design.

Every builder returns a :class:`plotly.graph_objects.Figure` (or a
:class:`~plotly.graph_objects.FigureWidget` with ``widget=True``), so the same figures serve
notebooks, scripts (``fig.write_html``) and the workbench apps.  :func:`inversion_dashboard` puts
the four panels (target vs prediction, incumbent and bound, design, residual) in one figure;
the apps update its traces in place with the ``*_data`` helpers.  The gap panel is built by
:mod:`nsmlib.plots.gap` and the design panel by :mod:`nsmlib.plots.design`; the builders and
trace names of theirs that the apps use are part of this module's interface too
(:data:`__all__`), so that the apps reach every panel of the dashboard here.

Examples
--------
>>> from nsmlib import surrogates
>>> from nsmlib.problem import InverseProblem
>>> from nsmlib.plots import results as rp
>>> s = surrogates.load("demo-peaks-2")
>>> t = s.network.forward([0.3, 0.7])
>>> res = InverseProblem(s.network, t, s.lower, s.upper).solve()  # doctest: +SKIP
>>> rp.target_vs_prediction(res, s.output_axis).show()  # doctest: +SKIP
>>> rp.gap_trace(res.trace).show()  # doctest: +SKIP
>>> rp.design_bars(res.x, s.lower, s.upper, s.input_names).show()  # doctest: +SKIP
>>> fig = rp.inversion_dashboard(res, s.output_axis, lower=s.lower, upper=s.upper)  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.plots._style import (
    LEGEND_TOP,
    OBJECTIVE_TITLE,
    TEMPLATE,
    as_vector,
    heading,
    new_figure,
)
from nsmlib.plots._widget import figure_widget
from nsmlib.plots.design import (
    BOX,
    DESIGN,
    REFERENCE,
    design_bars,
    design_trace_props,
    design_traces,
)
from nsmlib.plots.gap import (
    BOUND,
    INCUMBENT,
    gap_title,
    gap_trace,
    gap_trace_data,
    gap_traces,
)

TARGET_COLOR = "#1f77b4"
PREDICTION_COLOR = "#d62728"
PROCESS_COLOR = "#7f7f7f"
RESIDUAL_POS = "#d62728"
RESIDUAL_NEG = "#1f77b4"

#: trace names, as the figures label them (the apps find traces by these; ``INCUMBENT`` and
#: ``BOUND`` come from :mod:`nsmlib.plots.gap`, ``BOX``, ``REFERENCE`` and ``DESIGN`` from
#: :mod:`nsmlib.plots.design`)
TARGET, PREDICTION, PROCESS = "target", "prediction F(x)", "process at x"
RESIDUAL = "residual"

#: panels of :func:`inversion_dashboard`: name -> (x axis, y axis, title annotation index)
DASHBOARD_PANELS: dict[str, tuple[str, str, int]] = {
    "target": ("xaxis", "yaxis", 0),
    "gap": ("xaxis2", "yaxis2", 1),
    "design": ("xaxis3", "yaxis3", 2),
    "residual": ("xaxis4", "yaxis4", 3),
}

__all__ = [
    "BOUND",
    "BOX",
    "DASHBOARD_PANELS",
    "DESIGN",
    "INCUMBENT",
    "PREDICTION",
    "PROCESS",
    "REFERENCE",
    "RESIDUAL",
    "TARGET",
    "design_bars",
    "design_trace_props",
    "gap_title",
    "gap_trace",
    "gap_trace_data",
    "inversion_dashboard",
    "residual_data",
    "target_vs_prediction",
]


# --------------------------------------------------------------------------------------------
# target vs prediction
# --------------------------------------------------------------------------------------------


def _split_result(result_or_arrays: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(target, prediction)`` from a result, a mapping or a ``(target, prediction)`` pair."""
    if result_or_arrays is None:
        return None, None
    if hasattr(result_or_arrays, "prediction") and hasattr(result_or_arrays, "target"):
        return as_vector(result_or_arrays.target), as_vector(result_or_arrays.prediction)
    if isinstance(result_or_arrays, dict):
        return as_vector(result_or_arrays.get("target")), as_vector(
            result_or_arrays.get("prediction")
        )
    if isinstance(result_or_arrays, tuple | list) and len(result_or_arrays) == 2:
        first = result_or_arrays[0]
        if first is None or np.ndim(first) == 1:
            return as_vector(first), as_vector(result_or_arrays[1])
    return as_vector(result_or_arrays), None  # a single array: the target alone


def _target_traces(
    t: np.ndarray | None, p: np.ndarray | None, q: np.ndarray | None, xs: np.ndarray
) -> list[go.Scatter]:
    def col(v: np.ndarray | None) -> tuple[Any, Any]:
        return (xs, v) if v is not None else ([], [])

    return [
        go.Scatter(
            x=col(t)[0],
            y=col(t)[1],
            name=TARGET,
            mode="lines+markers",
            line={"color": TARGET_COLOR, "width": 2},
            marker={"size": 7},
        ),
        go.Scatter(
            x=col(p)[0],
            y=col(p)[1],
            name=PREDICTION,
            mode="lines+markers",
            line={"color": PREDICTION_COLOR, "width": 2, "dash": "dash"},
            marker={"size": 6, "symbol": "x"},
        ),
        go.Scatter(
            x=col(q)[0],
            y=col(q)[1],
            name=PROCESS,
            mode="lines",
            line={"color": PROCESS_COLOR, "width": 1.5, "dash": "dot"},
        ),
    ]


def target_vs_prediction(
    result_or_arrays: Any,
    axis: Sequence[float] | np.ndarray | None = None,
    *,
    target: Sequence[float] | np.ndarray | None = None,
    prediction: Sequence[float] | np.ndarray | None = None,
    simulated: Sequence[float] | np.ndarray | None = None,
    axis_name: str = "output",
    value_name: str = "value",
    title: str | None = "Target vs prediction",
    width: int | None = None,
    height: int | None = 360,
    widget: bool = False,
) -> go.Figure:
    """The target and the network's re-simulated prediction over the output axis.

    Parameters
    ----------
    result_or_arrays
        An :class:`~nsmlib.result.InversionResult` (its ``target`` and ``prediction``), a dict
        with those keys, a ``(target, prediction)`` pair, a single target array, or ``None``.
    axis
        x values of the outputs (e.g. ``Surrogate.output_axis``); ``0..n-1`` when omitted.
    target, prediction
        Override what ``result_or_arrays`` gives.
    simulated
        Optionally, the analytic process at the design (the surrogate's ground truth), drawn
        dotted so the surrogate error is visible.
    axis_name, value_name
        Axis titles.
    title, width, height
        Layout; ``width=None`` lets plotly size the figure.
    widget
        Return a :class:`~plotly.graph_objects.FigureWidget`.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces, in order: ``target``, ``prediction F(x)``, ``process at x`` (the last two are
        empty when not given).
    """
    t, p = _split_result(result_or_arrays)
    t = as_vector(target) if target is not None else t
    p = as_vector(prediction) if prediction is not None else p
    q = as_vector(simulated)
    n = next((len(v) for v in (t, p, q) if v is not None), 0)
    xs = np.arange(n, dtype=float) if axis is None else np.asarray(axis, dtype=float).reshape(-1)
    fig = new_figure(
        widget=widget,
        title=heading(title),
        width=width,
        height=height,
        xaxis_title=axis_name,
        yaxis_title=value_name,
        legend=LEGEND_TOP,
    )
    fig.add_traces(_target_traces(t, p, q, xs))
    return fig


def residual_data(
    target: Sequence[float] | np.ndarray | None,
    prediction: Sequence[float] | np.ndarray | None,
    axis: Sequence[float] | np.ndarray | None = None,
) -> dict[str, Any]:
    """Bars of ``prediction - target`` per output: ``x``, ``y`` and ``colors`` (by sign)."""
    t, p = as_vector(target), as_vector(prediction)
    if t is None or p is None or t.size != p.size:
        return {"x": [], "y": [], "colors": []}
    xs = np.arange(t.size, dtype=float) if axis is None else np.asarray(axis, dtype=float)
    r = p - t
    return {
        "x": xs.tolist(),
        "y": r.tolist(),
        "colors": [RESIDUAL_POS if v >= 0 else RESIDUAL_NEG for v in r],
    }


# --------------------------------------------------------------------------------------------
# all four panels in one figure
# --------------------------------------------------------------------------------------------


def inversion_dashboard(
    result_or_arrays: Any = None,
    axis: Sequence[float] | np.ndarray | None = None,
    *,
    target: Sequence[float] | np.ndarray | None = None,
    prediction: Sequence[float] | np.ndarray | None = None,
    simulated: Sequence[float] | np.ndarray | None = None,
    trace: Any = None,
    x: Sequence[float] | np.ndarray | None = None,
    lower: Sequence[float] | np.ndarray | float = 0.0,
    upper: Sequence[float] | np.ndarray | float = 1.0,
    names: Iterable[str] | None = None,
    reference: Sequence[float] | np.ndarray | None = None,
    axis_name: str = "output",
    width: int | None = 1220,
    height: int | None = 760,
    widget: bool = False,
) -> go.Figure:
    """Target vs prediction, incumbent and bound, the design and the residual in one figure.

    One figure instead of four keeps a page light: every plotly ``FigureWidget`` loads its own
    copy of plotly.js in the browser.

    Parameters
    ----------
    result_or_arrays
        An :class:`~nsmlib.result.InversionResult` (gives target, prediction, trace and
        design) or what :func:`target_vs_prediction` takes; ``None`` for empty panels.
    axis
        x values of the outputs.
    target, prediction, simulated
        See :func:`target_vs_prediction`; override the result's.
    trace
        See :func:`gap_trace`; default the result's.
    x
        The design; default the result's.
    lower, upper, names
        The design box and input names (see :func:`design_bars`).
    reference
        A design to compare with (see :func:`design_bars`).
    axis_name
        Title of the output axis.
    width, height
        Figure size in pixels.
    widget
        Return a :class:`~plotly.graph_objects.FigureWidget`.

    Returns
    -------
    plotly.graph_objects.Figure
        Panels as in :data:`DASHBOARD_PANELS`; traces named ``target``, ``prediction F(x)``,
        ``process at x``, ``incumbent``, ``bound``, ``box``, ``preset design``, ``design``,
        ``residual``.
    """
    t, p = _split_result(result_or_arrays)
    t = as_vector(target) if target is not None else t
    p = as_vector(prediction) if prediction is not None else p
    if trace is None and hasattr(result_or_arrays, "trace"):
        trace = result_or_arrays.trace
    if x is None and hasattr(result_or_arrays, "x"):
        x = result_or_arrays.x
    n = next((len(v) for v in (t, p) if v is not None), 0)
    xs = np.arange(n, dtype=float) if axis is None else np.asarray(axis, dtype=float).reshape(-1)
    gap = gap_trace_data(trace)
    design = design_trace_props(x, lower, upper, names, reference, orientation="v")
    res = residual_data(t, p, xs)

    titles = ["Target vs prediction", gap_title(gap), "Design", "Residual F(x) − t"]
    fig = make_subplots(
        rows=2,
        cols=2,
        subplot_titles=titles,
        horizontal_spacing=0.09,
        vertical_spacing=0.16,
        row_heights=[0.56, 0.44],
        figure=figure_widget() if widget else None,
    )
    _add_dashboard_traces(fig, t, p, as_vector(simulated), xs, gap, design, res)
    fig.update_layout(
        template=TEMPLATE,
        width=width,
        height=height,
        margin={"l": 60, "r": 20, "t": 60, "b": 50},
        barmode="overlay",
    )
    _place_panel_titles_and_legends(fig)
    _dashboard_axes(fig, axis_name, design["range"]["range"])
    return fig


def _add_dashboard_traces(
    fig: go.Figure,
    t: np.ndarray | None,
    p: np.ndarray | None,
    simulated: np.ndarray | None,
    xs: np.ndarray,
    gap: dict,
    design: dict,
    res: dict,
) -> None:
    """The traces of the four dashboard panels, each panel's in its own legend."""
    for tr in _target_traces(t, p, simulated, xs):
        tr.legend = _DASHBOARD_LEGENDS["target"]
        fig.add_trace(tr, row=1, col=1)
    for tr in gap_traces(gap):
        tr.legend = _DASHBOARD_LEGENDS["gap"]
        fig.add_trace(tr, row=1, col=2)
    for tr in design_traces(design, "v"):
        tr.legend = _DASHBOARD_LEGENDS["design"]
        fig.add_trace(tr, row=2, col=1)
    fig.add_trace(
        go.Bar(
            x=res["x"],
            y=res["y"],
            marker={"color": res["colors"]},
            name=RESIDUAL,
            showlegend=False,
            hovertemplate="%{x:.4g}: %{y:.4g}<extra></extra>",
        ),
        row=2,
        col=2,
    )


_DASHBOARD_LEGENDS = {"target": "legend", "gap": "legend2", "design": "legend3"}
"""The legend of each dashboard panel that has one."""


def _place_panel_titles_and_legends(fig: go.Figure) -> None:
    """Legends top-right of their panels, titles top-left."""
    for panel, (xa, ya, ann) in DASHBOARD_PANELS.items():
        xd, yd = fig.layout[xa].domain, fig.layout[ya].domain
        a = fig.layout.annotations[ann]
        a.update(x=xd[0], xanchor="left", y=yd[1], yanchor="bottom", font={"size": 15})
        if panel in _DASHBOARD_LEGENDS:
            fig.layout[_DASHBOARD_LEGENDS[panel]] = {
                "orientation": "h",
                "x": xd[1],
                "xanchor": "right",
                "y": yd[1],
                "yanchor": "bottom",
                "bgcolor": "rgba(255,255,255,0)",
                "font": {"size": 11},
            }


def _dashboard_axes(fig: go.Figure, axis_name: str, design_range: Any) -> None:
    """The four panels' axis titles; the design panel's value axis spans ``design_range``."""
    fig.update_xaxes(title_text=axis_name, row=1, col=1)
    fig.update_yaxes(title_text="value", row=1, col=1)
    fig.update_xaxes(title_text="seconds", rangemode="tozero", row=1, col=2)
    fig.update_yaxes(title_text=OBJECTIVE_TITLE, row=1, col=2)
    fig.update_yaxes(title_text="value", range=design_range, row=2, col=1)
    fig.update_xaxes(automargin=True, row=2, col=1)
    fig.update_xaxes(title_text=axis_name, row=2, col=2)
    fig.update_yaxes(title_text="F(x) − t", zeroline=True, row=2, col=2)
