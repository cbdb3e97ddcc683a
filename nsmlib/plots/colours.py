"""Plotly figures of colours: swatches of inks, targets and their reproductions.

* :func:`as_hex` turns colours (``"#rrggbb"`` strings or sRGB floats) into hex strings, and
  :func:`display_colours` gives reflectance spectra their display colours;
* :func:`swatch_grid` draws any list of colours, :func:`ink_swatches` an ink library and
  :func:`swatch_matrix` rows of swatches (e.g. a target and its reproductions under several
  illuminants).

Colours are ``"#rrggbb"`` strings or sRGB floats in ``[0, 1]`` (``(m, 3)``); reflectance
spectra at the 31 wavelengths 400..700 nm are turned into display colours with
:func:`nsmlib.physics.colorimetry.spectra_to_hex`.  Every builder returns a
:class:`plotly.graph_objects.Figure`.

Examples
--------
>>> from nsmlib import physics
>>> from nsmlib.plots import colours as sw
>>> sim = physics.get("halftone-cmyk")
>>> sw.ink_swatches(sim.extras["inks"]).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import heading, labels_for, new_figure

__all__ = [
    "SPECTRUM_BACKGROUND",
    "SWATCH_LINE",
    "as_hex",
    "display_colours",
    "ink_swatches",
    "swatch_grid",
    "swatch_matrix",
]

SPECTRUM_BACKGROUND = "#d4d4d4"
"""Plot background behind spectra drawn in their own colour: a mid gray, so that both a
near-white paper and a near-black ink stay visible."""
SWATCH_LINE = "rgba(60, 60, 60, 0.6)"
"""Outline of a swatch."""


def as_hex(colors: Any) -> list[str]:
    """Colours as a list of ``"#rrggbb"`` strings.

    Parameters
    ----------
    colors
        A sequence of ``"#rrggbb"`` strings, or sRGB floats in ``[0, 1]``, ``(3,)`` or
        ``(m, 3)`` (clipped).

    Returns
    -------
    list of str
    """
    if isinstance(colors, str):
        return [colors]
    items = list(colors) if not isinstance(colors, np.ndarray) else None
    if items is not None and all(isinstance(c, str) for c in items):
        return [str(c) for c in items]
    rgb = np.clip(np.asarray(colors, dtype=np.float64), 0.0, 1.0)
    if rgb.ndim == 1:
        rgb = rgb[None, :]
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise DimensionError(f"sRGB colours need shape (m, 3), got {rgb.shape}")
    codes = np.rint(rgb * 255.0).astype(np.int64)
    return ["#{:02x}{:02x}{:02x}".format(*c) for c in codes]


def display_colours(
    spectra: np.ndarray, colors: Any = None, illuminant: str = "D65", stem: str = "spectra"
) -> list[str]:
    """One display colour per spectrum: ``colors`` as given, or the sRGB of each spectrum.

    Parameters
    ----------
    spectra
        ``(m, K)`` reflectances; the default colours need ``K = 31`` (400..700 nm).
    colors
        ``m`` colours (see :func:`as_hex`), or ``None`` for the spectra's own.
    illuminant
        Illuminant of the default colours (see :data:`nsmlib.physics.colorimetry.ILLUMINANTS`).
    stem
        What the rows are, for the error message.

    Returns
    -------
    list of str
        ``m`` ``"#rrggbb"`` strings.
    """
    if colors is not None:
        hexes = as_hex(colors)
    else:
        from nsmlib.physics import colorimetry

        if spectra.shape[1] != colorimetry.WAVELENGTHS.size:
            raise DimensionError(
                f"display colours need reflectances at {colorimetry.WAVELENGTHS.size} "
                f"wavelengths (400..700 nm), got {spectra.shape[1]} samples: pass colors "
                "explicitly"
            )
        out = colorimetry.spectra_to_hex(spectra, illuminant)
        hexes = [out] if isinstance(out, str) else list(out)
    if len(hexes) != spectra.shape[0]:
        raise InputError(f"{len(hexes)} colours for {spectra.shape[0]} {stem}")
    return hexes


def swatch_grid(
    colors: Any,
    labels: Sequence[str] | None = None,
    *,
    columns: int = 12,
    hover: Sequence[str] | None = None,
    outline: Sequence[bool] | None = None,
    size: int = 40,
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """Colour swatches in a grid, row by row, each with a label under it.

    Parameters
    ----------
    colors
        ``m`` colours (see :func:`as_hex`).
    labels
        Text under each swatch (none by default).
    columns
        Swatches per row.
    hover
        Hover text per swatch (default: label and hex code).
    outline
        Per swatch, draw a thick black outline (e.g. the inks a simulator uses).
    size
        Swatch side in pixels.
    title, width
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One scatter trace ``swatches`` of square markers.
    """
    hexes = as_hex(colors)
    m = len(hexes)
    if columns < 1:
        raise InputError(f"columns must be positive, got {columns}")
    text = [""] * m if labels is None else labels_for(labels, m, "swatch")
    tips = (
        [f"{t} {h}".strip() for t, h in zip(text, hexes, strict=True)]
        if hover is None
        else labels_for(hover, m, "swatch")
    )
    thick = [False] * m if outline is None else [bool(v) for v in outline]
    if len(thick) != m:
        raise InputError(f"{len(thick)} outline flags for {m} swatches")
    idx = np.arange(m)
    rows = int(np.ceil(m / columns)) if m else 1
    fig = new_figure(
        title=heading(title),
        width=width,
        height=70 + rows * (size + 34) + (30 if title else 0),
        showlegend=False,
        plot_bgcolor="white",
    )
    fig.add_scatter(
        x=(idx % columns).tolist(),
        y=(idx // columns).tolist(),
        mode="markers+text",
        name="swatches",
        text=text,
        textposition="bottom center",
        textfont={"size": 9},
        hovertext=tips,
        hoverinfo="text",
        marker={
            "symbol": "square",
            "size": size,
            "color": hexes,
            "line": {
                "color": ["black" if t else SWATCH_LINE for t in thick],
                "width": [3 if t else 1 for t in thick],
            },
        },
        cliponaxis=False,
    )
    fig.update_xaxes(visible=False, range=[-0.7, max(min(columns, m), 1) - 0.3])
    fig.update_yaxes(visible=False, range=[rows - 0.3, -0.6], autorange=False)
    return fig


def ink_swatches(
    inks: Sequence[Any],
    *,
    selected: Sequence[str] | None = None,
    columns: int = 13,
    title: str | None = "Ink library: masstones under D65",
    width: int | None = None,
) -> go.Figure:
    """The inks of a library as swatches of their masstones (full coverage on the paper).

    Parameters
    ----------
    inks
        :class:`nsmlib.physics.halftone.Ink` records (anything with ``name`` and ``color``;
        ``kind`` and ``lab`` are shown on hover when present).
    selected
        Names of inks to outline in black (e.g. those of one simulator).
    columns, title, width
        See :func:`swatch_grid`.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    chosen = set(selected or [])
    unknown = chosen - {ink.name for ink in inks}
    if unknown:
        raise InputError(f"selected inks {sorted(unknown)} are not in the library")
    hover = []
    for ink in inks:
        extra = f" ({ink.kind})" if getattr(ink, "kind", None) else ""
        lab = getattr(ink, "lab", None)
        lab_text = f"<br>L*a*b* {lab[0]:.1f}, {lab[1]:.1f}, {lab[2]:.1f}" if lab else ""
        hover.append(f"{ink.name}{extra}<br>{ink.color}{lab_text}")
    return swatch_grid(
        [ink.color for ink in inks],
        [ink.name for ink in inks],
        columns=columns,
        hover=hover,
        outline=[ink.name in chosen for ink in inks] if selected is not None else None,
        title=title,
        width=width,
    )


