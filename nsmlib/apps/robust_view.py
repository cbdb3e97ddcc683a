"""The view parts of App 5 (:mod:`nsmlib.apps.robust`): the spectra panel and the HTML of the
selected design and of the counts."""

from __future__ import annotations

import html
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.apps.settings import fmt, fmt_gap
from nsmlib.plots._style import LEGEND_TOP, heading, new_figure

FIG_WIDTH, FIG_HEIGHT = 610, 500
TARGET, DESIGN, WORST = "target", "design F(x)", "worst case F(x′)"


def spectra_figure() -> go.FigureWidget:
    fig = new_figure(
        widget=True,
        title=heading("click a bubble to see its design"),
        width=FIG_WIDTH,
        height=FIG_HEIGHT,
        legend=dict(LEGEND_TOP, y=-0.25, yanchor="top", xanchor="left", x=0.0),
        margin={"l": 60, "r": 15, "t": 50, "b": 110},
    )
    fig.add_scatter(x=[], y=[], mode="lines", name=TARGET, line={"color": "black", "width": 2})
    fig.add_scatter(x=[], y=[], mode="lines", name=DESIGN, line={"color": "#1f77b4", "width": 2})
    fig.add_scatter(
        x=[], y=[], mode="lines", name=WORST, line={"color": "#d62728", "width": 2, "dash": "dash"}
    )
    return fig


def details_html(s: Any, row: dict, m: int, eps: float) -> str:
    """The selected candidate: its design and worst perturbation per input, and its numbers."""
    i = int(row["index"])
    x = np.asarray(row["design"], dtype=float)
    res = row.get("result")
    xw = None if res is None else np.asarray(res.worst_design, dtype=float)
    status = str(row.get("status", "waiting"))
    cells = []
    for k, name in enumerate(s.input_names):
        worst = "–" if xw is None else f"{xw[k]:.6g}"
        delta = "–" if xw is None else f"{xw[k] - x[k]:+.3g}"
        cells.append(
            f"<tr><td>{html.escape(str(name))}</td><td><b>{x[k]:.6g}</b></td>"
            f"<td>{worst}</td><td>{delta}</td><td>[{s.lower[k]:g}, {s.upper[k]:g}]</td></tr>"
        )
    if res is None:
        what = {
            "stopped": "stopped before its worst case",
            "error": html.escape(str(row.get("message", "the worst case failed"))),
        }.get(status, "waiting for its worst case")
        summary = f"nominal {fmt(row['objective'])} · {what}"
    else:
        growth = res.bound - res.nominal
        summary = (
            f"nominal {fmt(res.nominal)} · worst attained {fmt(res.objective)} · "
            f"certified bound {fmt(res.bound)} (growth ≤ {fmt(growth, '.4g')}) · "
            f"gap {fmt_gap(res.gap)} · {html.escape(status.replace('_', ' '))} · "
            f"{html.escape(res.method)} · {res.seconds:.2f} s"
        )
    return (
        f"<div class='nsm-selection' data-selected='{i}' data-status='{html.escape(status)}'>"
        f"<b>design {i}</b> (place {i + 1} of {m} by nominal error) · {summary}</div>"
        "<table style='border-collapse:collapse;margin-top:4px' cellpadding='3'>"
        "<tr><th>input</th><th>design x</th><th>worst x′</th><th>x′ − x</th><th>box</th></tr>"
        f"{''.join(cells)}</table>"
        f"<div style='color:#555;margin-top:4px;font-size:90%'>x′: the perturbation within "
        f"±{eps:g} of x whose error is largest (re-simulated through the network)</div>"
    )


def counts_html(rows: list[dict]) -> str:
    """Candidates, finished and certified worst cases, readable by a browser test."""
    m = len(rows)
    certified = sum(r.get("status") == "optimal" for r in rows)
    finished = sum("bound" in r or r.get("status") == "error" for r in rows)
    return (
        f"<span class='nsm-counts' data-candidates='{m}' data-certified='{certified}' "
        f"data-finished='{finished}'>{m} candidates · {finished} worst cases · "
        f"{certified} certified</span>"
    )
