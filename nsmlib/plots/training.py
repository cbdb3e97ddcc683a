"""Plotly figures of surrogate training: learning curves, accuracy and the shipped variants.

* :func:`training_curves`: training and validation RMSE against epochs;
* :func:`parity_plot`: surrogate against simulator on held-out designs, one panel per
  surrogate;
* :func:`variant_tradeoff` and :func:`variant_table`: validation error against unstable ReLUs
  of the training variants recorded in a shipped surrogate's metadata.

Every builder returns a :class:`plotly.graph_objects.Figure`.

Examples
--------
>>> from nsmlib import surrogates
>>> from nsmlib.plots import training as tp
>>> s = surrogates.load("halftone-cmyk")  # doctest: +SKIP
>>> tp.variant_tradeoff(s.metadata).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import (
    MARGIN,
    as_matrix,
    colour_at,
    heading,
    new_figure,
    status_text,
    styled,
    table_figure,
)

__all__ = ["parity_plot", "training_curves", "variant_table", "variant_tradeoff"]


def training_curves(
    histories: Mapping[str, Sequence[Sequence[float]]] | Sequence[Sequence[float]],
    *,
    log_y: bool = True,
    value_name: str = "RMSE (standardised outputs)",
    title: str | None = "Training curve",
    width: int | None = None,
    height: int | None = 360,
) -> go.Figure:
    """Training and validation RMSE against epochs.

    Parameters
    ----------
    histories
        One history, a sequence of ``(epoch, train_rmse, val_rmse)`` (the ``history`` of
        :class:`nsmlib.surrogates.training.TrainingReport`), or a mapping label -> history.
    log_y
        Logarithmic RMSE axis.
    value_name, title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        Per history, a ``train`` (solid) and a ``validation`` (dashed) trace.
    """
    runs = dict(histories) if isinstance(histories, Mapping) else {"": histories}
    fig = new_figure(
        title=heading(title),
        width=width,
        height=height,
        xaxis_title="epoch",
        yaxis_title=value_name,
        yaxis_type="log" if log_y else None,
    )
    for i, (label, hist) in enumerate(runs.items()):
        h = np.asarray(hist, dtype=np.float64).reshape(-1, 3)
        color = colour_at(i)
        prefix = f"{label} · " if label else ""
        fig.add_scatter(
            x=h[:, 0],
            y=h[:, 1],
            mode="lines+markers",
            name=f"{prefix}train",
            line={"color": color, "width": 2},
        )
        fig.add_scatter(
            x=h[:, 0],
            y=h[:, 2],
            mode="lines+markers",
            name=f"{prefix}validation",
            line={"color": color, "width": 2, "dash": "dash"},
        )
    return fig


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def parity_plot(
    pairs: Mapping[str, tuple[Any, Any]],
    *,
    max_points: int = 3000,
    seed: int = 0,
    value_name: str = "output",
    title: str | None = "Surrogate against simulator on held-out designs",
    width: int | None = None,
    height: int | None = 380,
) -> go.Figure:
    """Predicted against simulated outputs, one panel per surrogate, with the identity line.

    Every output of every design is one point; a perfect surrogate puts all on the diagonal.
    The panel title gives the RMSE over all points and the spread (standard deviation) of the
    simulated outputs, the scale the RMSE should be read against.

    Parameters
    ----------
    pairs
        Label -> ``(simulated, predicted)``, arrays of the same shape ``(m, K)``.
    max_points
        Points drawn per panel (a seeded subsample; the RMSE uses all of them).
    seed
        Seed of the subsample.
    value_name, title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        Per panel, a ``diagonal`` line then the ``points``.
    """
    if not pairs:
        raise InputError("parity_plot needs at least one (simulated, predicted) pair")
    data = {}
    for label, (sim, pred) in pairs.items():
        a, b = as_matrix(sim, "simulated"), as_matrix(pred, "predicted")
        if a.shape != b.shape:
            raise DimensionError(f"{label}: simulated {a.shape} and predicted {b.shape} differ")
        data[str(label)] = (a.reshape(-1), b.reshape(-1))
    titles = [f"{k}<br>RMSE {_rmse(a, b):.3g}, std {a.std():.3g}" for k, (a, b) in data.items()]
    fig = make_subplots(rows=1, cols=len(data), subplot_titles=titles, horizontal_spacing=0.07)
    rng = np.random.default_rng(seed)
    for c, (_label, (a, b)) in enumerate(data.items(), start=1):
        keep = np.arange(a.size)
        if a.size > max_points:
            keep = np.sort(rng.choice(a.size, size=max_points, replace=False))
        lo = float(min(a.min(), b.min()))
        hi = float(max(a.max(), b.max()))
        fig.add_scatter(
            x=[lo, hi],
            y=[lo, hi],
            mode="lines",
            name="diagonal",
            showlegend=c == 1,
            line={"color": "black", "dash": "dash", "width": 1},
            row=1,
            col=c,
        )
        fig.add_scatter(
            x=a[keep],
            y=b[keep],
            mode="markers",
            name="points",
            showlegend=False,
            marker={"size": 3, "color": colour_at(c - 1), "opacity": 0.4},
            row=1,
            col=c,
        )
        fig.update_xaxes(title_text=f"simulated {value_name}", row=1, col=c)
        fig.update_yaxes(title_text=f"predicted {value_name}" if c == 1 else None, row=1, col=c)
    styled(fig, margin={**MARGIN, "t": 95}, title=heading(title), width=width, height=height)
    for ann in fig.layout.annotations:
        ann.font = {"size": 11}
    return fig


def _variants(metadata: Mapping[str, Any]) -> list[dict]:
    rows = list(metadata.get("variants") or [])
    if not rows:
        raise InputError(
            f"surrogate {metadata.get('name', '?')!r} records no training variants in its metadata"
        )
    return rows


def _solve_text(v: Mapping[str, Any]) -> str:
    return ", ".join(
        f"{status_text(s['status'])} {s['seconds']:.1f} s" for s in v.get("solves", [])
    )


def variant_tradeoff(
    metadata: Mapping[str, Any],
    *,
    slack: float = 1.25,
    title: str | None = "Training variants: accuracy against unstable ReLUs (LP bounds)",
    width: int | None = None,
    height: int | None = 400,
) -> go.Figure:
    """Validation RMSE against unstable ReLUs for the training variants of shipped surrogates.

    Each variant (plain, L1, stability, pruning, ...) is one marker, labelled; fewer unstable
    ReLUs mean fewer binaries and, usually, a faster inversion.  The dashed line is ``slack``
    times the plain fit's RMSE: variants above it were too inaccurate to ship.  The shipped
    variant (the fastest to invert below the line) is a star.

    Parameters
    ----------
    metadata
        One surrogate's metadata (``Surrogate.metadata``, with a ``variants`` list of dicts
        holding ``variant``, ``val_rmse``, ``unstable_lp``, ``unstable_ibp``, ``solves``,
        ``shipped``), or a mapping name -> such metadata for one panel per surrogate.
    slack
        The accuracy limit relative to the plain variant.
    title, width, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        Per panel, traces ``limit``, ``variants``, ``shipped``.
    """
    metas = {metadata.get("name", ""): metadata} if "variants" in metadata else dict(metadata)
    fig = make_subplots(
        rows=1, cols=len(metas), subplot_titles=list(metas), horizontal_spacing=0.08
    )
    for c, (_name, meta) in enumerate(metas.items(), start=1):
        rows = _variants(meta)
        plain = next((v for v in rows if v["variant"] == "plain"), rows[0])
        x = [sum(v["unstable_lp"]) for v in rows]
        y = [v["val_rmse"] for v in rows]
        limit = slack * plain["val_rmse"]
        hover = [
            f"{v['variant']}<br>val RMSE {v['val_rmse']:.4g}<br>unstable LP "
            f"{sum(v['unstable_lp'])} (IBP {sum(v['unstable_ibp'])})<br>{_solve_text(v)}"
            for v in rows
        ]
        span = [min(x) * 0.9 - 1, max(x) * 1.05 + 1]
        fig.add_scatter(
            x=span,
            y=[limit, limit],
            mode="lines",
            name=f"{slack:g} x plain RMSE",
            showlegend=c == 1,
            line={"color": "gray", "dash": "dash"},
            row=1,
            col=c,
        )
        ok = [bool(v.get("accurate_enough", v["val_rmse"] <= limit)) for v in rows]
        fig.add_scatter(
            x=x,
            y=y,
            mode="markers+text",
            name="variants",
            showlegend=c == 1,
            text=[v["variant"] for v in rows],
            textposition="top center",
            textfont={"size": 10},
            hovertext=hover,
            hoverinfo="text",
            marker={"size": 10, "color": ["#1f77b4" if o else "#bdbdbd" for o in ok]},
            row=1,
            col=c,
        )
        shipped = [i for i, v in enumerate(rows) if v.get("shipped")]
        fig.add_scatter(
            x=[x[i] for i in shipped],
            y=[y[i] for i in shipped],
            mode="markers",
            name="shipped",
            showlegend=c == 1,
            hovertext=[hover[i] for i in shipped],
            hoverinfo="text",
            marker={
                "symbol": "star",
                "size": 18,
                "color": "gold",
                "line": {"color": "black", "width": 1},
            },
            row=1,
            col=c,
        )
        fig.update_xaxes(title_text="unstable ReLUs (LP bounds)", row=1, col=c)
        fig.update_yaxes(title_text="validation RMSE" if c == 1 else None, row=1, col=c)
    styled(fig, margin={**MARGIN, "t": 80}, title=heading(title), width=width, height=height)
    return fig


def variant_table(
    metadata: Mapping[str, Any],
    *,
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """The training variants of one shipped surrogate as a table.

    Columns: variant, options, validation RMSE, RMSE / output std, unstable ReLUs under IBP and
    LP bounds, the timed selection solves (status, seconds), whether it was accurate enough and
    whether it shipped.

    Parameters
    ----------
    metadata
        ``Surrogate.metadata`` (see :func:`variant_tradeoff`).
    title, width
        Layout (the title defaults to the surrogate's name and its selection rule).

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Table``.
    """
    rows = _variants(metadata)
    std = float(metadata.get("output_std") or np.nan)
    cols = {
        "variant": [v["variant"] for v in rows],
        "options": [", ".join(f"{k} {w:g}" for k, w in v["options"].items()) for v in rows],
        "val RMSE": [f"{v['val_rmse']:.4g}" for v in rows],
        "RMSE / std": [f"{v['val_rmse'] / std:.3f}" for v in rows],
        "unstable IBP": [str(sum(v["unstable_ibp"])) for v in rows],
        "unstable LP": [str(sum(v["unstable_lp"])) for v in rows],
        "solves": [_solve_text(v) for v in rows],
        "accurate enough": ["yes" if v.get("accurate_enough") else "" for v in rows],
        "shipped": ["yes" if v.get("shipped") else "" for v in rows],
    }
    rule = (metadata.get("selection") or {}).get("rule", "")
    name = metadata.get("name", "")
    default = f"{name}<br><span style='font-size:11px'>shipped: {rule}</span>" if rule else name
    shade = ["#fff3c4" if v.get("shipped") else "white" for v in rows]
    return table_figure(
        cols,
        fill=[shade],
        title=title if title is not None else default,
        width=width,
        height=130 + 28 * len(rows),
        top=60,
        columnwidth=[1.3, 1.5, 1, 1, 1, 1, 2.4, 1, 0.8],
    )
