"""Pictures of a network's layers: what each one is, and what it computes at one design.

A convolutional surrogate is read into plain affine layers and ReLUs (:mod:`nsmlib.io`), but
each layer keeps its ``kind`` and the ``shape`` of its output (channels first), so its
activations can be drawn the way the layer sees them: one row per channel along the signal
(1-D) or one image per channel (2-D).
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.plots._style import MARGIN, heading, styled, table_figure


def layer_table(network, title: str | None = "layers") -> go.Figure:
    """One row per layer: kind, output shape, width, activation and the nonzeros of its matrix
    (a convolution's matrix is mostly zeros)."""
    rows = network.summary()
    columns = {
        "layer": [r["layer"] for r in rows],
        "kind": [r["kind"] for r in rows],
        "output shape": [" x ".join(str(n) for n in r["shape"]) for r in rows],
        "outputs": [r["outputs"] for r in rows],
        "activation": [r["activation"] for r in rows],
        "nonzero weights": [f"{r['nonzeros']:,}" for r in rows],
    }
    widths = [0.6, 2.2, 1.2, 0.9, 1, 1.3]
    top = 40 if title else 10
    return table_figure(
        columns, title=title, top=top, height=60 + 28 * len(rows), columnwidth=widths
    )


def channel_activations(network, x, title: str | None = None, max_channels: int = 8) -> go.Figure:
    """Post-activation values of every layer whose output has channels, at design ``x``.

    1-D layers (shape ``(C, L)``) are heatmaps of channel against position; 2-D layers
    (``(C, H, W)``) show their first ``max_channels`` channels side by side as images.
    """
    x = np.asarray(x, dtype=np.float64).reshape(1, -1)
    pre = network.pre_activations(x)
    shown = [
        (i, layer)
        for i, layer in enumerate(network.layers)
        if layer.shape is not None and len(layer.shape) >= 2
    ]
    if not shown:
        fig = go.Figure()
        return styled(fig, title=heading(title or "no layer of this network has channels"))
    fig = make_subplots(
        rows=len(shown),
        cols=1,
        subplot_titles=[
            f"layer {i}: {layer.kind}, {' x '.join(map(str, layer.shape))}" for i, layer in shown
        ],
        vertical_spacing=min(0.08, 0.6 / len(shown)),
    )
    for row, (i, layer) in enumerate(shown, start=1):
        a = pre[i][0]
        v = np.maximum(a, 0.0) if layer.activation == "relu" else a
        v = v.reshape(layer.shape)
        if v.ndim == 3:  # (C, H, W): channels side by side
            c = min(v.shape[0], max_channels)
            v = np.concatenate(
                [np.pad(v[k], ((0, 0), (0, 1)), constant_values=np.nan) for k in range(c)], 1
            )
        fig.add_trace(
            go.Heatmap(z=v, colorscale="Viridis", showscale=False, hoverongaps=False), row, 1
        )
        fig.update_yaxes(title_text="channel" if layer.shape and len(layer.shape) == 2 else "",
                         row=row, col=1)  # fmt: skip
    fig.update_layout(height=160 * len(shown) + 80, margin=MARGIN)
    return styled(fig, title=heading(title))
