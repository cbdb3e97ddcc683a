r"""Plotly figures of spectra: reflectances in their own colours, curves compared, nanospheres.

* :func:`spectra_with_swatches`: reflectances, each line in its own sRGB colour, with its
  swatch;
* :func:`overlay_spectra`: several kinds of curve per design (simulator vs surrogate, target vs
  reproduction, cross-section curves);
* :func:`nanosphere_cross_sections`: the concentric layers of a few designs of the
  nano-photonics design space, optionally above their scattering spectra.

Swatches and colour conversion are in :mod:`nsmlib.plots.colours`, surrogate training in
:mod:`nsmlib.plots.training`, spectral separation in :mod:`nsmlib.plots.separation`.
Reflectance spectra at the 31 wavelengths 400..700 nm are drawn in their display colours
(:func:`nsmlib.plots.colours.display_colours`) when no colours are given.  Every builder
returns a :class:`plotly.graph_objects.Figure`.

Examples
--------
>>> from nsmlib import physics
>>> from nsmlib.plots import spectra as sp
>>> sim = physics.get("halftone-cmyk")
>>> x = sim.sample(6, seed=0)
>>> sp.spectra_with_swatches(sim.output_axis, sim.simulate(x)).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import as_matrix, colour_at, heading, labels_for, new_figure, styled
from nsmlib.plots.colours import SPECTRUM_BACKGROUND, SWATCH_LINE, as_hex, display_colours

__all__ = [
    "MATERIAL_COLORS",
    "nanosphere_cross_sections",
    "overlay_spectra",
    "spectra_with_swatches",
]

MATERIAL_COLORS: dict[str, str] = {
    "SiO2": "#cfe0ee",
    "TiO2": "#e8a33d",
    "host": "#f3f8fc",
}
"""Fill colours of the nanosphere's materials (silica, titania) and of the host (water)."""

_SHORT = 12
"""Longer swatch labels are replaced by ``#i`` under the swatch (the legend keeps them)."""
_DASHES = ("solid", "dash", "dot", "dashdot", "longdash")


def spectra_with_swatches(
    axis: Sequence[float] | np.ndarray,
    spectra: Any,
    names: Sequence[str] | None = None,
    *,
    colors: Any = None,
    illuminant: str = "D65",
    axis_name: str = "wavelength (nm)",
    value_name: str = "reflectance",
    title: str | None = None,
    width: int | None = None,
    height: int | None = 460,
) -> go.Figure:
    """Reflectance spectra, each drawn in its own display colour, above a row of its swatches.

    Parameters
    ----------
    axis
        ``(K,)`` wavelengths.
    spectra
        ``(m, K)`` reflectances (or one ``(K,)``).
    names
        ``m`` legend and swatch labels (``design 0``, ... by default); a label longer than 12
        characters is shown as ``#i`` under its swatch and as ``#i label`` in the legend.
    colors
        ``m`` display colours; by default the sRGB of each spectrum under ``illuminant``
        (needs ``K = 31``, 400..700 nm).
    illuminant
        Illuminant of the default colours (see :data:`nsmlib.physics.colorimetry.ILLUMINANTS`).
    axis_name, value_name, title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        ``m`` line traces (row 1), then one trace ``swatches`` (row 2).
    """
    y = as_matrix(spectra, "spectra")
    xs = np.asarray(axis, dtype=np.float64).reshape(-1)
    if xs.size != y.shape[1]:
        raise DimensionError(f"axis has {xs.size} points, the spectra {y.shape[1]}")
    labels = labels_for(names, y.shape[0], "design")
    hexes = display_colours(y, colors, illuminant, "spectra")
    ticks = [lab if len(lab) <= _SHORT else f"#{i}" for i, lab in enumerate(labels)]
    legend = [lab if t == lab else f"{t} {lab}" for t, lab in zip(ticks, labels, strict=True)]
    fig = make_subplots(rows=2, cols=1, row_heights=[0.8, 0.2], vertical_spacing=0.1)
    for row, label, h in zip(y, legend, hexes, strict=True):
        fig.add_scatter(
            x=xs,
            y=row,
            mode="lines",
            name=label,
            legendgroup=label,
            line={"color": h, "width": 3},
            hovertemplate=f"{label}<br>%{{x:.0f}}: %{{y:.4f}}<extra>{h}</extra>",
            row=1,
            col=1,
        )
    fig.add_scatter(
        x=list(range(len(labels))),
        y=[0] * len(labels),
        mode="markers",
        name="swatches",
        showlegend=False,
        hovertext=[f"{lab}: {h}" for lab, h in zip(labels, hexes, strict=True)],
        hoverinfo="text",
        marker={"symbol": "square", "size": 30, "color": hexes, "line": {"color": SWATCH_LINE}},
        row=2,
        col=1,
    )
    styled(fig, title=heading(title), width=width, height=height, legend={"font": {"size": 10}})
    fig.update_xaxes(title_text=axis_name, row=1, col=1)
    fig.update_yaxes(title_text=value_name, row=1, col=1)
    fig.update_xaxes(
        tickmode="array",
        tickvals=list(range(len(labels))),
        ticktext=ticks,
        showgrid=False,
        range=[-0.6, len(labels) - 0.4],
        row=2,
        col=1,
    )
    fig.update_yaxes(visible=False, row=2, col=1)
    fig.layout.xaxis.update(showgrid=False)
    fig.layout.plot_bgcolor = SPECTRUM_BACKGROUND
    return fig


