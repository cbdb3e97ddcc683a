"""Parts of App 2 (:mod:`nsmlib.apps.selection`): the spectral libraries, uploaded spectral
images, ink swatches and the app's figure."""

from __future__ import annotations

import html
import io
from typing import Any

import numpy as np

from nsmlib import surrogates
from nsmlib.physics.colorimetry import spectra_to_hex

#: largest uploaded image side in pixels, and largest upload in bytes
MAX_SIDE = 64
MAX_BYTES = 2_000_000
N_BANDS = 31
FIG_WIDTH = 1220
FIG_HEIGHT = 380

_BOX = "display:inline-block;width:26px;height:18px;border:1px solid #444;"


class UploadError(ValueError):
    """An uploaded spectral image was rejected; the message says why."""


def spectral_libraries() -> list[str]:
    """Names of the shipped surrogates whose metadata domain is ``"spectral"``."""
    return sorted(r["name"] for r in surrogates.catalogue() if r.get("domain") == "spectral")


def validate_upload(name: str, content: bytes) -> np.ndarray:
    """Check an uploaded ``.npy`` spectral image and return it as ``(h, w, 31)`` floats.

    Raises
    ------
    UploadError
        Wrong extension, too many bytes, not a readable ``.npy``, wrong shape, larger than
        :data:`MAX_SIDE` pixels a side, NaN / infinite values, or values outside ``[0, 1]``.
    """
    if not str(name).lower().endswith(".npy"):
        raise UploadError(
            f"{name!r} is not a .npy file: upload a NumPy array of shape (h, w, {N_BANDS}) "
            "saved with numpy.save"
        )
    data = bytes(content)
    if len(data) > MAX_BYTES:
        raise UploadError(
            f"{name!r} is {len(data) / 1e6:.1f} MB; the limit is {MAX_BYTES / 1e6:g} MB"
        )
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as exc:
        raise UploadError(f"could not read {name!r} as a .npy array ({exc})") from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "biuf":
        raise UploadError(f"{name!r} holds no numeric array (dtype {getattr(arr, 'dtype', '?')})")
    if arr.ndim != 3 or arr.shape[2] != N_BANDS or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise UploadError(f"{name!r} has shape {arr.shape}; expected (h, w, {N_BANDS})")
    h, wd = arr.shape[:2]
    if h > MAX_SIDE or wd > MAX_SIDE:
        raise UploadError(f"{name!r} is {h}×{wd} pixels; at most {MAX_SIDE}×{MAX_SIDE} allowed")
    arr = arr.astype(np.float64)
    bad = int(np.count_nonzero(~np.isfinite(arr)))
    if bad:
        raise UploadError(f"{name!r} holds {bad} NaN or infinite values")
    lo, hi = float(arr.min()), float(arr.max())
    if lo < 0.0 or hi > 1.0:
        raise UploadError(
            f"{name!r} has values in [{lo:.3g}, {hi:.3g}]; reflectances lie in [0, 1]"
        )
    return arr


def swatches_html(names: list[str], colors: list[str], truth: set[str] | None = None) -> str:
    """Colour swatches (``div.nsm-swatch`` with the ink name) of the chosen inks."""
    items = []
    for n, c in zip(names, colors, strict=True):
        mark = "" if truth is None else (" ✓" if n in truth else " ✗")
        items.append(
            f"<div class='nsm-swatch' data-ink='{html.escape(n, quote=True)}' "
            "style='display:inline-block;margin:4px 10px 4px 0;text-align:center'>"
            f"<div style='width:56px;height:40px;background:{html.escape(c)};"
            "border:1px solid #444;border-radius:4px'></div>"
            f"<div style='font-size:90%'>{html.escape(n)}{mark}</div></div>"
        )
    return "".join(items)


def reproduction_html(targets: np.ndarray, reproduced: np.ndarray) -> str:
    """Each target's sRGB next to its reproduction's, with their L1 distance."""
    pairs = "".join(
        f"<span style='margin-right:14px'>{i + 1}: "
        f"<span style='{_BOX}margin-right:2px;background:{a}'></span>"
        f"<span style='{_BOX}background:{b}'></span>"
        f" L1 {np.abs(t - p).sum():.3g}</span>"
        for i, (a, b, t, p) in enumerate(
            zip(
                spectra_to_hex(targets),
                spectra_to_hex(reproduced),
                targets,
                reproduced,
                strict=True,
            )
        )
    )
    return f"<b>target | reproduced sRGB</b><br>{pairs}"


def selection_figure() -> Any:
    """App 2's FigureWidget: the painting and its targets, incumbent and bound, and the target
    spectra against their reproductions (traces 0 to 5, in that order)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from nsmlib.apps.figure import figure_widget

    fig = make_subplots(
        rows=1,
        cols=3,
        column_widths=[0.36, 0.3, 0.34],
        horizontal_spacing=0.07,
        subplot_titles=(
            "painting (click pixels to toggle targets)",
            "incumbent and bound",
            "targets (solid) vs reproductions (dashed)",
        ),
    )
    fig.add_trace(go.Image(z=np.zeros((2, 2, 3), np.uint8), name="painting"), 1, 1)
    marker = {"symbol": "circle-open", "size": 12, "color": "white", "line": {"width": 2}}
    targets = go.Scatter(
        x=[],
        y=[],
        mode="markers+text",
        name="targets",
        text=[],
        textposition="top center",
        textfont={"color": "white"},
        marker=marker,
    )
    fig.add_trace(targets, 1, 1)
    for name, color in (("incumbent", "#1f77b4"), ("bound", "#2ca02c")):
        line = {"shape": "hv", "color": color}
        fig.add_trace(go.Scatter(x=[], y=[], mode="lines+markers", name=name, line=line), 1, 2)
    for name, line in (
        ("target spectra", {"color": "#333"}),
        ("reproduction", {"color": "#d62728", "dash": "dash"}),
    ):
        fig.add_trace(go.Scatter(x=[], y=[], mode="lines", name=name, line=line), 1, 3)
    fig.update_layout(
        width=FIG_WIDTH,
        height=FIG_HEIGHT,
        showlegend=False,
        margin={"l": 40, "r": 20, "t": 40, "b": 40},
    )
    fig.update_xaxes(title_text="seconds", row=1, col=2)
    fig.update_yaxes(title_text="L1 objective", row=1, col=2)
    fig.update_xaxes(title_text="wavelength (nm)", row=1, col=3)
    fig.update_yaxes(title_text="reflectance", row=1, col=3)
    return figure_widget(fig)
