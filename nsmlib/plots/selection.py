r"""Plotly figures for material selection: the MILP against brute force and a genetic algorithm.

* :func:`time_vs_objective`: the best objective each search has reached, against the number of
  continuous inversions and against wall seconds, with the MILP's incumbent and dual bound
  (a figure in the spirit of the paper's Fig. 4);
* :func:`pair_objectives`: the objective :math:`f(\{a, b\})` of every evaluated pair of inputs
  as a heat map, the best pair and the ground truth marked;
* :func:`image_comparison`: sRGB images side by side (an original and its reproduction), with an
  optional colour-difference map.

Every builder returns a :class:`plotly.graph_objects.Figure`.

Examples
--------
>>> from nsmlib import random_mlp
>>> from nsmlib.baselines import brute_force_selection
>>> from nsmlib.plots import selection as sel
>>> net = random_mlp([5, 8, 8, 4], seed=0)
>>> t = net.forward([[0.2, 0, 0.7, 0, 0]])
>>> bf = brute_force_selection(net, t, 0.0, 1.0, 2, heuristic="grid", progress=False)
>>> sel.pair_objectives(bf).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import (
    BOUND_COLOR,
    INCUMBENT_COLOR,
    TEMPLATE,
    colour_at,
    heading,
    styled,
)
from nsmlib.plots.gap import gap_trace_data

__all__ = ["image_comparison", "pair_objectives", "time_vs_objective"]

SEARCH_COLORS = ("#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#17becf")
_MARGIN = {"l": 60, "r": 20, "t": 60, "b": 50}


def _trace_steps(trace: Sequence[tuple[int, float, float]]) -> tuple[np.ndarray, ...]:
    """``(evaluations, seconds, best)`` columns, rows with an infinite best dropped."""
    if not trace:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    a = np.asarray(trace, dtype=np.float64).reshape(-1, 3)
    ok = np.isfinite(a[:, 2])
    return a[ok, 0], a[ok, 1], a[ok, 2]


def time_vs_objective(
    searches: Mapping[str, Any],
    milp: Any | None = None,
    names: Sequence[str] | None = None,
    reference: float | None = None,
    reference_label: str = "ground-truth pair",
    title: str | None = "Selection: best objective reached",
    log_x: bool = True,
    log_y: bool = False,
    height: int | None = 430,
    width: int | None = None,
) -> go.Figure:
    r"""Best objective so far of each search, against inversions run and against seconds.

    Left panel: against the number of continuous inversions (subset evaluations); right panel:
    against wall seconds, where the MILP (one solve, no subset evaluations) adds its incumbent
    and its dual bound, and its final design is a star whose error bar reaches down to the bound
    (the certificate: no selection does better than the bound).

    Parameters
    ----------
    searches
        ``{label: SelectionResult}`` (:mod:`nsmlib.baselines.selection`): each needs ``trace``
        (``(evaluations, seconds, best)`` rows), ``objective``, ``seconds``, ``evaluations`` and
        ``subset``.
    milp
        An :class:`~nsmlib.InversionResult` of ``invert(..., select=D)`` (``trace``,
        ``objective``, ``bound``, ``seconds``, ``selected``), or ``None``.
    names
        Input names, for the hover text of the final points.
    reference
        Draw a horizontal line at this objective (e.g. the ground-truth subset's).
    reference_label
        Its legend entry.
    title
        Figure title.
    log_x
        Logarithmic evaluation and time axes.
    log_y
        Logarithmic objective axis (a bound of 0 is then not drawn).
    height, width
        Layout sizes.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    fig = make_subplots(
        rows=1,
        cols=2,
        subplot_titles=("against continuous inversions", "against wall seconds"),
        horizontal_spacing=0.1,
    )
    for k, (name, res) in enumerate(searches.items()):
        _add_search(fig, name, res, SEARCH_COLORS[k % len(SEARCH_COLORS)], names)
    if milp is not None:
        _add_milp(fig, milp, names)
    if reference is not None and np.isfinite(reference):
        _add_reference(fig, reference, reference_label)
    axis = "log" if log_x else "linear"
    fig.update_xaxes(type=axis, title_text="continuous inversions", row=1, col=1)
    fig.update_xaxes(type=axis, title_text="seconds", row=1, col=2)
    fig.update_yaxes(
        type="log" if log_y else "linear", title_text="best objective Σ‖F(x)−t‖₁", row=1, col=1
    )
    fig.update_yaxes(type="log" if log_y else "linear", row=1, col=2)
    styled(fig, margin=_MARGIN, title=heading(title), height=height, width=width)
    return fig


def _subset_label(subset: Sequence[int] | None, names: Sequence[str] | None) -> str:
    """The inputs of ``subset`` by name (by index without ``names``); ``-`` for none."""
    if subset is None:
        return "-"
    return ", ".join(names[i] if names else str(i) for i in subset)


def _add_search(
    fig: go.Figure, name: str, res: Any, color: str, names: Sequence[str] | None
) -> None:
    """One search of :func:`time_vs_objective` in both panels: its best objective as steps,
    and its final point as a diamond."""
    ev, sec, best = _trace_steps(res.trace)
    hover = f"{name}: {{{_subset_label(res.subset, names)}}}<br>objective {res.objective:.5g}"
    for col, xs, final in ((1, ev, res.evaluations), (2, sec, res.seconds)):
        fig.add_trace(
            go.Scatter(
                x=xs,
                y=best,
                mode="lines",
                line={"color": color, "shape": "hv", "width": 2.5},
                name=name,
                legendgroup=name,
                showlegend=col == 1,
                hovertemplate=f"{name}: %{{x:.4g}} -> best %{{y:.6g}}<extra></extra>",
            ),
            row=1,
            col=col,
        )
        fig.add_trace(
            go.Scatter(
                x=[max(final, 1e-3)],
                y=[res.objective],
                mode="markers",
                marker={"color": color, "size": 11, "symbol": "diamond"},
                name=f"{name} (final)",
                legendgroup=name,
                showlegend=False,
                hovertemplate=hover + "<extra></extra>",
            ),
            row=1,
            col=col,
        )


def _add_milp(fig: go.Figure, milp: Any, names: Sequence[str] | None) -> None:
    """The MILP in the right panel: its incumbent and dual bound as steps, and its final design
    as a star whose error bar reaches down to the bound."""
    steps = gap_trace_data(milp.trace, until=float(milp.seconds))
    fig.add_trace(
        go.Scatter(
            x=steps["incumbent_x"],
            y=steps["incumbent_y"],
            mode="lines",
            line={"color": INCUMBENT_COLOR, "shape": "hv", "width": 2.5},
            name="MILP incumbent",
            hovertemplate="MILP %{x:.2f} s: incumbent %{y:.6g}<extra></extra>",
        ),
        row=1,
        col=2,
    )
    fig.add_trace(
        go.Scatter(
            x=steps["bound_x"],
            y=steps["bound_y"],
            mode="lines",
            line={"color": BOUND_COLOR, "shape": "hv", "width": 2.5, "dash": "dot"},
            name="MILP dual bound",
            hovertemplate="MILP %{x:.2f} s: bound %{y:.6g}<extra></extra>",
        ),
        row=1,
        col=2,
    )
    if not np.isfinite(milp.objective):
        return
    below = milp.objective - milp.bound if np.isfinite(milp.bound) else 0.0
    fig.add_trace(
        go.Scatter(
            x=[milp.seconds],
            y=[milp.objective],
            mode="markers",
            marker={"color": INCUMBENT_COLOR, "size": 15, "symbol": "star"},
            error_y={
                "type": "data",
                "symmetric": False,
                "array": [0.0],
                "arrayminus": [max(below, 0.0)],
                "color": BOUND_COLOR,
                "thickness": 2,
            },
            name=f"MILP ({milp.status})",
            hovertemplate=(
                f"MILP {milp.status}: {{{_subset_label(milp.selected, names)}}}<br>objective "
                f"{milp.objective:.5g}, bound {milp.bound:.5g}<extra></extra>"
            ),
        ),
        row=1,
        col=2,
    )


def _add_reference(fig: go.Figure, reference: float, reference_label: str) -> None:
    """A dashed horizontal line at ``reference`` in both panels, with one legend entry."""
    for col in (1, 2):
        fig.add_trace(
            go.Scatter(
                x=[None],
                y=[None],
                mode="lines",
                line={"color": "#7f7f7f", "dash": "dash"},
                name=reference_label,
                showlegend=col == 1,
            ),
            row=1,
            col=col,
        )
        fig.add_hline(y=reference, line_dash="dash", line_color="#7f7f7f", row=1, col=col)


def pair_objectives(
    result: Any,
    names: Sequence[str] | None = None,
    truth: Sequence[int] | None = None,
    title: str | None = None,
    log: bool = True,
    height: int | None = 620,
    width: int | None = 700,
) -> go.Figure:
    r"""Heat map of :math:`f(\{a, b\})` over every evaluated pair of candidate inputs.

    Parameters
    ----------
    result
        A :class:`~nsmlib.baselines.selection.SelectionResult` of pairs (``evaluated``,
        ``candidates``, ``subset``).
    names
        Input names (default: indices).
    truth
        A pair to ring (e.g. the inks a painting was made with).
    title
        Figure title (default names the best pair).
    log
        Colour by :math:`\log_{10}` of the objective.
    height, width
        Layout sizes.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    pairs = [s for s in result.evaluated if len(s) == 2]
    if not pairs:
        raise InputError("the result holds no evaluated pair of inputs")
    cand = list(result.candidates) or sorted({i for s in pairs for i in s})
    pos = {c: k for k, c in enumerate(cand)}
    z = np.full((len(cand), len(cand)), np.nan)
    for (a, b), e in ((s, result.evaluated[s]) for s in pairs):
        z[pos[a], pos[b]] = z[pos[b], pos[a]] = e.objective
    labels = [names[c] if names else str(c) for c in cand]
    shown = np.log10(np.maximum(z, 1e-12)) if log else z
    hover = np.array(
        [
            [f"{labels[r]} + {labels[c]}: {z[r, c]:.5g}" for c in range(len(cand))]
            for r in range(len(cand))
        ]
    )
    fig = go.Figure(
        go.Heatmap(
            z=shown,
            x=labels,
            y=labels,
            text=hover,
            hoverinfo="text",
            colorscale="Viridis_r",
            colorbar={"title": {"text": "log₁₀ objective" if log else "objective"}},
        )
    )

    def mark(pair: Sequence[int], symbol: str, color: str, name: str) -> None:
        a, b = (labels[pos[i]] for i in sorted(pair))
        fig.add_trace(
            go.Scatter(
                x=[a, b],
                y=[b, a],
                mode="markers",
                marker={"symbol": symbol, "size": 14, "color": color, "line": {"width": 2}},
                name=name,
                hoverinfo="skip",
            )
        )

    mark(result.subset, "star", "gold", "best pair")
    if truth is not None and all(i in pos for i in truth):
        mark(truth, "circle-open", "#d62728", "ground truth")
    if title is None:
        best = ", ".join(labels[pos[i]] for i in result.subset)
        title = f"{result.method}: objective of every pair; best {{{best}}}"
    fig.update_layout(
        template=TEMPLATE,
        title={"text": title},
        height=height,
        width=width,
        margin={"l": 90, "r": 20, "t": 60, "b": 110},
        legend={"orientation": "h", "y": -0.12, "x": 0.0, "yanchor": "top"},
    )
    fig.update_yaxes(autorange="reversed")
    return fig


def _rgb8(image: Any, name: str) -> np.ndarray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 3:
        raise DimensionError(f"image {name!r} must be (h, w, 3) sRGB, got shape {a.shape}")
    return np.rint(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)


def image_comparison(
    images: Mapping[str, Any],
    delta_e: Any | None = None,
    delta_e_title: str = "CIEDE2000",
    markers: Any | None = None,
    title: str | None = None,
    height: int | None = 340,
    width: int | None = None,
) -> go.Figure:
    """sRGB images side by side, optionally followed by a colour-difference map.

    Parameters
    ----------
    images
        ``{title: (h, w, 3) sRGB in [0, 1]}``; images may differ in size (e.g. an original and
        a downsampled reproduction).
    delta_e
        ``(h, w)`` colour differences drawn as a heat map in the last panel.
    delta_e_title
        That panel's title.
    markers
        ``(m, 2)`` integer ``(row, column)`` positions ringed on the first image (e.g. the
        sampled targets).
    title
        Figure title.
    height, width
        Layout sizes.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    if not images:
        raise InputError("no image to show")
    rgb = {k: _rgb8(v, k) for k, v in images.items()}
    titles = list(rgb)
    if delta_e is not None:
        de = np.asarray(delta_e, dtype=np.float64)
        if de.ndim != 2:
            raise DimensionError(f"delta_e must be an (h, w) map, got shape {de.shape}")
        titles.append(delta_e_title)
    fig = make_subplots(rows=1, cols=len(titles), subplot_titles=titles, horizontal_spacing=0.04)
    for k, (name, img) in enumerate(rgb.items(), start=1):
        fig.add_trace(go.Image(z=img, name=name, hovertemplate=name + "<extra></extra>"), 1, k)
    if markers is not None:
        m = np.asarray(markers).reshape(-1, 2)
        fig.add_trace(
            go.Scatter(
                x=m[:, 1],
                y=m[:, 0],
                mode="markers+text",
                text=[str(i) for i in range(len(m))],
                textposition="top center",
                textfont={"color": "white"},
                marker={
                    "symbol": "circle-open",
                    "size": 12,
                    "color": [colour_at(i) for i in range(len(m))],
                    "line": {"width": 2.5},
                },
                name="targets",
                hovertemplate="target at row %{y}, column %{x}<extra></extra>",
            ),
            1,
            1,
        )
    if delta_e is not None:
        col = len(titles)
        fig.add_trace(
            go.Heatmap(
                z=de,
                colorscale="Magma",
                colorbar={"title": {"text": "ΔE₀₀"}, "len": 0.9},
                hovertemplate="row %{y}, column %{x}: ΔE₀₀ %{z:.3f}<extra></extra>",
            ),
            1,
            col,
        )
        fig.update_yaxes(autorange="reversed", scaleanchor=f"x{col}", row=1, col=col)
    fig.update_xaxes(showticklabels=False, showgrid=False, zeroline=False)
    fig.update_yaxes(showticklabels=False, showgrid=False, zeroline=False)
    fig.update_layout(showlegend=False)
    styled(fig, margin=_MARGIN, title=heading(title), height=height, width=width)
    return fig
