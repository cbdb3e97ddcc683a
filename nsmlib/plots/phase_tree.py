r"""Plotly figures of the branch-and-bound over ReLU phases (:mod:`nsmlib.bab.phases`), and
of it beside the input-splitting search (:mod:`nsmlib.bab`).

- :func:`plot_phase_tree`: the phase tree, one marker per node (an LP), by depth, coloured by
  what became of it; each edge is the phase its child fixed, :math:`z_{l,j} = 0` or :math:`1`;
- :func:`plot_trees_side_by_side`: the phase tree and an input-box tree in one figure, with
  their node counts;
- :func:`plot_bound_vs_nodes`: incumbent and certified bound against the number of nodes, for
  any number of searches (their :class:`~nsmlib.result.TracePoint` lists carry node counts);
- :func:`plot_relaxation`: one unstable neuron's triangle relaxation, the point where an LP sits
  in it, and the two lines its phases leave;
- :func:`plot_node_counts`: node counts of several searches against a size (width, unstable
  ReLUs, inputs).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import plotly.graph_objects as go

from nsmlib.plots._style import OBJECTIVE_TITLE, TEMPLATE, colour_at, trace_points
from nsmlib.plots.bab import STATUS_COLOURS, node_hover_text, tree_layout

PHASE_COLOURS = {
    "branched": STATUS_COLOURS["branched"],
    "pruned": STATUS_COLOURS["pruned"],
    "solved": STATUS_COLOURS["piece"],
    "infeasible": STATUS_COLOURS["infeasible"],
    "open": STATUS_COLOURS["open"],
}
"""Marker colour per status of a phase node (``solved`` as the input search's ``piece``: in
both the node's LP is exact)."""

EDGE_LABELS = 80
"""Trees of at most this many drawn nodes get the fixed phase written on each edge."""

__all__ = [
    "PHASE_COLOURS",
    "phase_text",
    "plot_bound_vs_nodes",
    "plot_node_counts",
    "plot_phase_tree",
    "plot_relaxation",
    "plot_trees_side_by_side",
]


def phase_text(node) -> str:
    """Hover text of a :class:`~nsmlib.bab.phases.PhaseNode`."""
    fixed = ", ".join(f"z[{l},{j}]={p}" for (l, j), p in node.fixed.items()) or "none"
    branch = "" if node.branch is None or node.status != "branched" else (
        f"<br>branched on z[{node.branch[0]},{node.branch[1]}]"
    )  # fmt: skip
    return (
        f"node {node.id} ({node.status}), depth {node.depth}<br>LP bound {node.bound:.6g}"
        f"<br>its design {node.value:.6g}<br>violated neurons {node.violated}"
        f"<br>fixed: {fixed}{branch}"
    )


def _tree_traces(tree, max_nodes: int, colours: Mapping[str, str], text, labels: bool):
    """Edge, label and marker traces of a tree drawn by :func:`~nsmlib.plots.bab.tree_layout`."""
    pos = tree_layout(tree, max_nodes)
    ex, ey, lx, ly, lt = [], [], [], [], []
    for i, (x, d) in pos.items():
        p = tree.nodes[i].parent
        if p in pos:
            ex += [pos[p][0], x, None]
            ey += [-pos[p][1], -d, None]
            if labels:
                lx.append(0.5 * (pos[p][0] + x))
                ly.append(-0.5 * (pos[p][1] + d))
                lt.append(tree.nodes[i].label())
    traces = [
        go.Scatter(x=ex, y=ey, mode="lines", line={"color": "#bbbbbb", "width": 1},
                   hoverinfo="skip", showlegend=False)
    ]  # fmt: skip
    if lt:
        traces.append(
            go.Scatter(x=lx, y=ly, mode="text", text=lt, textfont={"size": 9, "color": "#555"},
                       hoverinfo="skip", showlegend=False)
        )  # fmt: skip
    for status, colour in colours.items():
        ids = [i for i in pos if tree.nodes[i].status == status]
        if ids:
            traces.append(
                go.Scatter(
                    x=[pos[i][0] for i in ids],
                    y=[-pos[i][1] for i in ids],
                    mode="markers",
                    marker={"color": colour, "size": 8},
                    name=f"{status} ({len(ids)})",
                    text=[text(tree.nodes[i]) for i in ids],
                    hovertemplate="%{text}<extra></extra>",
                )
            )
    return traces, pos


def plot_phase_tree(
    tree, max_nodes: int = 500, labels: bool | None = None, title: str | None = None
) -> go.Figure:
    """The phase tree (its first ``max_nodes`` nodes), depth downwards.

    Parameters
    ----------
    tree
        A :class:`~nsmlib.bab.phases.PhaseTree`.
    max_nodes
        Nodes drawn (by id: the first LPs solved, a connected top of the tree).
    labels
        Write the phase each child fixed on its edge (default: for at most
        :data:`EDGE_LABELS` nodes).
    title
        Figure title.
    """
    shown = min(len(tree), max_nodes)
    labels = shown <= EDGE_LABELS if labels is None else labels
    traces, pos = _tree_traces(tree, max_nodes, PHASE_COLOURS, phase_text, labels)
    fig = go.Figure(traces)
    depths = sorted({-d for _, d in pos.values()})
    fig.update_layout(
        title=title or f"branching on z: {shown} of {len(tree)} nodes (one LP each)",
        xaxis={"visible": False},
        yaxis={"title": "depth (phases fixed)", "tickvals": depths,
               "ticktext": [str(-v) for v in depths]},
        template=TEMPLATE,
        height=480,
        legend={"orientation": "h", "y": -0.1},
    )  # fmt: skip
    return fig


def plot_trees_side_by_side(
    phase_tree,
    box_tree,
    max_nodes: int = 500,
    names: tuple[str, str] = ("branching on z", "splitting the input box"),
    title: str | None = None,
) -> go.Figure:
    """The phase tree (left) and an input-box tree of :mod:`nsmlib.bab` (right), each with its
    node count in its title; hover a node for its bound and what it fixed or split.

    Parameters
    ----------
    phase_tree
        A :class:`~nsmlib.bab.phases.PhaseTree`.
    box_tree
        A :class:`~nsmlib.bab.tree.Tree` (the ``tree`` of :func:`nsmlib.bab.branch_and_bound`).
    max_nodes
        Nodes drawn per tree.
    names
        The two searches' names.
    """
    from plotly.subplots import make_subplots

    titles = [f"{name}: {len(t)} nodes" for name, t in zip(names, (phase_tree, box_tree),
                                                           strict=True)]  # fmt: skip
    fig = make_subplots(rows=1, cols=2, subplot_titles=titles, horizontal_spacing=0.06)
    left, lpos = _tree_traces(phase_tree, max_nodes, PHASE_COLOURS, phase_text, False)
    right, rpos = _tree_traces(box_tree, max_nodes, STATUS_COLOURS, node_hover_text, False)
    for col, traces, stem in ((1, left, "z"), (2, right, "box")):
        for tr in traces:
            if tr.name:
                tr.name = f"{stem}: {tr.name}"
                tr.legendgroup = stem
            fig.add_trace(tr, row=1, col=col)
    depth = max([d for _, d in lpos.values()] + [d for _, d in rpos.values()] + [0])
    fig.update_xaxes(visible=False)
    fig.update_yaxes(range=[-depth - 0.5, 0.5])
    fig.update_yaxes(title_text="depth", row=1, col=1)
    fig.update_layout(
        title=title or "the same problem, two trees",
        template=TEMPLATE,
        height=520,
        legend={"orientation": "h", "y": -0.08},
    )
    return fig


def _by_nodes(trace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts = trace_points(trace)
    nodes = np.array([p.nodes for p in pts], dtype=float)
    inc = np.array([p.incumbent for p in pts], dtype=float)
    bnd = np.array([p.bound for p in pts], dtype=float)
    return nodes, inc, bnd


def plot_bound_vs_nodes(
    traces: Mapping[str, object],
    optimum: float | None = None,
    log_x: bool = False,
    title: str | None = None,
) -> go.Figure:
    """Incumbent (solid) and certified bound (dashed) against nodes bounded, per search.

    Parameters
    ----------
    traces
        ``{name: trace}``: a list of :class:`~nsmlib.result.TracePoint` (or a result with a
        ``trace``) whose points carry ``nodes``.
    optimum
        Drawn as a dotted horizontal line (the certified optimum both should reach).
    log_x
        Logarithmic node axis.
    """
    fig = go.Figure()
    for k, (name, trace) in enumerate(traces.items()):
        nodes, inc, bnd = _by_nodes(trace)
        colour = colour_at(k)
        for ys, kind, dash in ((inc, "incumbent", "solid"), (bnd, "bound", "dash")):
            ok = np.isfinite(ys)
            fig.add_trace(
                go.Scatter(
                    x=nodes[ok], y=ys[ok], mode="lines", name=f"{name}: {kind}",
                    line={"color": colour, "dash": dash, "shape": "hv", "width": 2},
                    hovertemplate=f"{name}, %{{x:.0f}} nodes: {kind} %{{y:.6g}}<extra></extra>",
                )
            )  # fmt: skip
    if optimum is not None and np.isfinite(optimum):
        fig.add_hline(
            y=float(optimum),
            line={"color": "black", "dash": "dot", "width": 1},
            annotation_text="certified optimum",
            annotation_position="bottom right",
        )
    fig.update_layout(
        title=title or "incumbent and bound against nodes",
        xaxis={"title": "nodes bounded", "type": "log" if log_x else "linear"},
        yaxis_title=OBJECTIVE_TITLE,
        template=TEMPLATE,
        height=400,
        legend={"orientation": "h", "y": -0.2},
    )
    return fig


def plot_relaxation(
    lower: float, upper: float, point: tuple[float, float] | None = None, title: str | None = None
) -> go.Figure:
    r"""The triangle relaxation of one unstable ReLU, :math:`l < 0 < u`: the set
    :math:`\max(a, 0) \le h \le u (a - l) / (u - l)` that the LP may use while :math:`z` is
    relaxed, the ReLU itself, and the LP's point :math:`(a, h)`.  Fixing :math:`z = 0` leaves
    the segment :math:`h = 0,\ a \le 0`, fixing :math:`z = 1` the segment :math:`h = a \ge 0`:
    a point above the ReLU is cut off in both children.

    Parameters
    ----------
    lower, upper
        The neuron's pre-activation bounds :math:`l < 0 < u`.
    point
        ``(a, h)`` at the LP's solution (:meth:`nsmlib.bab.phases.PhaseLP.point`).
    """
    lo, up = float(lower), float(upper)
    fig = go.Figure(
        [
            go.Scatter(x=[lo, up, 0.0, lo], y=[0.0, up, 0.0, 0.0], fill="toself", mode="lines",
                       fillcolor="rgba(214,39,40,0.15)", line={"color": "rgba(214,39,40,0.5)"},
                       name="LP relaxation (z in [0, 1])"),
            go.Scatter(x=[lo, 0.0], y=[0.0, 0.0], mode="lines", name="z = 0: h = 0, a <= 0",
                       line={"color": PHASE_COLOURS["branched"], "width": 5}),
            go.Scatter(x=[0.0, up], y=[0.0, up], mode="lines", name="z = 1: h = a >= 0",
                       line={"color": PHASE_COLOURS["solved"], "width": 5}),
        ]
    )  # fmt: skip
    if point is not None:
        a, h = point
        fig.add_trace(
            go.Scatter(x=[a], y=[h], mode="markers", name=f"LP point: h - max(a, 0) = "
                       f"{h - max(a, 0.0):.3g}", marker={"symbol": "star", "size": 14,
                       "color": "black"})
        )  # fmt: skip
    fig.update_layout(
        title=title or f"one unstable ReLU on [{lo:.3g}, {up:.3g}]",
        xaxis_title="pre-activation a",
        yaxis_title="output h",
        template=TEMPLATE,
        height=380,
        legend={"orientation": "h", "y": -0.25},
    )
    return fig


def plot_node_counts(
    x, counts: Mapping[str, object], x_title: str = "width", log_y: bool = True,
    title: str | None = None,
) -> go.Figure:  # fmt: skip
    """Node counts of several searches against a size, one marker per run.

    Parameters
    ----------
    x
        The size of each run (width, unstable ReLUs, ...).
    counts
        ``{name: nodes of each run}``, each as long as ``x``.
    x_title
        The size's name.
    log_y
        Logarithmic node axis (trees grow exponentially).
    """
    fig = go.Figure()
    xs = np.asarray(x, dtype=float)
    for k, (name, nodes) in enumerate(counts.items()):
        ys = np.asarray(nodes, dtype=float)
        order = np.argsort(xs, kind="stable")
        fig.add_trace(
            go.Scatter(x=xs[order], y=ys[order], mode="markers+lines", name=name,
                       marker={"color": colour_at(k), "size": 9}, line={"width": 1})
        )  # fmt: skip
    fig.update_layout(
        title=title or f"nodes against {x_title}",
        xaxis_title=x_title,
        yaxis={"title": "nodes", "type": "log" if log_y else "linear"},
        template=TEMPLATE,
        height=380,
    )
    return fig
