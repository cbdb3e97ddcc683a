"""Pictures of many targets solved at once: wall time per worker count, and the answers."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.plots._style import OBJECTIVE_TITLE, colour_at, heading, styled


def speedup_figure(
    walls: Mapping[int, float],
    title: str | None = "Wall time by Dask workers",
    height: int = 320,
) -> go.Figure:
    """Wall seconds per worker count (bars) and the speed-up over the fewest workers (line).

    Parameters
    ----------
    walls
        ``{workers: wall seconds}`` of the same batch.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces ``wall s`` (bars) and ``speed-up`` (on the right axis), then ``ideal``.
    """
    counts = sorted(walls)
    base = walls[counts[0]]
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_bar(
        x=[str(c) for c in counts], y=[walls[c] for c in counts], name="wall s",
        marker_color=colour_at(0),
    )  # fmt: skip
    fig.add_scatter(
        x=[str(c) for c in counts], y=[base / walls[c] for c in counts], name="speed-up",
        mode="lines+markers", marker_color=colour_at(1), secondary_y=True,
    )  # fmt: skip
    fig.add_scatter(
        x=[str(c) for c in counts], y=[c / counts[0] for c in counts], name="ideal",
        mode="lines", line={"dash": "dot", "color": "gray"}, secondary_y=True,
    )  # fmt: skip
    fig.update_xaxes(title_text="workers")
    fig.update_yaxes(title_text="wall seconds", secondary_y=False)
    fig.update_yaxes(title_text="speed-up", secondary_y=True, rangemode="tozero")
    return styled(fig, title=heading(title), height=height)


def objectives_by_level(
    levels: Sequence[float],
    results: Sequence[Any],
    title: str | None = "Certified error per gray level",
    height: int = 320,
) -> go.Figure:
    """The objective of every target against its gray level, certified ones filled.

    Parameters
    ----------
    levels
        One number per target (its gray level).
    results
        :class:`~nsmlib.result.InversionResult` per target, in the same order.
    """
    lv = np.asarray(levels, dtype=float)
    obj = np.array([r.objective for r in results], dtype=float)
    cert = np.array([r.status == "optimal" for r in results])
    fig = go.Figure()
    for mask, name, symbol in ((cert, "certified", "circle"), (~cert, "not certified", "x")):
        fig.add_scatter(
            x=lv[mask], y=obj[mask], mode="markers", name=name,
            marker={"symbol": symbol, "color": colour_at(0 if name == "certified" else 1)},
        )  # fmt: skip
    fig.update_xaxes(title_text="gray level g")
    fig.update_yaxes(title_text=OBJECTIVE_TITLE)
    return styled(fig, title=heading(title), height=height)
