"""Plotly figures of spectral separation: the gray ramp, colour differences and the solves.

* :func:`gray_ramp_figure`: the levels of a gray ramp in their display colours, the targets
  to invert ringed;
* :func:`delta_e_bars`: CIEDE2000 of the reproductions against their targets, grouped by
  illuminant, one panel per surrogate;
* :func:`inversion_table`: one row per inversion (status, objective, dual bound, gap, seconds,
  binaries).

Every builder returns a :class:`plotly.graph_objects.Figure`.

Examples
--------
>>> from nsmlib.physics import halftone
>>> from nsmlib.plots import separation as sep
>>> sep.gray_ramp_figure(halftone.gray_ramp(), [0, 10, 20]).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import InputError
from nsmlib.plots._style import (
    as_matrix,
    colour_at,
    heading,
    labels_for,
    new_figure,
    number_text,
    status_text,
    styled,
    table_figure,
)
from nsmlib.plots.colours import SPECTRUM_BACKGROUND, display_colours

__all__ = ["ILLUMINANT_COLORS", "delta_e_bars", "gray_ramp_figure", "inversion_table"]

ILLUMINANT_COLORS: dict[str, str] = {
    "D65": "#1f77b4",
    "D50": "#17becf",
    "A": "#ff7f0e",
    "F2": "#9467bd",
    "F11": "#2ca02c",
}
"""Bar colours of the illuminants in :func:`delta_e_bars`."""


def gray_ramp_figure(
    ramp: Any,
    selected: Sequence[int] | None = None,
    *,
    colors: Any = None,
    illuminant: str = "D65",
    title: str | None = "The gray ramp",
    width: int | None = None,
    height: int | None = 340,
) -> go.Figure:
    """The levels of a gray ramp, each marker in its display colour; selected targets ringed.

    Parameters
    ----------
    ramp
        ``(n, K)`` flat spectra (:func:`nsmlib.physics.halftone.gray_ramp`); the level of row
        ``j`` is its mean.
    selected
        Indices of the targets to invert (drawn larger, outlined, labelled).
    colors
        ``n`` display colours (default: sRGB of the spectra under ``illuminant``, ``K = 31``).
    illuminant, title, width, height
        See :func:`spectra_with_swatches`.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces ``ramp`` then ``selected`` (empty when none).
    """
    r = as_matrix(ramp, "ramp")
    levels = r.mean(axis=1)
    hexes = display_colours(r, colors, illuminant, "ramp levels")
    sel = [] if selected is None else [int(i) for i in selected]
    if any(not 0 <= i < r.shape[0] for i in sel):
        raise InputError(f"selected indices must lie in 0..{r.shape[0] - 1}")
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        xaxis_title="ramp index",
        yaxis_title="flat reflectance level",
        plot_bgcolor=SPECTRUM_BACKGROUND,
        showlegend=False,
    )
    idx = np.arange(r.shape[0])
    fig.add_scatter(
        x=idx,
        y=levels,
        mode="markers",
        name="ramp",
        marker={"size": 6, "color": hexes},
        hovertemplate="%{x}: %{y:.4f}<extra></extra>",
    )
    fig.add_scatter(
        x=sel,
        y=levels[sel],
        mode="markers+text",
        name="selected",
        text=[str(i) for i in sel],
        textposition="top left",
        marker={
            "size": 14,
            "color": [hexes[i] for i in sel],
            "line": {"color": "#d62728", "width": 2},
        },
        hovertemplate="target %{x}: %{y:.4f}<extra></extra>",
    )
    fig.update_xaxes(showgrid=False)
    return fig


def delta_e_bars(
    delta_e: Mapping[str, Mapping[str, Any]],
    labels: Sequence[str] | None = None,
    *,
    threshold: float | None = 1.0,
    title: str | None = "CIEDE2000 of the reproductions against their targets",
    width: int | None = None,
    height: int | None = None,
) -> go.Figure:
    """Colour differences per target, grouped by illuminant, one panel per surrogate.

    Parameters
    ----------
    delta_e
        Surrogate label -> illuminant name -> ``(n,)`` differences (one per target).
    labels
        ``n`` target labels.
    threshold
        A dashed reference line (1 is about a just-noticeable difference); ``None`` for none.
    title, width, height
        Layout (the height grows with the number of panels).

    Returns
    -------
    plotly.graph_objects.Figure
        Per panel, one bar trace per illuminant (legend shows the first panel's).
    """
    if not delta_e:
        raise InputError("delta_e_bars needs at least one surrogate")
    fig = make_subplots(
        rows=len(delta_e), cols=1, subplot_titles=list(delta_e), vertical_spacing=0.16
    )
    for r, (_name, per_illuminant) in enumerate(delta_e.items(), start=1):
        for i, (ill, values) in enumerate(per_illuminant.items()):
            v = np.asarray(values, dtype=np.float64).reshape(-1)
            cats = labels_for(labels, v.size, "target") if labels is not None else range(v.size)
            fig.add_bar(
                x=[str(c) for c in cats],
                y=v,
                name=ill,
                legendgroup=ill,
                showlegend=r == 1,
                marker_color=ILLUMINANT_COLORS.get(ill, colour_at(i)),
                hovertemplate=f"{ill}<br>%{{x}}: ΔE00 %{{y:.3f}}<extra></extra>",
                row=r,
                col=1,
            )
        if threshold is not None:
            fig.add_hline(y=threshold, line_dash="dash", line_color="gray", row=r, col=1)
        fig.update_yaxes(title_text="ΔE00", rangemode="tozero", row=r, col=1)
    styled(
        fig,
        title=heading(title),
        barmode="group",
        width=width,
        height=height if height is not None else 120 + 230 * len(delta_e),
    )
    return fig


def inversion_table(
    results: Mapping[str, Sequence[Any]],
    labels: Sequence[str] | None = None,
    *,
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """One row per inversion: status, objective, dual bound, gap, seconds, binaries.

    Parameters
    ----------
    results
        Surrogate label -> :class:`nsmlib.result.InversionResult` per target (anything with
        ``status``, ``objective``, ``bound``, ``gap``, ``seconds`` and ``binaries``).
    labels
        Target labels (the same for every surrogate; default ``0..n-1``).
    title, width
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Table``; certified rows are shaded green, the others amber.
    """
    cols: dict[str, list[str]] = {
        k: [] for k in ("surrogate", "target", "status", "objective", "bound", "gap", "seconds")
    }
    cols["binaries"] = []
    shade = []
    for name, res in results.items():
        tags = labels_for(labels, len(res), "target") if labels is not None else range(len(res))
        for tag, r in zip(tags, res, strict=True):
            cols["surrogate"].append(str(name))
            cols["target"].append(str(tag))
            cols["status"].append(status_text(r.status))
            cols["objective"].append(number_text(r.objective, ".6g"))
            cols["bound"].append(number_text(r.bound, ".6g"))
            cols["gap"].append("-" if not np.isfinite(r.gap) else f"{100 * r.gap:.3g} %")
            cols["seconds"].append(number_text(r.seconds, ".2f"))
            cols["binaries"].append(str(r.binaries))
            shade.append("#e3f4e1" if r.status == "optimal" else "#fff1d6")
    return table_figure(
        cols,
        fill=[shade],
        title=title,
        width=width,
        height=110 + 27 * len(shade),
        top=40 if title else 10,
    )
