r"""Figures for comparing inverse-design methods: gradient baselines, the MILP and the hybrid.

* :func:`incumbents_by_source` / :func:`source_markers` mark every improving incumbent of a
  solve trace by who found it (``milp``: HiGHS's own search, ``adjoint``: a neural-adjoint
  design injected into HiGHS by the hybrid, ``gradient``, ``polish``, ``bab``, ...);
* :func:`race` draws several solves of one problem on one time axis (incumbent solid, bound
  dashed, one colour per run, markers by source), and :func:`gap_race` their relative gaps
  :math:`(f - \underline f) / |f|`;
* :func:`ramp_errors`, :func:`error_sums` and :func:`method_times` are the gray-ramp comparison
  of the paper's Fig. 2: the error :math:`\|F(x) - t\|_1` per target and method, its sum over
  the ramp, and the seconds each method took;
* :func:`gapwatch_dashboard` is the four-panel :func:`nsmlib.plots.results.inversion_dashboard`
  with one marker trace per source in its gap panel (App 3 updates it in place), and, with
  ``runs=k``, ``k`` empty pairs of earlier-run curves under the live ones
  (:func:`run_trace_name`, :data:`RUN_OVERLAY_COLORS`): the paper's Fig. 6 overlay.

Examples
--------
>>> from nsmlib.plots import hybrid as hp
>>> fig = hp.race({"MILP alone": res_milp.trace, "hybrid": res_hybrid.trace})  # doctest: +SKIP
>>> hp.error_sums({"NA": na_objectives, "MILP": milp_objectives})  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.plots import results as rp
from nsmlib.plots._style import (
    BOUND_COLOR,
    LEGEND_TOP,
    OBJECTIVE_TITLE,
    heading,
    new_figure,
    styled,
    time_axes,
    trace_points,
)
from nsmlib.plots.gap import gap_trace_data
from nsmlib.result import relative_gap

#: incumbent sources in drawing order, with their colours and marker symbols
SOURCE_STYLE: dict[str, tuple[str, str]] = {
    "milp": ("#d62728", "circle"),
    "adjoint": ("#9467bd", "star"),
    "bab": ("#17becf", "diamond"),
    "gradient": ("#ff7f0e", "triangle-up"),
    "start": ("#ff7f0e", "triangle-up"),
    "polish": ("#8c564b", "square"),
    "enumeration": ("#7f7f7f", "cross"),
}
#: colours of the runs of :func:`race` and of the methods of the ramp plots, in order
RUN_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]
#: colours of the earlier runs App 3 keeps under the live one (neither the live incumbent's red
#: nor the live bound's green)
RUN_OVERLAY_COLORS = ["#1f77b4", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2"]
#: y values below this are drawn at it on logarithmic axes (an objective of 1e-15 is 0)
LOG_FLOOR = 1e-9

__all__ = [
    "LOG_FLOOR",
    "RUN_OVERLAY_COLORS",
    "SOURCE_STYLE",
    "error_sums",
    "gap_race",
    "gap_series",
    "gapwatch_dashboard",
    "incumbents_by_source",
    "marker_name",
    "method_times",
    "race",
    "ramp_errors",
    "run_trace_name",
    "source_markers",
]


def marker_name(source: str) -> str:
    """Name of the marker trace of one source (``"found by adjoint"``)."""
    return f"found by {source}"


def run_trace_name(k: int, key: str) -> str:
    """Name of the ``key`` (``incumbent`` or ``bound``) curve of kept run ``k`` (from 1):
    ``"run 1 incumbent"``."""
    return f"run {int(k)} {key}"


def incumbents_by_source(trace: Any) -> dict[str, dict[str, list[float]]]:
    """The improving incumbents of a trace, grouped by the source that found them.

    A point counts when its incumbent is finite and below every earlier one (the first finite
    incumbent counts).

    Parameters
    ----------
    trace
        A list of :class:`~nsmlib.result.TracePoint` or a result with a ``trace``.

    Returns
    -------
    dict
        ``{source: {"x": seconds, "y": incumbents}}``, sources in order of first appearance.
    """
    out: dict[str, dict[str, list[float]]] = {}
    best = np.inf
    for pt in trace_points(trace):
        inc = float(pt.incumbent)
        if np.isfinite(inc) and inc < best:
            best = inc
            d = out.setdefault(str(pt.source), {"x": [], "y": []})
            d["x"].append(float(pt.seconds))
            d["y"].append(inc)
    return out


def gap_series(trace: Any, until: float | None = None) -> dict[str, list[float]]:
    """The relative gap of the best incumbent and the best bound after each trace point.

    Returns
    -------
    dict
        ``x`` (seconds) and ``y`` (gap as a fraction), only where both are finite; extended
        to ``until`` when given.
    """
    xs, ys = [], []
    inc, bnd = np.inf, -np.inf
    for pt in trace_points(trace):
        inc = min(inc, float(pt.incumbent))
        bnd = max(bnd, float(pt.bound))
        gap = relative_gap(inc, bnd)
        if np.isfinite(gap):
            xs.append(float(pt.seconds))
            ys.append(float(gap))
    if until is not None and xs and until > xs[-1]:
        xs.append(float(until))
        ys.append(ys[-1])
    return {"x": xs, "y": ys}


def _floor(ys: Sequence[float], log_y: bool) -> list[float]:
    return [max(v, LOG_FLOOR) for v in ys] if log_y else list(ys)


def _marker(source: str, size: int = 10) -> dict[str, Any]:
    color, symbol = SOURCE_STYLE.get(source, ("#333333", "circle-open"))
    return {"color": color, "symbol": symbol, "size": size, "line": {"color": "white", "width": 1}}


def source_markers(
    trace: Any, *, log_y: bool = False, run: str | None = None, showlegend: bool = True
) -> list[go.Scatter]:
    """One marker trace per source of the improving incumbents of ``trace``."""
    out = []
    for source, d in incumbents_by_source(trace).items():
        label = f"{run}: {source}" if run else source
        out.append(
            go.Scatter(
                x=d["x"],
                y=_floor(d["y"], log_y),
                mode="markers",
                name=marker_name(source),
                legendgroup=f"source-{source}",
                showlegend=showlegend,
                marker=_marker(source),
                customdata=d["y"],
                hovertemplate=f"{label} · %{{x:.2f}} s: %{{customdata:.6g}}<extra></extra>",
            )
        )
    return out


def race(
    runs: Mapping[str, Any],
    *,
    until: float | None = None,
    log_y: bool = False,
    title: str | None = "Incumbent (solid) and bound (dashed) over time",
    width: int | None = None,
    height: int | None = 380,
) -> go.Figure:
    """Several solves of one problem on one time axis.

    Parameters
    ----------
    runs
        ``{label: trace or result}``.
    until
        Extend every curve to this time (e.g. the common time limit).
    log_y
        Logarithmic objective axis (values below :data:`LOG_FLOOR` drawn at it).
    title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        Per run: ``"<label> · incumbent"`` and ``"<label> · bound"`` step lines; then one
        marker trace per source (:func:`marker_name`) across all runs.
    """
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        **time_axes(log_y=log_y),
    )
    seen: set[str] = set()
    markers = []
    for i, (label, trace) in enumerate(runs.items()):
        color = RUN_COLORS[i % len(RUN_COLORS)]
        d = gap_trace_data(trace, until=until)
        for key, dash in (("incumbent", "solid"), ("bound", "dash")):
            fig.add_trace(
                go.Scatter(
                    x=d[f"{key}_x"],
                    y=_floor(d[f"{key}_y"], log_y),
                    name=f"{label} · {key}",
                    mode="lines",
                    line={"color": color, "dash": dash, "shape": "hv", "width": 2},
                    hovertemplate=f"{label} {key} · %{{x:.2f}} s: %{{y:.6g}}<extra></extra>",
                )
            )
        for tr in source_markers(trace, log_y=log_y, run=label):
            tr.showlegend = tr.name not in seen
            seen.add(tr.name)
            markers.append(tr)
    fig.add_traces(markers)
    return fig


def gap_race(
    runs: Mapping[str, Any],
    *,
    until: float | None = None,
    title: str | None = "Relative gap over time",
    width: int | None = None,
    height: int | None = 320,
) -> go.Figure:
    """The relative gap of each run against seconds (log axis; a certified run drops to
    :data:`LOG_FLOOR`)."""
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        **time_axes("gap (f − bound) / |f|", log_y=True),
    )
    for i, (label, trace) in enumerate(runs.items()):
        d = gap_series(trace, until=until)
        fig.add_trace(
            go.Scatter(
                x=d["x"],
                y=_floor(d["y"], True),
                name=label,
                mode="lines",
                line={"color": RUN_COLORS[i % len(RUN_COLORS)], "shape": "hv", "width": 2},
                customdata=d["y"],
                hovertemplate=f"{label} · %{{x:.2f}} s: gap %{{customdata:.3%}}<extra></extra>",
            )
        )
    return fig


def _nested(values: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """``{group: {method: v}}`` from a nested mapping, or ``{"": values}`` from a flat one."""
    first = next(iter(values.values()), None)
    return dict(values) if isinstance(first, Mapping) else {"": values}


def ramp_errors(
    levels: Sequence[float] | np.ndarray,
    objectives: Mapping[str, Any],
    *,
    bound: Mapping[str, Any] | Sequence[float] | np.ndarray | None = None,
    log_y: bool = True,
    title: str | None = "Error ‖F(x) − t‖₁ per gray level",
    width: int | None = None,
    height: int | None = 400,
) -> go.Figure:
    """The error of every method on every target of a ramp, and the MILP's bound below them.

    Parameters
    ----------
    levels
        x values (the gray levels).
    objectives
        ``{method: one error per level}``, or ``{surrogate: {method: errors}}`` for one panel
        per surrogate.
    bound
        The MILP's dual bound per level (``{surrogate: bounds}`` when nested), drawn as a
        shaded floor no design can go below.
    """
    from plotly.subplots import make_subplots

    groups = _nested(objectives)
    bounds = dict(bound) if isinstance(bound, Mapping) else {"": bound}
    fig = make_subplots(rows=1, cols=len(groups), subplot_titles=[g for g in groups if g] or None)
    styled(
        fig,
        title=heading(title),
        width=width,
        height=height,
        margin={"l": 60, "r": 20, "t": 70, "b": 50},
    )
    lv = np.asarray(levels, dtype=float).tolist()
    for col, (group, methods) in enumerate(groups.items(), start=1):
        b = bounds.get(group, bounds.get("")) if bound is not None else None
        if b is not None:
            fig.add_trace(
                go.Scatter(
                    x=lv,
                    y=_floor(np.asarray(b, dtype=float).tolist(), log_y),
                    name="MILP bound (no design does better)",
                    legendgroup="bound",
                    showlegend=col == 1,
                    mode="lines",
                    line={"color": BOUND_COLOR, "width": 1},
                    fill="tozeroy",
                    fillcolor="rgba(44, 160, 44, 0.15)",
                ),
                row=1,
                col=col,
            )
        for i, (name, ys) in enumerate(methods.items()):
            fig.add_trace(
                go.Scatter(
                    x=lv,
                    y=_floor(np.asarray(ys, dtype=float).tolist(), log_y),
                    name=name,
                    legendgroup=name,
                    showlegend=col == 1,
                    mode="lines+markers",
                    line={"color": RUN_COLORS[i % len(RUN_COLORS)], "width": 2},
                ),
                row=1,
                col=col,
            )
        fig.update_xaxes(title_text="gray level g (t = g everywhere)", row=1, col=col)
        fig.update_yaxes(type="log" if log_y else None, row=1, col=col)
    fig.update_yaxes(title_text=OBJECTIVE_TITLE, row=1, col=1)
    return fig


def _bars(
    values: Mapping[str, Any], title: str | None, axis: str, fmt: str, log_y: bool, height: int
) -> go.Figure:
    """Grouped bars: x = group (surrogate), one bar (colour) per method."""
    groups = _nested(values)
    methods = list(dict.fromkeys(m for g in groups.values() for m in g))
    fig = new_figure(
        title=heading(title),
        height=height,
        yaxis_title=axis,
        yaxis_type="log" if log_y else None,
        barmode="group",
        showlegend=len(methods) > 1,
        legend=LEGEND_TOP,
    )
    for i, m in enumerate(methods):
        xs = [g for g in groups if m in groups[g]]
        ys = [float(groups[g][m]) for g in xs]
        fig.add_trace(
            go.Bar(
                x=[g or m for g in xs],
                y=ys,
                name=m,
                marker={"color": RUN_COLORS[i % len(RUN_COLORS)]},
                text=[format(v, fmt) for v in ys],
                textposition="outside",
                cliponaxis=False,
            )
        )
    return fig


def _totals(values: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    return {
        g: {m: float(np.sum(np.asarray(v, dtype=float))) for m, v in ms.items()}
        for g, ms in _nested(values).items()
    }


def error_sums(
    objectives: Mapping[str, Any],
    *,
    title: str | None = "Error summed over the ramp: Σ_t ‖F(x_t) − t‖₁",
    log_y: bool = True,
    height: int = 380,
) -> go.Figure:
    """The sum of each method's errors over the targets (the paper's Fig. 2).

    ``objectives`` is ``{method: errors}`` or ``{surrogate: {method: errors}}`` (bars grouped
    by surrogate).
    """
    return _bars(_totals(objectives), title, "summed L1 error", ".4g", log_y, height)


def method_times(
    seconds: Mapping[str, Any],
    *,
    title: str | None = "Seconds per method (all targets)",
    log_y: bool = True,
    height: int = 360,
) -> go.Figure:
    """Each method's total wall seconds (a sequence is summed; nested as :func:`error_sums`)."""
    return _bars(_totals(seconds), title, "seconds", ".3g", log_y, height)