def swatch_matrix(
    rows: Mapping[str, Any],
    column_labels: Sequence[str] | None = None,
    *,
    size: int = 34,
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """Rows of swatches with a label each: e.g. targets, then reproductions under illuminants.

    Parameters
    ----------
    rows
        Row label -> ``n`` colours (see :func:`as_hex`); every row has the same ``n``.
    column_labels
        ``n`` labels under the columns (``0..n-1`` by default).
    size, title, width
        Swatch side in pixels and layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One scatter trace ``swatches``; row ``r`` of the figure is ``list(rows)[r]``.
    """
    if not rows:
        raise InputError("swatch_matrix needs at least one row")
    table = {str(k): as_hex(v) for k, v in rows.items()}
    n = {len(v) for v in table.values()}
    if len(n) != 1:
        raise DimensionError(f"every row needs the same number of colours, got {sorted(n)}")
    (count,) = n
    cols = labels_for(column_labels, count, "column") if column_labels is not None else None
    xs, ys, cs, tips = [], [], [], []
    for label, hexes in table.items():
        for j, h in enumerate(hexes):
            xs.append(j)
            ys.append(label)
            cs.append(h)
            tips.append(f"{label}<br>{cols[j] if cols else j}: {h}")
    fig = new_figure(
        title=heading(title),
        width=width,
        height=90 + len(table) * (size + 12) + (30 if title else 0),
        showlegend=False,
        plot_bgcolor="white",
    )
    fig.add_scatter(
        x=xs,
        y=ys,
        mode="markers",
        name="swatches",
        hovertext=tips,
        hoverinfo="text",
        marker={"symbol": "square", "size": size, "color": cs, "line": {"color": SWATCH_LINE}},
    )
    fig.update_yaxes(autorange="reversed", showgrid=False, automargin=True)
    fig.update_xaxes(
        showgrid=False,
        zeroline=False,
        tickmode="array",
        tickvals=list(range(count)),
        ticktext=cols if cols else [str(j) for j in range(count)],
        range=[-0.6, count - 0.4],
    )
    return fig
