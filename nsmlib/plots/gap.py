"""Plotly figures of a solve's progress: the incumbent and the dual bound against time.

* :func:`trace_columns` and :func:`gap_trace_data` read a solve trace (a list of
  :class:`~nsmlib.result.TracePoint`, their dicts or tuples, or a result with a ``trace``) into
  step series, :func:`gap_title` states the last gap;
* :func:`gap_trace` draws the two curves, :func:`gap_traces` gives their traces (the gap panel
  of :func:`nsmlib.plots.results.inversion_dashboard`).

Examples
--------
>>> from nsmlib.plots import gap
>>> gap.gap_trace([(0.0, 2.0, 0.0), (1.0, 1.0, 0.5), (2.0, 0.8, 0.8)]).show()  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.plots._style import (
    BOUND_COLOR,
    INCUMBENT_COLOR,
    LEGEND_TOP,
    new_figure,
    time_axes,
    trace_points,
)
from nsmlib.result import relative_gap

__all__ = [
    "BOUND",
    "INCUMBENT",
    "gap_title",
    "gap_trace",
    "gap_trace_data",
    "gap_traces",
    "trace_columns",
]

#: trace names, as the figures label them (the apps find traces by these)
INCUMBENT, BOUND = "incumbent", "bound"


def _point_fields(pt: Any) -> tuple[float, float, float]:
    if isinstance(pt, dict):
        s, inc, bnd = pt.get("seconds"), pt.get("incumbent"), pt.get("bound")
    elif hasattr(pt, "seconds"):
        s, inc, bnd = pt.seconds, pt.incumbent, pt.bound
    else:
        s, inc, bnd = pt[0], pt[1], pt[2]

    def num(v: Any) -> float:
        return float("nan") if v is None else float(v)

    return num(s), num(inc), num(bnd)


def trace_columns(trace: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(seconds, incumbent, bound)`` arrays from a trace; ``None`` entries become NaN.

    ``trace`` is a list of :class:`~nsmlib.result.TracePoint`, of their ``as_dict()``
    forms, of ``(seconds, incumbent, bound)`` tuples, or a result with a ``trace``.
    """
    rows = [_point_fields(pt) for pt in trace_points(trace)]
    if not rows:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    arr = np.asarray(rows, dtype=np.float64)
    return arr[:, 0], arr[:, 1], arr[:, 2]


def gap_trace_data(trace: Any, until: float | None = None) -> dict[str, list[float]]:
    """Finite incumbent and bound series of a trace, for step plots.

    Parameters
    ----------
    trace
        See :func:`trace_columns`.
    until
        Extend both series (their last value) to this time, e.g. the elapsed seconds of a
        solve still running.

    Returns
    -------
    dict
        ``incumbent_x``, ``incumbent_y``, ``bound_x``, ``bound_y``: lists without the
        infinite / missing values (no incumbent yet, no bound yet).
    """
    s, inc, bnd = trace_columns(trace)
    out: dict[str, list[float]] = {}
    for key, ys in (("incumbent", inc), ("bound", bnd)):
        ok = np.isfinite(s) & np.isfinite(ys)
        xs_k, ys_k = s[ok].tolist(), ys[ok].tolist()
        if until is not None and xs_k and np.isfinite(until) and until > xs_k[-1]:
            xs_k.append(float(until))
            ys_k.append(ys_k[-1])
        out[f"{key}_x"], out[f"{key}_y"] = xs_k, ys_k
    return out


def gap_title(data: dict[str, list[float]]) -> str:
    """``"Incumbent and bound (gap 12.34 %)"`` from :func:`gap_trace_data` output."""
    if not data["incumbent_y"] or not data["bound_y"]:
        return "Incumbent and bound"
    gap = relative_gap(data["incumbent_y"][-1], data["bound_y"][-1])
    return f"Incumbent and bound (gap {100 * gap:.2f} %)"


def gap_traces(data: dict[str, list[float]]) -> list[go.Scatter]:
    """The ``incumbent`` and ``bound`` step lines of :func:`gap_trace_data` output."""
    return [
        go.Scatter(
            x=data["incumbent_x"],
            y=data["incumbent_y"],
            name=INCUMBENT,
            mode="lines",
            line={"color": INCUMBENT_COLOR, "shape": "hv", "width": 2.5},
            hovertemplate="%{x:.2f} s: incumbent %{y:.6g}<extra></extra>",
        ),
        go.Scatter(
            x=data["bound_x"],
            y=data["bound_y"],
            name=BOUND,
            mode="lines",
            line={"color": BOUND_COLOR, "shape": "hv", "width": 2.5},
            hovertemplate="%{x:.2f} s: bound %{y:.6g}<extra></extra>",
        ),
    ]


def gap_trace(
    trace: Any,
    *,
    until: float | None = None,
    title: str | None = None,
    width: int | None = None,
    height: int | None = 360,
    log_y: bool = False,
    widget: bool = False,
) -> go.Figure:
    """Incumbent (best objective found) and dual bound against wall seconds.

    The gap between the two curves closes as the solver certifies; when they meet the design is
    proven optimal.  Infinite values (no incumbent yet, no bound yet) are skipped.

    Parameters
    ----------
    trace
        See :func:`trace_columns`.
    until
        Extend both curves to this time (see :func:`gap_trace_data`).
    title
        Figure title; by default states the last gap.
    width, height
        Layout sizes.
    log_y
        Logarithmic objective axis.
    widget
        Return a :class:`~plotly.graph_objects.FigureWidget`.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces, in order: ``incumbent``, ``bound``.
    """
    data = gap_trace_data(trace, until=until)
    fig = new_figure(
        widget=widget,
        title={"text": title if title is not None else gap_title(data)},
        width=width,
        height=height,
        legend=LEGEND_TOP,
        **time_axes(log_y=log_y),
    )
    fig.add_traces(gap_traces(data))
    return fig