def overlay_spectra(
    axis: Sequence[float] | np.ndarray,
    curves: Mapping[str, Any],
    names: Sequence[str] | None = None,
    *,
    colors: Any = None,
    axis_name: str = "wavelength (nm)",
    value_name: str = "reflectance",
    title: str | None = None,
    width: int | None = None,
    height: int | None = 420,
) -> go.Figure:
    """Several kinds of curve per design, one colour per design, one dash style per kind.

    Use it for the simulator against the surrogate on held-out designs
    (``{"simulator": Y, "surrogate": F(X)}``), a target against its reproduction, or the
    scattering cross-section curves of a few nanospheres (one kind).

    Parameters
    ----------
    axis
        ``(K,)`` output axis.
    curves
        Kind -> ``(m, K)`` curves (the same ``m`` for every kind); kinds get the dash styles
        solid, dash, dot, ... in order.
    names
        ``m`` design labels.
    colors
        ``m`` colours (default: the qualitative Plotly cycle).
    axis_name, value_name, title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        ``m x len(curves)`` line traces, kind-major (all designs of the first kind first).
    """
    if not curves:
        raise InputError("overlay_spectra needs at least one kind of curve")
    if len(curves) > len(_DASHES):
        raise InputError(f"at most {len(_DASHES)} kinds of curve, got {len(curves)}")
    xs = np.asarray(axis, dtype=np.float64).reshape(-1)
    data = {str(k): as_matrix(v, k) for k, v in curves.items()}
    shapes = {v.shape for v in data.values()}
    if len(shapes) != 1:
        raise DimensionError(f"every kind needs the same (m, K), got {sorted(shapes)}")
    ((m, k),) = shapes
    if xs.size != k:
        raise DimensionError(f"axis has {xs.size} points, the curves {k}")
    labels = labels_for(names, m, "design")
    hexes = [colour_at(i) for i in range(m)] if colors is None else as_hex(colors)
    if len(hexes) != m:
        raise InputError(f"{len(hexes)} colours for {m} designs")
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        xaxis_title=axis_name,
        yaxis_title=value_name,
        legend={"font": {"size": 10}},
    )
    for (kind, y), dash in zip(data.items(), _DASHES, strict=False):
        for row, label, h in zip(y, labels, hexes, strict=True):
            fig.add_scatter(
                x=xs,
                y=row,
                mode="lines",
                name=f"{label} · {kind}",
                legendgroup=label,
                line={"color": h, "dash": dash, "width": 2.5 if dash == "solid" else 2},
                hovertemplate=f"{label} · {kind}<br>%{{x:.0f}}: %{{y:.4g}}<extra></extra>",
            )
    return fig


# --------------------------------------------------------------------------------------------
# the nanosphere
# --------------------------------------------------------------------------------------------


