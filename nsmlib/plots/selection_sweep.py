r"""Material selection swept over the number of inks: the objective against :math:`D`.

For each :math:`D` (at most :math:`D` inks of the library) the selection problem

.. math::

    f^\star(D) = \min_{|S| \le D} f(S), \qquad
    f(S) = \min_{x^1, \dots, x^k \in B_S} \sum_{j=1}^k \|F(x^j) - t^j\|_1,

is solved by brute force over the :math:`D`-subsets (a line), by several seeded runs of a
genetic algorithm (their minimum, mean and maximum: a band, the spread over seeds) and, where
cheap, by the selection MILP (markers whose error bar reaches down to the MILP's dual bound,
filled where it is certified).  :func:`objective_vs_inks` draws it, in the spirit of the
paper's Fig. 4.

Examples
--------
>>> from nsmlib.plots.selection_sweep import objective_vs_inks
>>> fig = objective_vs_inks([1, 2, 3], [9.1, 1.27, 1.18], [[9.1, 9.6], [1.27, 5.2], [1.18, 1.3]])
>>> len(fig.data)
4
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import BOUND_COLOR, LEGEND_TOP, OBJECTIVE_TITLE, heading, new_figure

__all__ = ["objective_vs_inks"]

BRUTE_COLOR = "#1f77b4"
GENETIC_COLOR = "#ff7f0e"


def _runs(genetic: Sequence[Sequence[float]], count: int) -> list[np.ndarray]:
    if len(genetic) != count:
        raise DimensionError(f"{len(genetic)} lists of genetic runs for {count} numbers of inks")
    out = []
    for d, runs in enumerate(genetic):
        r = np.asarray(runs, dtype=np.float64).reshape(-1)
        if r.size == 0 or not np.all(np.isfinite(r)):
            raise InputError(f"the genetic runs of point {d} are empty or not finite")
        out.append(r)
    return out


def objective_vs_inks(
    counts: Sequence[int],
    brute_force: Sequence[float],
    genetic: Sequence[Sequence[float]],
    milp: Mapping[int, Any] | None = None,
    title: str | None = "Material selection: objective against the number of inks",
    log_y: bool = False,
    height: int | None = 420,
    width: int | None = None,
) -> go.Figure:
    r"""Objective against the number of inks :math:`D`: brute force, the GA's band, the MILP.

    Parameters
    ----------
    counts
        The numbers of inks :math:`D`, increasing positive integers.
    brute_force
        The brute force's best objective for each count.
    genetic
        For each count, the best objective of every seeded genetic run; drawn as the band
        between their minimum and maximum, with their mean dashed.
    milp
        ``{D: result}`` for the counts where the selection MILP ran: each ``result`` has
        ``objective``, ``bound`` and ``certified`` (an :class:`~nsmlib.InversionResult`).
        Its marker is filled when certified, open otherwise; the error bar reaches down to the
        bound.
    title
        Figure title.
    log_y
        Logarithmic objective axis (a bound of 0 is then drawn at the axis' bottom).
    height, width
        Layout sizes.

    Returns
    -------
    plotly.graph_objects.Figure
        Traces, in order: the GA's maximum, its minimum (filled up to the maximum), its mean,
        brute force, then one trace of the MILP (if any).

    Raises
    ------
    InputError
        Counts that are not increasing positive integers, non-finite objectives, or MILP
        entries for counts not swept.
    DimensionError
        Lists whose lengths differ from ``counts``.
    """
    d, bf = _checked_counts(counts, brute_force)
    runs = _runs(genetic, d.size)
    x = d.tolist()
    fig = new_figure(
        title=heading(title),
        xaxis_title="number of inks D",
        yaxis_title=OBJECTIVE_TITLE,
        yaxis_type="log" if log_y else None,
        height=height,
        width=width,
        legend=LEGEND_TOP,
    )
    fig.update_xaxes(tickmode="array", tickvals=x)
    _add_genetic_band(fig, x, runs)
    fig.add_trace(
        go.Scatter(
            x=x,
            y=bf,
            mode="lines+markers",
            line={"color": BRUTE_COLOR, "width": 2.5},
            marker={"size": 8},
            name="brute force",
            hovertemplate="D = %{x}: brute force %{y:.6g}<extra></extra>",
        )
    )
    if milp:
        _add_milp_markers(fig, x, milp)
    return fig


def _checked_counts(
    counts: Sequence[int], brute_force: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """``counts`` as integers and ``brute_force`` as floats, once checked: increasing positive
    integer counts (:class:`InputError`), one finite objective each (:class:`DimensionError`,
    :class:`InputError`)."""
    d = np.asarray(counts)
    if d.ndim != 1 or d.size == 0:
        raise InputError("counts must be a non-empty list of numbers of inks")
    if not (np.all(d == np.round(d)) and np.all(d >= 1) and np.all(np.diff(d) > 0)):
        raise InputError(f"counts must be increasing positive integers, got {list(counts)}")
    d = d.astype(int)
    bf = np.asarray(brute_force, dtype=np.float64).reshape(-1)
    if bf.size != d.size:
        raise DimensionError(f"{bf.size} brute-force objectives for {d.size} numbers of inks")
    if not np.all(np.isfinite(bf)):
        raise InputError("the brute-force objectives must be finite")
    return d, bf


def _add_genetic_band(fig: go.Figure, x: list[int], runs: list[np.ndarray]) -> None:
    """The genetic runs' maximum, their minimum filled up to it, and their mean (dashed)."""
    lo = np.array([r.min() for r in runs])
    hi = np.array([r.max() for r in runs])
    mean = np.array([r.mean() for r in runs])
    n_runs = sorted({r.size for r in runs})
    runs_text = "/".join(str(n) for n in n_runs)
    band = "rgba(255, 127, 14, 0.25)"
    fig.add_trace(
        go.Scatter(
            x=x,
            y=hi,
            mode="lines",
            line={"color": band, "width": 0.5},
            name=f"genetic, max of {runs_text} runs",
            legendgroup="genetic",
            showlegend=False,
            hovertemplate="D = %{x}: genetic max %{y:.6g}<extra></extra>",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=x,
            y=lo,
            mode="lines",
            line={"color": band, "width": 0.5},
            fill="tonexty",
            fillcolor=band,
            name=f"genetic, min to max of {runs_text} seeded runs",
            legendgroup="genetic",
            hovertemplate="D = %{x}: genetic min %{y:.6g}<extra></extra>",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=x,
            y=mean,
            mode="lines+markers",
            line={"color": GENETIC_COLOR, "dash": "dash", "width": 2},
            name="genetic, mean",
            legendgroup="genetic",
            hovertemplate="D = %{x}: genetic mean %{y:.6g}<extra></extra>",
        )
    )


def _add_milp_markers(fig: go.Figure, x: list[int], milp: Mapping[int, Any]) -> None:
    """One star per count the MILP ran for, filled when certified, its error bar down to the
    bound; :class:`InputError` for a count not swept."""
    unknown = sorted(set(int(k) for k in milp) - set(x))
    if unknown:
        raise InputError(f"MILP results for numbers of inks not swept: {unknown}")
    keys = [k for k in x if k in milp]
    obj = np.array([float(milp[k].objective) for k in keys])
    bound = np.array([float(milp[k].bound) for k in keys])
    cert = [bool(milp[k].certified) for k in keys]
    down = np.where(np.isfinite(bound), np.maximum(obj - bound, 0.0), 0.0)
    fig.add_trace(
        go.Scatter(
            x=keys,
            y=obj,
            mode="markers",
            marker={
                "symbol": ["star" if c else "star-open" for c in cert],
                "size": 15,
                "color": BOUND_COLOR,
                "line": {"color": BOUND_COLOR, "width": 1.5},
            },
            error_y={
                "type": "data",
                "symmetric": False,
                "array": np.zeros_like(obj),
                "arrayminus": down,
                "color": BOUND_COLOR,
            },
            name="MILP (eq. 6), bar down to its bound; filled: certified",
            customdata=bound,
            text=["certified" if c else "open" for c in cert],
            hovertemplate=(
                "D = %{x}: MILP %{y:.6g}, bound %{customdata:.6g} (%{text})<extra></extra>"
            ),
        )
    )
