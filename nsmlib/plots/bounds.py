r"""Plotly figures of bounds and discrete designs: what notebooks 04 and 06 draw.

* bounds (:mod:`nsmlib.bounds`): :func:`stability_by_layer` (stably active / inactive / unstable
  ReLUs per layer for several bound methods, with the floor that sampling proves,
  :func:`sampled_unstable`), :func:`interval_widths` (mean interval width per layer, against the
  range sampled designs actually reach), :func:`binaries_vs_time` (binaries of the MILP against
  solve time, one marker per solve);
* discrete designs: :func:`integer_vs_rounded` (integer optimum against the rounded continuous
  optimum, per target, on the surrogate and through the simulator);
* :func:`table`, a plain table of columns (comparisons with the paper, rankings).

Certificates of robustness (notebook 07) are drawn by :mod:`nsmlib.plots.robustness`.  Every
builder returns a :class:`plotly.graph_objects.Figure` and refuses inconsistent input with
:class:`~nsmlib.errors.InputError` or :class:`~nsmlib.errors.DimensionError`.  Non-finite values
(a bound a solver did not reach) are left out of the markers and shown as ``-`` in tables.

Examples
--------
>>> from nsmlib import compute_bounds, surrogates
>>> from nsmlib.plots import bounds as bp
>>> s = surrogates.load("demo-peaks-2")
>>> b = {m: compute_bounds(s.network, s.lower, s.upper, m) for m in ("ibp", "lp")}
>>> bp.stability_by_layer(b).show()  # doctest: +SKIP
>>> bp.interval_widths(b).show()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots._style import (
    SAMPLED_COLOUR,
    STABILITY_COLOURS,
    as_vector,
    colour_at,
    finite_or_none,
    heading,
    named_bounds,
    new_figure,
    number_text,
    styled,
    table_figure,
)

__all__ = [
    "binaries_vs_time",
    "integer_vs_rounded",
    "interval_widths",
    "sampled_unstable",
    "stability_by_layer",
    "table",
]

# --------------------------------------------------------------------------------------------
# bounds
# --------------------------------------------------------------------------------------------


def sampled_unstable(pre_activations: Sequence[np.ndarray]) -> list[int]:
    """Neurons per hidden layer whose pre-activation takes both signs on the samples.

    No sound bound can make such a neuron stable, so this is a floor under every bound method's
    count of unstable ReLUs (``pre_activations`` as returned by ``network.pre_activations``; the
    last entry, the output layer, is ignored).
    """
    return [int(((a.min(axis=0) < 0) & (a.max(axis=0) > 0)).sum()) for a in pre_activations[:-1]]


def stability_by_layer(
    bounds: Any,
    floor: Sequence[int] | None = None,
    *,
    title: str | None = None,
    height: int = 420,
) -> go.Figure:
    """Stacked bars of stably active, stably inactive and unstable ReLUs, per layer and method.

    Parameters
    ----------
    bounds
        ``{method name: NetworkBounds}`` (or one :class:`~nsmlib.bounds.NetworkBounds`), on the
        same network.
    floor
        Per hidden layer, the neurons that sampled designs prove unstable (see
        :func:`sampled_unstable`): drawn as a black tick over every bar of the layer.
    title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        Three stacked ``go.Bar`` traces (active, inactive, unstable) on a two-level axis
        (layer, method), plus one marker trace for the floor.
    """
    named = named_bounds(bounds)
    n_hidden = next(iter(named.values())).num_hidden
    if floor is not None and len(floor) != n_hidden:
        raise DimensionError(f"floor has {len(floor)} entries for {n_hidden} hidden layers")
    layers, methods = [], []
    counts: dict[str, list[int]] = {k: [] for k in STABILITY_COLOURS}
    for l in range(n_hidden):
        for name, b in named.items():
            c = b.counts()[l]
            layers.append(f"layer {l}")
            methods.append(str(name))
            for k in STABILITY_COLOURS:
                counts[k].append(c[k])
    totals = ", ".join(f"{n}: {b.num_unstable}" for n, b in named.items())
    fig = new_figure(
        title=heading(title or f"ReLU stability per layer (unstable = binaries; {totals})"),
        barmode="stack",
        yaxis_title="neurons",
        height=height,
        legend={"orientation": "h", "y": -0.18},
    )
    for k, colour in STABILITY_COLOURS.items():
        fig.add_bar(
            x=[layers, methods],
            y=counts[k],
            name=k if k != "unstable" else "unstable (one binary each)",
            marker_color=colour,
            text=counts[k],
            textposition="inside",
            hovertemplate=f"%{{x}}: %{{y}} {k}<extra></extra>",
        )
    if floor is not None:
        fl = [int(floor[l]) for l in range(n_hidden) for _ in named]
        fig.add_scatter(
            x=[layers, methods],
            y=fl,
            mode="markers",
            name="unstable on samples (floor for any sound bound)",
            marker={"symbol": "line-ew", "size": 22, "line": {"width": 3, "color": SAMPLED_COLOUR}},
            hovertemplate="%{x}: %{y} proven unstable by sampling<extra></extra>",
        )
    return fig


def interval_widths(
    bounds: Any,
    pre_activations: Sequence[np.ndarray] | None = None,
    *,
    statistic: str = "mean",
    include_output: bool = True,
    log: bool = True,
    title: str | None = None,
    height: int = 400,
) -> go.Figure:
    """Width of the pre-activation intervals per layer, one bar per method.

    Parameters
    ----------
    bounds
        ``{method name: NetworkBounds}`` (or one bounds object).
    pre_activations
        Pre-activations of sample designs (``network.pre_activations(X)``): the width of the range
        they span per neuron is drawn as a black marker, the floor any sound bound lies above.
    statistic
        ``"mean"`` (mean width over the layer's neurons) or ``"sum"``.
    include_output
        Draw the output layer too (its bounds feed the big-M of objectives such as the worst
        case of :mod:`nsmlib.robustness`).
    log
        Logarithmic y axis.
    title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Bar`` per method and, with samples, one marker trace.
    """
    if statistic not in ("mean", "sum"):
        raise InputError(f"statistic must be 'mean' or 'sum', got {statistic!r}")
    named = named_bounds(bounds)
    first = next(iter(named.values()))
    n_layers = len(first.lower) if include_output else first.num_hidden
    names = [f"layer {l}" for l in range(first.num_hidden)]
    if include_output:
        names.append("output")
    reduce = np.mean if statistic == "mean" else np.sum
    fig = new_figure(
        title=heading(title or f"{statistic} interval width per layer (narrower: tighter big-M)"),
        barmode="group",
        yaxis_title=f"{statistic} width u - l",
        yaxis_type="log" if log else None,
        height=height,
    )
    for i, (name, b) in enumerate(named.items()):
        w = [float(reduce(b.upper[l] - b.lower[l])) for l in range(n_layers)]
        fig.add_bar(
            x=names,
            y=w,
            name=str(name),
            marker_color=colour_at(i),
            hovertemplate=f"{name} %{{x}}: %{{y:.4g}}<extra></extra>",
        )
    if pre_activations is not None:
        if len(pre_activations) != len(first.lower):
            raise DimensionError(
                f"{len(pre_activations)} layers of samples for {len(first.lower)} layers of bounds"
            )
        m = pre_activations[0].shape[0]
        w = [float(reduce(a.max(axis=0) - a.min(axis=0))) for a in list(pre_activations)[:n_layers]]
        fig.add_scatter(
            x=names,
            y=w,
            mode="markers",
            name=f"range on {m} sampled designs",
            marker={"symbol": "diamond", "size": 11, "color": SAMPLED_COLOUR},
            hovertemplate="sampled %{x}: %{y:.4g}<extra></extra>",
        )
    return fig


_SYMBOLS = {"optimal": "circle", "time_limit": "x", "interrupted": "x"}


def binaries_vs_time(
    rows: Sequence[Mapping[str, Any]],
    *,
    x: str = "binaries",
    y: str = "seconds",
    title: str | None = None,
    log_y: bool = False,
    height: int = 420,
) -> go.Figure:
    """One marker per solve: binaries of its MILP against its solve time, coloured by method.

    Parameters
    ----------
    rows
        One mapping per solve with ``method`` (the bound method), ``binaries``, ``seconds``,
        ``status`` and optionally ``gap``, ``objective``, ``bound`` and ``label`` (the target).
        Certified solves (``status == "optimal"``) are circles, the others crosses; a missing
        or non-finite ``y`` value is left out.
    x, y
        The keys to plot (e.g. ``y="gap"``).
    title, log_y, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Scatter`` per method, in order of first appearance.
    """
    if not rows:
        raise InputError("binaries_vs_time needs at least one solve")
    for r in rows:
        for key in ("method", x, "status"):
            if key not in r:
                raise InputError(f"every row needs {key!r}; got keys {sorted(r)}")
    methods = list(dict.fromkeys(str(r["method"]) for r in rows))
    fig = new_figure(
        title=heading(title or f"{y} against {x} (circle: certified, cross: stopped)"),
        xaxis_title=x,
        yaxis_title=y,
        yaxis_type="log" if log_y else None,
        height=height,
    )
    for i, m in enumerate(methods):
        sel = [r for r in rows if str(r["method"]) == m]
        text = [
            f"{r.get('label', '')} {r['status']}"
            + (f", gap {100 * r['gap']:.3g} %" if finite_or_none(r.get("gap")) is not None else "")
            for r in sel
        ]
        fig.add_scatter(
            x=[r[x] for r in sel],
            y=[finite_or_none(r.get(y)) for r in sel],
            mode="markers",
            name=m,
            text=text,
            marker={
                "size": 12,
                "color": colour_at(i),
                "symbol": [_SYMBOLS.get(str(r["status"]), "x") for r in sel],
                "line": {"width": 1, "color": "white"},
            },
            hovertemplate=f"{m}: %{{x}} {x}, %{{y:.3g}} {y}<br>%{{text}}<extra></extra>",
        )
    return fig


# --------------------------------------------------------------------------------------------
# discrete designs
# --------------------------------------------------------------------------------------------


def integer_vs_rounded(
    labels: Sequence[str],
    surrogate: Mapping[str, Sequence[float]],
    simulated: Mapping[str, Sequence[float]] | None = None,
    *,
    value_name: str = "L1 error",
    title: str | None = None,
    height: int | None = None,
) -> go.Figure:
    """Errors of several kinds of design per target: grouped bars, surrogate above simulator.

    Parameters
    ----------
    labels
        One label per target.
    surrogate
        Series name (e.g. ``"integer optimum"``, ``"rounded continuous"``) -> error of that
        design per target on the surrogate.
    simulated
        The same series through the simulator (the real process), in a second row.
    value_name, title, height
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Bar`` per series and row; a series keeps its colour in both rows.
    """
    names = [str(v) for v in labels]
    if not surrogate:
        raise InputError("integer_vs_rounded needs at least one series")
    rows = 2 if simulated else 1
    fig = make_subplots(
        rows=rows,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=["on the surrogate", "through the simulator"][:rows],
    )
    styled(
        fig,
        barmode="group",
        height=height or (300 + 220 * (rows - 1)),
        title=heading(title),
        legend={"orientation": "h", "y": -0.12},
    )
    series = list(surrogate)
    if simulated:
        extra = set(simulated) - set(series)
        if extra:
            raise InputError(f"simulated series {sorted(extra)} are not among the surrogate's")
    for row, data in enumerate([surrogate, simulated][:rows], start=1):
        for i, name in enumerate(series):
            if name not in data:
                continue
            v = as_vector(data[name], f"{name!r}", len(names))
            fig.add_bar(
                x=names,
                y=np.where(np.isfinite(v), v, np.nan),
                name=str(name),
                legendgroup=str(name),
                showlegend=row == 1,
                marker_color=colour_at(i),
                hovertemplate=f"{name} %{{x}}: %{{y:.4g}}<extra></extra>",
                row=row,
                col=1,
            )
        fig.update_yaxes(title_text=value_name, row=row, col=1)
    return fig


def _cell(v: Any, fmt: str) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, int | np.integer):
        return str(int(v))
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return number_text(f, fmt)


def table(
    columns: Mapping[str, Sequence[Any]],
    *,
    formats: Mapping[str, str] | None = None,
    shade: Sequence[str] | None = None,
    title: str | None = None,
    width: int | None = None,
) -> go.Figure:
    """A plain table: column name -> values (numbers formatted, non-finite shown as ``-``).

    Parameters
    ----------
    columns
        Column name -> one value per row (all the same length).
    formats
        Column name -> format spec for its numbers (default ``".4g"``).
    shade
        One fill colour per row.
    title, width
        Layout.

    Returns
    -------
    plotly.graph_objects.Figure
        One ``go.Table``.
    """
    if not columns:
        raise InputError("table needs at least one column")
    lengths = {len(v) for v in columns.values()}
    if len(lengths) != 1:
        raise DimensionError(f"columns of different lengths: {sorted(lengths)}")
    (n,) = lengths
    if shade is not None and len(shade) != n:
        raise InputError(f"{len(shade)} shades for {n} rows")
    fmts = dict(formats or {})
    cells = [[_cell(v, fmts.get(k, ".4g")) for v in vals] for k, vals in columns.items()]
    return table_figure(
        {str(k): c for k, c in zip(columns, cells, strict=True)},
        fill=[list(shade)] if shade is not None else "white",
        title=title,
        width=width,
        height=90 + 28 * n + (30 if title else 0),
        top=40 if title else 10,
    )