def gapwatch_dashboard(
    widget: bool = False,
    sources: Sequence[str] = ("milp", "adjoint", "bab", "gradient", "polish"),
    runs: int = 0,
    **kw: Any,
) -> go.Figure:
    """:func:`~nsmlib.plots.results.inversion_dashboard` with one empty marker trace per
    source (named :func:`marker_name`) in its gap panel, for an app to fill in place.

    With ``runs`` > 0 also ``runs`` empty pairs of thin step lines, ``run k incumbent``
    (solid) and ``run k bound`` (dashed) for ``k = 1 .. runs`` (:func:`run_trace_name`),
    coloured by :data:`RUN_OVERLAY_COLORS`, placed before the live ``incumbent`` so that the
    live curves draw on top of them; they stay out of the legend (an empty trace draws nothing).
    """
    fig = rp.inversion_dashboard(None, widget=widget, **kw)
    xa, ya, _ = rp.DASHBOARD_PANELS["gap"]
    if runs > 0:
        _add_run_slots(fig, int(runs), "x" + xa[5:], "y" + ya[5:])
    for source in sources:
        fig.add_trace(
            go.Scatter(
                x=[],
                y=[],
                mode="markers",
                name=marker_name(source),
                marker=_marker(source),
                xaxis="x" + xa[5:],
                yaxis="y" + ya[5:],
                legend="legend2",
                hovertemplate=f"{source} · %{{x:.2f}} s: %{{y:.6g}}<extra></extra>",
            )
        )
    # the gap legend holds up to seven entries: a column inside the panel, not over its title
    xd, yd = fig.layout[xa].domain, fig.layout[ya].domain
    fig.layout.legend2.update(
        orientation="v", x=xd[1], xanchor="right", y=yd[1], yanchor="top",
        bgcolor="rgba(255,255,255,0.75)",
    )  # fmt: skip
    return fig


def _add_run_slots(fig: go.Figure, runs: int, xaxis: str, yaxis: str) -> None:
    """``runs`` empty pairs of earlier-run curves, moved before the live incumbent."""
    for k in range(1, runs + 1):
        color = RUN_OVERLAY_COLORS[(k - 1) % len(RUN_OVERLAY_COLORS)]
        for key, dash in (("incumbent", "solid"), ("bound", "dash")):
            fig.add_trace(
                go.Scatter(
                    x=[],
                    y=[],
                    name=run_trace_name(k, key),
                    mode="lines",
                    line={"color": color, "dash": dash, "shape": "hv", "width": 1.5},
                    opacity=0.85,
                    legendgroup=f"run-{k}",
                    showlegend=False,
                    xaxis=xaxis,
                    yaxis=yaxis,
                    hovertemplate=f"run {k} {key} · %{{x:.2f}} s: %{{y:.6g}}<extra></extra>",
                )
            )
    data = list(fig.data)
    at = [tr.name for tr in data].index(rp.INCUMBENT)
    n = 2 * runs
    fig.data = data[:at] + data[-n:] + data[at:-n]
