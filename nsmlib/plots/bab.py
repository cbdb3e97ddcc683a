r"""Plotly figures of a branch-and-bound search (:mod:`nsmlib.bab`).

- :func:`plot_tree`: the search tree, one marker per box, by depth, coloured by what became of
  the box (branched, pruned, a linear piece solved by LP, ...);
- :func:`plot_boxes_2d`: the leaf boxes of a two-input search over the objective
  :math:`\|F(x) - t\|_1` or over the network's linear regions (:mod:`nsmlib.plots.regions`);
- :func:`plot_unstable_by_depth`: how many ReLUs stay unstable as the boxes shrink;
- :func:`plot_bab_progress`: incumbent and bound against time
  (:func:`nsmlib.plots.gap.gap_trace`) with the node count.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from nsmlib.errors import DimensionError
from nsmlib.plots._style import TEMPLATE, trace_points
from nsmlib.plots._widget import figure_widget
from nsmlib.plots.gap import gap_trace

STATUS_COLOURS = {
    "branched": "#7f7f7f",
    "pruned": "#2ca02c",
    "piece": "#1f77b4",
    "point": "#9467bd",
    "infeasible": "#8c564b",
    "open": "#d62728",
}

__all__ = [
    "STATUS_COLOURS",
    "plot_bab_progress",
    "plot_boxes_2d",
    "plot_tree",
    "plot_unstable_by_depth",
    "tree_layout",
]


def node_hover_text(node) -> str:
    """The hover text of a branch-and-bound node: status, depth, bound, best value, box, split."""
    box = ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(node.lower, node.upper, strict=True))
    split = "" if node.split_dim < 0 else f"<br>split x{node.split_dim} at {node.split_value:.4g}"
    return (
        f"node {node.id} ({node.status}), depth {node.depth}<br>bound {node.bound:.6g}"
        f"<br>best {node.best_value:.6g}<br>unstable ReLUs {node.unstable}<br>box {box}{split}"
    )


def tree_layout(tree, max_nodes: int = 500) -> dict[int, tuple[float, int]]:
    """``{id: (x, depth)}`` for the first ``max_nodes`` nodes: leaves one unit apart in
    depth-first order, each parent centred over its children."""
    keep = {n.id for n in tree.nodes[:max_nodes]}
    kids: dict[int, list[int]] = {}
    for n in tree.nodes[:max_nodes]:
        kids.setdefault(n.parent, []).append(n.id)
    pos: dict[int, tuple[float, int]] = {}
    nxt = 0.0
    roots = [n.id for n in tree.nodes[:max_nodes] if n.parent not in keep]
    stack = [(r, False) for r in reversed(roots)]
    while stack:
        i, done = stack.pop()
        children = kids.get(i, [])
        if not children:
            pos[i] = (nxt, tree.nodes[i].depth)
            nxt += 1.0
        elif done:
            xs = [pos[c][0] for c in children]
            pos[i] = (0.5 * (min(xs) + max(xs)), tree.nodes[i].depth)
        else:
            stack.append((i, True))
            stack.extend((c, False) for c in reversed(children))
    return pos


def plot_tree(tree, max_nodes: int = 500, title: str | None = None) -> go.Figure:
    """The search tree (its first ``max_nodes`` nodes), depth downwards.

    Parameters
    ----------
    tree
        A :class:`~nsmlib.bab.tree.Tree`.
    max_nodes
        Nodes drawn (by id: the first boxes bounded, a connected top of the tree).
    title
        Figure title.
    """
    pos = tree_layout(tree, max_nodes)
    ex, ey = [], []
    for i, (x, d) in pos.items():
        p = tree.nodes[i].parent
        if p in pos:
            ex += [pos[p][0], x, None]
            ey += [-pos[p][1], -d, None]
    fig = go.Figure(
        go.Scatter(
            x=ex,
            y=ey,
            mode="lines",
            line={"color": "#bbbbbb", "width": 1},
            hoverinfo="skip",
            showlegend=False,
        )  # fmt: skip
    )
    for status, colour in STATUS_COLOURS.items():
        ids = [i for i in pos if tree.nodes[i].status == status]
        if not ids:
            continue
        fig.add_trace(
            go.Scatter(
                x=[pos[i][0] for i in ids],
                y=[-pos[i][1] for i in ids],
                mode="markers",
                marker={"color": colour, "size": 7},
                name=f"{status} ({len(ids)})",
                text=[node_hover_text(tree.nodes[i]) for i in ids],
                hovertemplate="%{text}<extra></extra>",
            )
        )
    shown = len(pos)
    fig.update_layout(
        title=title or f"branch-and-bound tree ({shown} of {len(tree)} nodes)",
        xaxis={"visible": False},
        yaxis_title="depth",
        template=TEMPLATE,
        height=480,
        legend={"orientation": "h", "y": -0.1},
    )
    fig.update_yaxes(tickvals=sorted({-d for _, d in pos.values()}),
                     ticktext=[str(-v) for v in sorted({-d for _, d in pos.values()})])  # fmt: skip
    return fig


def plot_boxes_2d(
    tree,
    network,
    target,
    lower,
    upper,
    background: str = "objective",
    resolution: int = 160,
    max_boxes: int = 5000,
    title: str | None = None,
) -> go.Figure:
    """The leaf boxes of a two-input search drawn over the objective or the linear regions.

    Parameters
    ----------
    tree
        A :class:`~nsmlib.bab.tree.Tree` of a search on ``network`` (first target).
    network, target, lower, upper
        The problem searched.
    background
        ``"objective"`` (:func:`~nsmlib.plots.regions.plot_objective_2d`) or ``"regions"``
        (:func:`~nsmlib.plots.regions.plot_regions_2d`).
    resolution
        Grid cells per side of the background.
    max_boxes
        Leaves drawn at most.
    """
    from nsmlib.analysis.regions import region_grid
    from nsmlib.plots.regions import plot_objective_2d, plot_regions_2d

    if network.input_size != 2:
        raise DimensionError(
            f"plot_boxes_2d needs two inputs, the network has {network.input_size}"
        )
    grid = region_grid(network, lower, upper, resolution)
    if background == "regions":
        fig = plot_regions_2d(grid)
    else:
        fig = plot_objective_2d(grid, np.asarray(target, dtype=float).reshape(-1))
    leaves = [n for n in tree.leaves() if n.target == 0][:max_boxes]
    for status, colour in STATUS_COLOURS.items():
        xs, ys = [], []
        for n in leaves:
            if n.status != status:
                continue
            (a, c), (b, d) = n.lower, n.upper
            xs += [a, b, b, a, a, None]
            ys += [c, c, d, d, c, None]
        if xs:
            count = sum(n.status == status for n in leaves)
            fig.add_trace(
                go.Scatter(
                    x=xs,
                    y=ys,
                    mode="lines",
                    line={"color": colour, "width": 1},
                    name=f"{status} boxes ({count})",
                    hoverinfo="skip",
                )  # fmt: skip
            )
    best = [n for n in leaves if n.best_x is not None]
    if best:
        b = min(best, key=lambda n: n.best_value)
        fig.add_trace(
            go.Scatter(
                x=[b.best_x[0]],
                y=[b.best_x[1]],
                mode="markers",
                name="best design",
                marker={
                    "symbol": "star",
                    "size": 14,
                    "color": "white",
                    "line": {"color": "black", "width": 1},
                },
            )  # fmt: skip
        )
    fig.update_layout(title=title or f"{len(leaves)} leaf boxes of the search")
    return fig


def plot_unstable_by_depth(tree, title: str | None = None) -> go.Figure:
    """Unstable ReLUs of each bounded box against its depth (one box plot per depth)."""
    nodes = [n for n in tree.nodes if n.status not in ("point",)]
    depth = np.array([n.depth for n in nodes])
    unstable = np.array([n.unstable for n in nodes])
    fig = go.Figure(
        go.Box(x=depth, y=unstable, name="unstable ReLUs", boxpoints=False, marker_color="#d62728")
    )
    if depth.size:
        levels = np.unique(depth)
        fig.add_trace(
            go.Scatter(
                x=levels,
                y=[float(np.median(unstable[depth == d])) for d in levels],
                mode="lines",
                name="median",
                line={"color": "black"},
            )  # fmt: skip
        )
    fig.update_layout(
        title=title or "unstable ReLUs as the boxes shrink",
        xaxis_title="depth (each level halves one input's width)",
        yaxis_title="unstable ReLUs",
        template=TEMPLATE,
        height=380,
    )
    return fig


def plot_bab_progress(trace, title: str | None = None) -> go.Figure:
    """Incumbent and certified bound against seconds, with the node count on a second axis."""
    fig = gap_trace(trace, title=title)
    pts = trace_points(trace)
    if pts:
        fig.add_trace(
            go.Scatter(
                x=[p.seconds for p in pts],
                y=[p.nodes for p in pts],
                name="nodes",
                mode="lines",
                line={"color": "#7f7f7f", "dash": "dot"},
                yaxis="y2",
            )  # fmt: skip
        )
        fig.update_layout(yaxis2={"title": "nodes", "overlaying": "y", "side": "right"})
    return fig


# ----------------------------------------------------------------------------------------------
# stepping through a recorded search (App 4, :mod:`nsmlib.apps.explorer`)
# ----------------------------------------------------------------------------------------------
def tree_steps(tree, max_nodes: int | None = None) -> list[int]:
    """The last node id of each step of the search, in processing order.

    Step 0 bounds the root; each later step is one branching: the two children of a box,
    created and bounded together (ids are the processing order, :mod:`nsmlib.bab.search`).
    Node ids ``0 .. tree_steps(tree)[k]`` are what the search had bounded after step ``k``.

    Parameters
    ----------
    tree
        A :class:`~nsmlib.bab.tree.Tree`.
    max_nodes
        Consider the first ``max_nodes`` nodes only (a sibling group cut by it is dropped).
    """
    nodes = tree.nodes
    n = len(nodes) if max_nodes is None else min(len(nodes), int(max_nodes))
    ends: list[int] = []
    for i in range(n):
        p = nodes[i].parent
        if ends and p >= 0 and nodes[i - 1].parent == p:
            ends[-1] = i
        else:
            ends.append(i)
    if n < len(nodes) and ends and n > 0 and nodes[n].parent >= 0:
        if nodes[n].parent == nodes[n - 1].parent:  # the last group is cut: drop it
            ends.pop()
    return ends


def statuses_at(tree, upto: int) -> list[str]:
    """What the search knew of nodes ``0 .. upto`` once it had bounded node ``upto``.

    A node with a child among them is ``branched``; one the search branched only later is
    ``open`` (waiting in the queue); every other node shows its final status (a box shown
    ``pruned`` may have been pruned only later, when a better incumbent arrived).
    """
    upto = min(int(upto), len(tree) - 1)
    nodes = tree.nodes[: upto + 1]
    has_kid = np.zeros(len(nodes), dtype=bool)
    for n in nodes:
        if n.parent >= 0:
            has_kid[n.parent] = True
    return [
        "branched" if has_kid[i] else ("open" if n.status == "branched" else n.status)
        for i, n in enumerate(nodes)
    ]


def tree_step_data(tree, pos: dict[int, tuple[float, int]], upto: int) -> dict:
    """Marker and edge data of the tree drawn up to node ``upto`` (see :func:`tree_layout`).

    Returns
    -------
    dict
        ``ids``, ``x``, ``y`` (minus the depth), ``status``, ``colour`` and ``text`` (hover) of
        the nodes ``<= upto`` that ``pos`` places, and ``edge_x`` / ``edge_y`` (``None``
        separated) of the edges between them.
    """
    status = statuses_at(tree, upto) if len(tree) else []
    ids = [i for i in range(len(status)) if i in pos]
    ex: list[float | None] = []
    ey: list[float | None] = []
    for i in ids:
        p = tree.nodes[i].parent
        if p in pos:
            ex += [pos[p][0], pos[i][0], None]
            ey += [-pos[p][1], -pos[i][1], None]
    return {
        "ids": ids,
        "x": [pos[i][0] for i in ids],
        "y": [-pos[i][1] for i in ids],
        "status": [status[i] for i in ids],
        "colour": [STATUS_COLOURS[status[i]] for i in ids],
        "text": [
            node_hover_text(tree.nodes[i]).replace(tree.nodes[i].status, status[i], 1) for i in ids
        ],  # fmt: skip
        "edge_x": ex,
        "edge_y": ey,
    }


def box_outline(lower, upper, dims: tuple[int, int] = (0, 1)) -> tuple[list, list]:
    """The closed outline ``(xs, ys)`` of a box in the plane of inputs ``dims``."""
    a, b = float(lower[dims[0]]), float(upper[dims[0]])
    c, d = float(lower[dims[1]]), float(upper[dims[1]])
    return [a, b, b, a, a], [c, c, d, d, c]


def boxes_at(tree, upto: int, dims: tuple[int, int] = (0, 1)) -> dict[str, tuple[list, list]]:
    """Outlines of the boxes that partition the design box once node ``upto`` is bounded.

    Returns
    -------
    dict
        status (as of that step, :func:`statuses_at`) -> ``(xs, ys)``, ``None`` separated, of
        the nodes ``<= upto`` without a child among them: together they cover the design box.
    """
    status = statuses_at(tree, upto) if len(tree) else []
    out: dict[str, tuple[list, list]] = {}
    for i, st in enumerate(status):
        if st == "branched":
            continue
        n = tree.nodes[i]
        xs, ys = box_outline(n.lower, n.upper, dims)
        bx, by = out.setdefault(st, ([], []))
        bx += [*xs, None]
        by += [*ys, None]
    return out


#: panels of :func:`explorer_dashboard`: name -> (xaxis, yaxis, annotation index)
EXPLORER_PANELS = {"tree": ("xaxis", "yaxis", 0), "progress": ("xaxis2", "yaxis2", 1),
                   "boxes": ("xaxis3", "yaxis3", 2)}  # fmt: skip


#: the colour bar of the boxes panel's objective (shown under a two-input search): right of
#: the panel, below the legend
OBJECTIVE_COLORBAR = {
    "title": {"text": "‖F(x) − t‖₁", "side": "right"},
    "x": 1.02, "xanchor": "left", "y": 0.0, "yanchor": "bottom", "len": 0.46,
    "thickness": 14,
}  # fmt: skip


def explorer_dashboard(widget: bool = False, width: int = 1220, height: int = 900) -> go.Figure:
    """The empty figure of App 4: the tree on top, progress and boxes below.

    Traces (by name): ``edges``, ``nodes`` (one marker per box, colour by status,
    ``customdata`` the node id), ``step`` (the boxes of the current step), ``selected``, one
    legend entry per status, ``incumbent``, ``bound`` and ``now`` (the time of the current
    step) in the progress panel; ``objective`` (a two-input surrogate's objective),
    ``<status> boxes`` (the partition at the current step), ``design box`` (the whole box,
    per input for more than two inputs), ``selected box`` and ``best design`` in the boxes
    panel.
    """
    from plotly.subplots import make_subplots

    fig = make_subplots(
        rows=2,
        cols=2,
        specs=[[{"colspan": 2}, None], [{}, {}]],
        row_heights=[0.52, 0.48],
        vertical_spacing=0.1,
        horizontal_spacing=0.12,
        subplot_titles=("search tree", "incumbent and bound", "boxes"),
    )
    if widget:
        fig = figure_widget(fig)
    _add_tree_panel(fig)
    _add_progress_panel(fig)
    _add_boxes_panel(fig)
    fig.update_layout(
        template=TEMPLATE,
        width=width,
        height=height,
        hovermode="closest",
        clickmode="event",
        margin={"l": 60, "r": 150, "t": 50, "b": 50},
        # right of the tree, off its nodes (the colour bar sits right of the boxes below)
        legend={
            "orientation": "v",
            "x": 1.02,
            "xanchor": "left",
            "y": 1.0,
            "yanchor": "top",
            "title": {"text": "box status"},
        },
        showlegend=True,
    )
    fig.update_xaxes(visible=False, row=1, col=1)
    fig.update_yaxes(title_text="depth", row=1, col=1)
    fig.update_xaxes(title_text="seconds", row=2, col=1)
    fig.update_yaxes(title_text="‖F(x) − t‖₁", row=2, col=1)
    return fig


def _add_tree_panel(fig: go.Figure) -> None:
    """The search tree's empty traces (top row), and one legend entry per box status."""
    tree_traces = [
        go.Scatter(name="edges", x=[], y=[], mode="lines", hoverinfo="skip",
                   line={"color": "#bbbbbb", "width": 1}, showlegend=False),
        go.Scatter(name="nodes", x=[], y=[], mode="markers", customdata=[], text=[],
                   marker={"size": 8, "color": []}, hovertemplate="%{text}<extra></extra>",
                   showlegend=False),
        go.Scatter(name="step", x=[], y=[], mode="markers", hoverinfo="skip",
                   marker={"size": 15, "color": "rgba(0,0,0,0)",
                           "line": {"color": "#ff7f0e", "width": 3}}, showlegend=False),
        go.Scatter(name="selected", x=[], y=[], mode="markers", hoverinfo="skip",
                   marker={"size": 18, "symbol": "circle-open", "color": "black",
                           "line": {"width": 3}}, showlegend=False),
    ]  # fmt: skip
    for tr in tree_traces:
        fig.add_trace(tr, row=1, col=1)
    for status, colour in STATUS_COLOURS.items():
        fig.add_trace(
            go.Scatter(name=status, x=[None], y=[None], mode="markers", legendgroup="status",
                       marker={"color": colour, "size": 8}),
            row=1, col=1,
        )  # fmt: skip


def _add_progress_panel(fig: go.Figure) -> None:
    """The empty incumbent, bound and current-step traces (bottom left)."""
    progress = [
        go.Scatter(name="incumbent", x=[], y=[], mode="lines", line={"shape": "hv",
                   "color": "#1f77b4"}, showlegend=False),
        go.Scatter(name="bound", x=[], y=[], mode="lines", line={"shape": "hv",
                   "color": "#d62728", "dash": "dash"}, showlegend=False),
        go.Scatter(name="now", x=[], y=[], mode="lines", hoverinfo="skip",
                   line={"color": "#ff7f0e", "width": 2}, showlegend=False),
    ]  # fmt: skip
    for tr in progress:
        fig.add_trace(tr, row=2, col=1)


def _add_boxes_panel(fig: go.Figure) -> None:
    """The boxes panel's empty traces (bottom right): the objective's heat map, the design
    box, the partition by status, the selected box and the best design."""
    fig.add_trace(
        go.Heatmap(name="objective", x=[], y=[], z=[], colorscale="Viridis", showscale=False,
                   colorbar=OBJECTIVE_COLORBAR,
                   hovertemplate="x0=%{x:.3f}<br>x1=%{y:.3f}<br>objective %{z:.4g}<extra></extra>"),
        row=2, col=2,
    )  # fmt: skip
    fig.add_trace(
        go.Scatter(name="design box", x=[], y=[], mode="lines", hoverinfo="skip",
                   line={"color": "#cccccc", "width": 6}, showlegend=False),
        row=2, col=2,
    )  # fmt: skip
    for status, colour in STATUS_COLOURS.items():
        fig.add_trace(
            go.Scatter(name=f"{status} boxes", x=[], y=[], mode="lines", hoverinfo="skip",
                       line={"color": colour, "width": 1}, showlegend=False),
            row=2, col=2,
        )  # fmt: skip
    fig.add_trace(
        go.Scatter(name="selected box", x=[], y=[], mode="lines", hoverinfo="skip",
                   fill="toself", fillcolor="rgba(255,127,14,0.25)",
                   line={"color": "#ff7f0e", "width": 3}, showlegend=False),
        row=2, col=2,
    )  # fmt: skip
    fig.add_trace(
        go.Scatter(name="best design", x=[], y=[], mode="markers", showlegend=False,
                   marker={"symbol": "star", "size": 14, "color": "white",
                           "line": {"color": "black", "width": 1}}),
        row=2, col=2,
    )  # fmt: skip
