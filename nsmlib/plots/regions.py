r"""Plotly figures of the linear regions of small ReLU networks, and of what the MILP sees.

A ReLU network is affine on each of its linear regions, the sets of designs that share an
activation pattern; :mod:`nsmlib.analysis.regions` finds them (exactly on a line, on a grid in
the plane).  The figures here draw them together with the objective :math:`\|F(x) - t\|_1`,
the stability of each neuron under pre-activation bounds and the big-M matrix:

* one input: :func:`plot_network_1d` (every linear piece in its own colour);
* two inputs: :func:`plot_regions_2d`, :func:`plot_objective_2d` over a
  :class:`~nsmlib.analysis.regions.RegionGrid`, and :func:`add_designs` to mark designs on them;
* bounds: :func:`plot_stability`, :func:`plot_neuron_bounds`;
* the MILP: :func:`plot_milp_matrix`.

Every function takes the library's own objects (:class:`~nsmlib.network.NetworkDefinition`,
:class:`~nsmlib.bounds.NetworkBounds`, :class:`~nsmlib.formulation.matrix.MilpMatrices`) and
returns a ``plotly.graph_objects.Figure``; the trace of a solve is drawn by
:func:`nsmlib.plots.gap.gap_trace`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.colors import qualitative
from plotly.subplots import make_subplots

from nsmlib.analysis.regions import (
    RegionGrid,
    activation_codes,
    breakpoints_1d,
    milp_column_names,
    milp_row_names,
    pattern_string,
)
from nsmlib.plots._style import (
    SAMPLED_COLOUR,
    STABILITY_COLOURS,
    TEMPLATE,
    colour_at,
    named_bounds,
)

__all__ = [
    "add_designs",
    "plot_milp_matrix",
    "plot_network_1d",
    "plot_neuron_bounds",
    "plot_objective_2d",
    "plot_regions_2d",
    "plot_stability",
]

#: colours of the regions of a 2-D grid (a shuffled cycle); 1-D pieces cycle the house palette
REGION_COLOURS: list[str] = list(qualitative.Light24) + list(qualitative.Pastel)
_BOUNDARY = "rgba(30, 30, 30, 0.85)"


# -- 1-D -----------------------------------------------------------------------------------
def plot_network_1d(
    network,
    lower: float,
    upper: float,
    output: int = 0,
    preactivations: bool = True,
    title: str | None = None,
) -> go.Figure:
    """:math:`F(x)` of a one-input network, each linear piece in its own colour.

    The curves are exact: every plotted function is affine between consecutive breakpoints
    (:func:`~nsmlib.analysis.regions.breakpoints_1d`), so a polyline through them is the
    function itself.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition` with one input.
    lower, upper
        The interval drawn.
    output
        Which output of the network to draw.
    preactivations
        Add one panel per ReLU layer with its pre-activations :math:`a^l_j(x)` and the zero line
        they cross at the breakpoints.
    title
        Figure title (default: the network's description).
    """
    bps = breakpoints_1d(network, lower, upper)
    xs = np.concatenate([[lower], bps, [upper]])
    pre = network.pre_activations(xs[:, None])
    y = pre[-1][:, output]
    mids = 0.5 * (xs[:-1] + xs[1:])
    codes = activation_codes(network, mids[:, None])
    sizes = network.hidden_sizes
    n_rows = 1 + (len(sizes) if preactivations else 0)
    names = [f"F(x)[{output}]"] + [f"pre-activations, layer {l}" for l in range(n_rows - 1)]
    heights = [0.5] + [0.5 / max(n_rows - 1, 1)] * (n_rows - 1)
    fig = make_subplots(
        rows=n_rows,
        cols=1,
        shared_xaxes=True,
        subplot_titles=names,
        row_heights=heights,
        vertical_spacing=0.08,
    )
    _add_pieces(fig, network, xs, y, bps, codes, output)
    _add_preactivations(fig, xs, pre, sizes, n_rows - 1)
    for b in bps:
        fig.add_vline(x=b, line={"color": "grey", "width": 1, "dash": "dot"}, row="all", col=1)
    fig.update_xaxes(title_text="x", row=n_rows, col=1)
    fig.update_layout(
        title=title or f"{network.name}: {network.describe()}, {len(xs) - 1} linear pieces",
        height=300 + 180 * (n_rows - 1),
        template=TEMPLATE,
    )
    return fig


def _add_pieces(
    fig: go.Figure,
    network,
    xs: np.ndarray,
    y: np.ndarray,
    bps: np.ndarray,
    codes: np.ndarray,
    output: int,
) -> None:
    """Top panel: each linear piece of :math:`F` in its colour (and its interval shaded in
    every panel), with the breakpoints as markers."""
    sizes = network.hidden_sizes
    for i in range(len(xs) - 1):
        colour = colour_at(i)
        fig.add_vrect(
            x0=xs[i], x1=xs[i + 1], fillcolor=colour, opacity=0.08, line_width=0, row="all", col=1
        )
        pat = pattern_string(codes[i], sizes)
        fig.add_trace(
            go.Scatter(
                x=xs[i : i + 2],
                y=y[i : i + 2],
                mode="lines",
                line={"color": colour, "width": 4},
                name=f"piece {i}",
                legendgroup="pieces",
                showlegend=False,
                hovertemplate=f"piece {i}<br>pattern {pat}<br>x=%{{x:.4g}}<br>F=%{{y:.4g}}"
                "<extra></extra>",
            ),
            row=1,
            col=1,
        )
    fig.add_trace(
        go.Scatter(
            x=bps,
            y=network.forward(bps[:, None])[:, output] if bps.size else [],
            mode="markers",
            marker={"color": "black", "size": 8, "symbol": "diamond"},
            name="breakpoints",
            hovertemplate="breakpoint x=%{x:.5g}<extra></extra>",
        ),
        row=1,
        col=1,
    )


def _add_preactivations(
    fig: go.Figure, xs: np.ndarray, pre: list[np.ndarray], sizes, n_layers: int
) -> None:
    """One panel per ReLU layer below the top one: its pre-activations and the zero line."""
    for l in range(n_layers):
        for j in range(sizes[l]):
            fig.add_trace(
                go.Scatter(
                    x=xs,
                    y=pre[l][:, j],
                    mode="lines",
                    name=f"a[{l}][{j}]",
                    legendgroup=f"layer{l}",
                    hovertemplate=f"a[{l}][{j}]" + " = %{y:.4g}<extra></extra>",
                ),
                row=l + 2,
                col=1,
            )
        fig.add_hline(y=0.0, line={"color": "black", "width": 1}, row=l + 2, col=1)


# -- 2-D -----------------------------------------------------------------------------------
def _boundary_trace(grid: RegionGrid, colour: str = _BOUNDARY) -> go.Heatmap:
    mask = np.where(grid.boundaries(), 1.0, np.nan)
    return go.Heatmap(
        x=grid.x,
        y=grid.y,
        z=mask,
        colorscale=[[0, colour], [1, colour]],
        showscale=False,
        hoverinfo="skip",
        name="region boundaries",
    )


def plot_regions_2d(
    grid: RegionGrid, boundaries: bool = True, title: str | None = None
) -> go.Figure:
    """The linear regions of a two-input network, one colour per activation pattern.

    Parameters
    ----------
    grid
        From :func:`~nsmlib.analysis.regions.region_grid`.
    boundaries
        Darken the cells where the pattern changes.
    title
        Figure title.
    """
    n = len(REGION_COLOURS)
    perm = np.random.default_rng(0).permutation(max(grid.num_regions, n))[: grid.num_regions]
    colour_of = perm % n  # a fixed shuffle, so that neighbouring patterns rarely share a colour
    scale = []
    for i, c in enumerate(REGION_COLOURS):
        scale += [[i / n, c], [(i + 1) / n, c]]
    strings = np.array(grid.region_strings(), dtype=object)
    fig = go.Figure(
        go.Heatmap(
            x=grid.x,
            y=grid.y,
            z=colour_of[grid.labels],
            zmin=-0.5,
            zmax=n - 0.5,
            colorscale=scale,
            showscale=False,
            customdata=grid.labels,
            text=strings[grid.labels],
            hovertemplate="x0=%{x:.3f}<br>x1=%{y:.3f}<br>region %{customdata}<br>"
            "pattern %{text}<extra></extra>",
        )
    )
    if boundaries:
        fig.add_trace(_boundary_trace(grid))
    fig.update_layout(
        title=title or f"{grid.num_regions} linear regions on a {grid.x.size}² grid",
        xaxis_title="x0",
        yaxis_title="x1",
        width=620,
        height=560,
        template=TEMPLATE,
    )
    fig.update_yaxes(scaleanchor="x", scaleratio=1, constrain="domain")
    fig.update_xaxes(constrain="domain")
    return fig


def plot_objective_2d(
    grid: RegionGrid,
    target: np.ndarray,
    boundaries: bool = True,
    ncontours: int = 15,
    cap_quantile: float | None = 0.6,
    title: str | None = None,
) -> go.Figure:
    r""":math:`\|F(x) - t\|_1` over the grid with its level sets and the region boundaries.

    The objective is piecewise linear with the same pieces as :math:`F` (refined where an
    output crosses its target), so its contour lines bend only on region boundaries.

    Parameters
    ----------
    grid
        From :func:`~nsmlib.analysis.regions.region_grid`.
    target
        The target :math:`t`.
    boundaries
        Overlay the region boundaries.
    ncontours
        Number of level sets drawn.
    cap_quantile
        Saturate the colours (and stop the level sets) at this quantile of the objective, so
        that the valley around the minimum is resolved; ``None`` uses the full range.
    title
        Figure title.
    """
    obj = grid.objective(target)
    lo = float(obj.min())
    hi = float(np.quantile(obj, cap_quantile)) if cap_quantile is not None else float(obj.max())
    hi = max(hi, lo + 1e-12)
    fig = go.Figure(
        go.Heatmap(
            x=grid.x,
            y=grid.y,
            z=obj,
            zmin=lo,
            zmax=hi,
            colorscale="Viridis",
            colorbar={"title": {"text": "‖F(x) − t‖₁"}},
            hovertemplate="x0=%{x:.3f}<br>x1=%{y:.3f}<br>objective %{z:.4g}<extra></extra>",
            name="objective",
        )
    )
    if boundaries:  # heatmaps are drawn below contours: boundaries go between the two
        fig.add_trace(_boundary_trace(grid, "rgba(255, 255, 255, 0.45)"))
    fig.add_trace(
        go.Contour(
            x=grid.x,
            y=grid.y,
            z=obj,
            autocontour=False,
            contours={"coloring": "none", "start": lo, "end": hi, "size": (hi - lo) / ncontours},
            line={"width": 1, "color": "rgba(0, 0, 0, 0.6)"},
            showscale=False,
            hoverinfo="skip",
            name="level sets",
            showlegend=False,
        )
    )
    fig.update_layout(
        title=title or f"objective ‖F(x) − t‖₁, grid minimum {obj.min():.4g}",
        xaxis_title="x0",
        yaxis_title="x1",
        width=680,
        height=560,
        template=TEMPLATE,
        legend={"orientation": "h", "y": -0.15},
    )
    fig.update_yaxes(scaleanchor="x", scaleratio=1, constrain="domain")
    fig.update_xaxes(constrain="domain")
    return fig


def add_designs(
    fig: go.Figure,
    designs: Mapping[str, Sequence[float]],
    symbols: Sequence[str] = ("star", "x", "circle", "diamond", "square"),
    colours: Sequence[str] = ("gold", "white", "deepskyblue", "orange", "magenta"),
    size: int = 18,
) -> go.Figure:
    """Mark two-input designs on a 2-D figure, one legend entry each.

    Parameters
    ----------
    fig
        A figure from :func:`plot_regions_2d` or :func:`plot_objective_2d`.
    designs
        ``{name: (x0, x1)}``.
    symbols, colours
        Marker symbols and fill colours, cycled.
    size
        Size of the first marker; each next one is a little smaller, so that markers on the
        same spot stay visible.
    """
    for i, (name, x) in enumerate(designs.items()):
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        fig.add_trace(
            go.Scatter(
                x=[x[0]],
                y=[x[1]],
                mode="markers",
                name=name,
                marker={
                    "symbol": symbols[i % len(symbols)],
                    "size": max(size - 5 * i, 7),
                    "color": colours[i % len(colours)],
                    "line": {"color": "black", "width": 2},
                },
                hovertemplate=f"{name}<br>x0=%{{x:.5f}}<br>x1=%{{y:.5f}}<extra></extra>",
            )
        )
    fig.update_layout(showlegend=True)
    return fig


# -- bounds and stability ------------------------------------------------------------------
def plot_stability(bounds, title: str | None = None) -> go.Figure:
    """Stacked bars: stably active, stably inactive and unstable ReLUs per layer.

    Parameters
    ----------
    bounds
        A :class:`~nsmlib.bounds.NetworkBounds`, or ``{name: NetworkBounds}`` to compare
        methods side by side.
    title
        Figure title.
    """
    named = named_bounds(bounds)
    methods, layers, counts = [], [], {k: [] for k in STABILITY_COLOURS}
    for name, b in named.items():
        for l, c in enumerate(b.counts()):
            methods.append(name)
            layers.append(f"layer {l}")
            for k in STABILITY_COLOURS:
                counts[k].append(c[k])
    fig = go.Figure(
        [
            go.Bar(
                x=[methods, layers],
                y=counts[k],
                name=k,
                marker_color=colour,
                text=counts[k],
                textposition="inside",
            )
            for k, colour in STABILITY_COLOURS.items()
        ]
    )
    totals = ", ".join(f"{n}: {b.num_unstable} unstable" for n, b in named.items())
    fig.update_layout(
        barmode="stack",
        title=title or f"ReLU stability ({totals})",
        yaxis_title="neurons",
        template=TEMPLATE,
        height=380,
    )
    return fig


def plot_neuron_bounds(
    bounds,
    network=None,
    samples: np.ndarray | None = None,
    title: str | None = None,
) -> go.Figure:
    """Every hidden neuron's pre-activation interval, per bound method, against zero.

    An interval that contains zero is an unstable ReLU (one binary in the MILP); one above zero
    is stably active, one below stably inactive.

    Parameters
    ----------
    bounds
        A :class:`~nsmlib.bounds.NetworkBounds`, or ``{name: NetworkBounds}``.
    network, samples
        With both, add the range the pre-activations actually take on the sample designs
        ``(m, n)``: every sound bound must contain it.
    title
        Figure title.
    """
    named = named_bounds(bounds)
    first = next(iter(named.values()))
    n_hidden = first.num_hidden
    labels = [f"L{l}·n{j}" for l in range(n_hidden) for j in range(first.lower[l].size)]
    fig = go.Figure()
    for name, b in named.items():
        lo = np.concatenate(b.lower[:n_hidden])
        up = np.concatenate(b.upper[:n_hidden])
        state = np.where(lo >= 0, "active", np.where(up <= 0, "inactive", "unstable"))
        fig.add_trace(
            go.Bar(
                x=labels,
                y=up - lo,
                base=lo,
                name=name,
                customdata=np.column_stack([lo, up]),
                text=state,
                textposition="none",
                hovertemplate=name + " %{x}: [%{customdata[0]:.4g}, %{customdata[1]:.4g}] "
                "%{text}<extra></extra>",
            )
        )
    if network is not None and samples is not None:
        pre = network.pre_activations(samples)[:n_hidden]
        lo = np.concatenate([a.min(axis=0) for a in pre])
        up = np.concatenate([a.max(axis=0) for a in pre])
        fig.add_trace(
            go.Bar(
                x=labels,
                y=up - lo,
                base=lo,
                name=f"sampled range ({samples.shape[0]} designs)",
                marker_color=SAMPLED_COLOUR,
                customdata=np.column_stack([lo, up]),
                hovertemplate="sampled %{x}: [%{customdata[0]:.4g}, %{customdata[1]:.4g}]"
                "<extra></extra>",
            )
        )
    fig.add_hline(y=0.0, line={"color": "black", "width": 1.5})
    fig.update_layout(
        barmode="group",
        title=title or "pre-activation bounds per neuron (zero inside: unstable)",
        yaxis_title="pre-activation a",
        template=TEMPLATE,
        height=420,
    )
    return fig


# -- the MILP ------------------------------------------------------------------------------
def _fmt(v: float) -> str:
    return "∞" if v == np.inf else "−∞" if v == -np.inf else f"{v:.3g}"


def plot_milp_matrix(milp, title: str | None = None, max_text_cells: int = 800) -> go.Figure:
    """The constraint matrix of a small MILP, one named row per constraint, zeros blank.

    Hovering a cell shows the row's bounds ``row_lower <= A_r . col <= row_upper``; binary
    columns are marked ``∈{0,1}`` on the axis.

    Parameters
    ----------
    milp
        A :class:`~nsmlib.formulation.matrix.MilpMatrices` (keep it small: it is drawn dense).
    title
        Figure title.
    max_text_cells
        Write the coefficients into the cells when the matrix has at most this many.
    """
    A = milp.A.toarray()
    z = np.where(A != 0.0, A, np.nan)
    cols = [
        n + (" ∈{0,1}" if milp.integrality[i] else "")
        for i, n in enumerate(milp_column_names(milp))
    ]
    rows = [
        f"{n}: {_fmt(lo)} ≤ · ≤ {_fmt(up)}"
        for n, lo, up in zip(milp_row_names(milp), milp.row_lower, milp.row_upper, strict=True)
    ]
    text = np.where(np.isnan(z), "", np.vectorize(lambda v: f"{v:.2g}")(A))
    vmax = float(np.nanmax(np.abs(z))) if np.isfinite(z).any() else 1.0
    fig = go.Figure(
        go.Heatmap(
            z=z,
            x=cols,
            y=rows,
            colorscale="RdBu",
            zmid=0.0,
            zmin=-vmax,
            zmax=vmax,
            text=text,
            texttemplate="%{text}" if A.size <= max_text_cells else None,
            hovertemplate="%{y}<br>column %{x}: %{z:.4g}<extra></extra>",
            colorbar={"title": {"text": "coefficient"}},
        )
    )
    fig.update_yaxes(autorange="reversed", tickfont={"size": 10})
    fig.update_xaxes(side="top", tickangle=-45, tickfont={"size": 10})
    fig.update_layout(
        title=title
        or f"big-M MILP: {milp.num_rows} rows, {milp.num_cols} columns, "
        f"{milp.num_binaries} binaries",
        height=max(400, 24 * milp.num_rows + 200),
        width=max(600, 48 * milp.num_cols + 380),
        template=TEMPLATE,
        margin={"t": 160},
    )
    return fig