def nanosphere_cross_sections(
    designs: Any,
    materials: Sequence[str] = ("SiO2", "TiO2", "SiO2", "TiO2"),
    *,
    spectra: Any = None,
    axis: Sequence[float] | np.ndarray | None = None,
    names: Sequence[str] | None = None,
    max_radius: float | None = None,
    value_name: str = "scattering cross-section (1e5 nm²)",
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """Cross-sections through the centre of multilayer spheres: concentric layers to scale.

    Layer ``j`` of a design is the ring between radii :math:`r_{j-1}` and
    :math:`r_j = \\sum_{i \\le j} t_i` (core first); zero-thickness layers vanish.  All panels
    share one scale, so the particles' sizes compare.

    Parameters
    ----------
    designs
        ``(m, L)`` layer thicknesses in nm, core first (or one ``(L,)``).
    materials
        ``L`` material names; colours from :data:`MATERIAL_COLORS` (others get the Plotly
        cycle).
    spectra, axis
        Optionally ``(m, K)`` spectra of the designs and their ``(K,)`` axis, drawn as curves
        in a panel below, one colour per design (matching the panel titles' markers).
    names
        ``m`` panel titles (default: the thicknesses).
    max_radius
        Half-width of every panel in nm (default: the largest particle's radius, plus 5 %).
    value_name, title, width
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One legend trace per material (empty scatter), then the ``m`` spectra when given; the
        layers are layout shapes (``len(fig.layout.shapes)`` = nonzero layers in all designs).
    """
    t = as_matrix(designs, "designs")
    m, n_layers = t.shape
    if len(materials) != n_layers:
        raise InputError(f"{len(materials)} materials for {n_layers} layers")
    if np.any(t < 0.0) or not np.all(np.isfinite(t)):
        raise InputError("layer thicknesses must be finite and nonnegative")
    labels = (
        labels_for(names, m, "design")
        if names is not None
        else ["(" + ", ".join(f"{v:.0f}" for v in row) + ") nm" for row in t]
    )
    radii = np.cumsum(t, axis=1)
    half = float(max_radius) if max_radius else 1.05 * max(float(radii[:, -1].max()), 1.0)
    palette = {**MATERIAL_COLORS}
    for i, mat in enumerate(dict.fromkeys(materials)):
        palette.setdefault(mat, colour_at(i))
    with_spectra = spectra is not None
    specs = [[{} for _ in range(m)]]
    if with_spectra:
        specs.append([{"colspan": m}] + [None] * (m - 1))
    fig = make_subplots(
        rows=2 if with_spectra else 1,
        cols=m,
        specs=specs,
        row_heights=[0.45, 0.55] if with_spectra else None,
        subplot_titles=labels,
        vertical_spacing=0.12,
        horizontal_spacing=0.02,
    )
    for mat in dict.fromkeys(materials):
        fig.add_scatter(
            x=[None],
            y=[None],
            mode="markers",
            name=mat,
            marker={"symbol": "circle", "size": 12, "color": palette[mat]},
            row=1,
            col=1,
        )
    for c in range(m):
        _add_cross_section(fig, c, t[c], radii[c], half, palette, materials)
    if with_spectra:
        _add_spectra_panel(fig, spectra, axis, labels, value_name)
    styled(
        fig,
        title=heading(title),
        width=width,
        height=560 if with_spectra else 300,
        legend={"font": {"size": 10}},
    )
    return fig


def _add_cross_section(
    fig: go.Figure,
    c: int,
    thickness: np.ndarray,
    radii: np.ndarray,
    half: float,
    palette: dict[str, str],
    materials: Sequence[str],
) -> None:
    """Panel ``c + 1`` of the top row: the host square, then one disc per nonzero layer,
    outermost first, so inner layers lie on top; equal axes of half-width ``half``."""
    fig.add_shape(
        type="rect",
        x0=-half,
        y0=-half,
        x1=half,
        y1=half,
        line={"width": 0},
        fillcolor=palette["host"],
        layer="below",
        row=1,
        col=c + 1,
    )
    for j in range(len(thickness) - 1, -1, -1):  # outermost first, so inner layers lie on top
        if thickness[j] <= 0.0:
            continue
        r = float(radii[j])
        fig.add_shape(
            type="circle",
            x0=-r,
            y0=-r,
            x1=r,
            y1=r,
            fillcolor=palette[materials[j]],
            line={"color": "rgba(40, 40, 40, 0.7)", "width": 1},
            row=1,
            col=c + 1,
        )
    axis_id = "" if c == 0 else str(c + 1)
    fig.update_xaxes(range=[-half, half], visible=False, row=1, col=c + 1)
    fig.update_yaxes(
        range=[-half, half], visible=False, scaleanchor=f"x{axis_id}", row=1, col=c + 1
    )


def _add_spectra_panel(
    fig: go.Figure, spectra: Any, axis: Any, labels: list[str], value_name: str
) -> None:
    """The bottom panel: one spectrum per design in its colour, the panel titles coloured to
    match; :class:`DimensionError` unless there is one spectrum per design."""
    m = len(labels)
    y = as_matrix(spectra, "spectra")
    if y.shape[0] != m:
        raise DimensionError(f"{y.shape[0]} spectra for {m} designs")
    xs = np.arange(y.shape[1], dtype=float) if axis is None else np.asarray(axis, float)
    for i, (row, label) in enumerate(zip(y, labels, strict=True)):
        fig.add_scatter(
            x=xs,
            y=row,
            mode="lines",
            name=label,
            line={"color": colour_at(i), "width": 2.5},
            row=2,
            col=1,
        )
    fig.update_xaxes(title_text="wavelength (nm)", row=2, col=1)
    fig.update_yaxes(title_text=value_name, row=2, col=1)
    for i, ann in enumerate(fig.layout.annotations[:m]):  # colour the titles like curves
        ann.font = {"color": colour_at(i), "size": 12}
