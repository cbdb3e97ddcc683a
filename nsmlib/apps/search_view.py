"""App 4's figure: the branch-and-bound's progress, its tree and its boxes, and the texts of a
step and of a node (:class:`SearchView`, held by
:class:`~nsmlib.apps.explorer.BranchingExplorerApp`)."""

from __future__ import annotations

import html
from collections.abc import Callable
from typing import Any

import numpy as np

from nsmlib.apps.figure import FigureWatchdog
from nsmlib.apps.settings import fmt
from nsmlib.plots import bab as bp
from nsmlib.plots.gap import gap_trace_data
from nsmlib.result import InversionResult, TracePoint

FIG_WIDTH, FIG_HEIGHT = 1220, 900
#: traces emptied when the shown search is forgotten
_SEARCH_TRACES = ("edges", "nodes", "step", "selected", "incumbent", "bound", "now")
_SEARCH_TRACES += ("selected box", "best design", *(f"{s} boxes" for s in bp.STATUS_COLOURS))


def _unit(s: Any, x: np.ndarray) -> np.ndarray:
    """``x`` scaled to the surrogate's box (0: lower, 1: upper)."""
    span = np.where(s.upper > s.lower, s.upper - s.lower, 1.0)
    return (np.asarray(x, dtype=float) - s.lower) / span


def _per_input(a: np.ndarray, b: np.ndarray) -> tuple[list, list]:
    """One horizontal segment ``[a[d], b[d]]`` at height ``d`` per input, joined by gaps."""
    xs, ys = [], []
    for d in range(len(a)):
        xs += [float(a[d]), float(b[d]), None]
        ys += [d, d, None]
    return xs, ys


class SearchView:
    """The explorer dashboard (:func:`nsmlib.plots.bab.explorer_dashboard`) in a watchdog.

    For two inputs the boxes panel draws the partition over the objective, for more inputs
    the selected box per input, scaled to the design box.  ``on_node_click`` gets plotly's
    clicks on the tree's node markers.
    """

    def __init__(self, on_node_click: Callable[..., Any]) -> None:
        self.watch = FigureWatchdog(
            lambda: bp.explorer_dashboard(widget=True, width=FIG_WIDTH, height=FIG_HEIGHT),
            clicks={"nodes": on_node_click},
        )
        self.trace = self.watch.trace

    @property
    def figure(self) -> Any:
        return self.watch.figure

    def clear(self) -> None:
        """No tree, boxes, progress or selection."""
        with self.watch.edit() as fig:
            for name in _SEARCH_TRACES:
                self.trace(name).x, self.trace(name).y = [], []
            fig.layout.annotations[0].text = "search tree"

    def progress(self, trace: list[TracePoint], until: float | None = None) -> None:
        data = gap_trace_data(trace, until=until)
        with self.watch.edit():
            inc, bnd = self.trace("incumbent"), self.trace("bound")
            inc.x, inc.y = data["incumbent_x"], data["incumbent_y"]
            bnd.x, bnd.y = data["bound_x"], data["bound_y"]

    def objective(self, grid: Any, target: np.ndarray) -> None:
        """The objective on ``grid`` under a two-input search (``None``: none)."""
        hm = self.trace("objective")
        with self.watch.edit():
            if grid is None or target.size == 0:
                hm.x, hm.y, hm.z = [], [], []
                hm.showscale = False
            else:
                obj = grid.objective(target)
                lo, hi = float(obj.min()), float(np.quantile(obj, 0.6))
                hm.x, hm.y, hm.z = grid.x, grid.y, obj
                hm.zmin, hm.zmax = lo, max(hi, lo + 1e-12)
                hm.showscale = True  # the colour bar says what the colours mean
                top = "" if hi >= float(obj.max()) else f"<br><sub>≥ {hi:.3g}: top colour</sub>"
                hm.colorbar.title.text = f"‖F(x) − t‖₁{top}"

    def axes(self, s: Any) -> None:
        """The boxes panel's axes and design box for surrogate ``s``."""
        n = s.network.input_size
        xa, ya, ann = bp.EXPLORER_PANELS["boxes"]
        design = self.trace("design box")
        with self.watch.edit() as fig:
            x_axis, y_axis = fig.layout[xa], fig.layout[ya]
            if n == 2:
                x_axis.title.text, y_axis.title.text = s.input_names[0], s.input_names[1]
                x_axis.range = [float(s.lower[0]), float(s.upper[0])]
                y_axis.range = [float(s.lower[1]), float(s.upper[1])]
                y_axis.tickvals, y_axis.ticktext = None, None
                design.x, design.y = bp.box_outline(s.lower, s.upper)
                design.line.width = 2
                title = "boxes at this step, over ‖F(x) − t‖₁"
            else:
                x_axis.title.text = "position in the design box (0 = lower)"
                y_axis.title.text = "input"
                x_axis.range, y_axis.range = [-0.05, 1.05], [n - 0.5, -0.5]
                y_axis.tickvals, y_axis.ticktext = list(range(n)), list(s.input_names)
                design.x, design.y = _per_input(np.zeros(n), np.ones(n))
                design.line.width = 10
                title = "selected box per input"
            fig.layout.annotations[ann].text = title

    def tree(self, tree: Any, pos: dict, upto: int) -> list[int]:
        """The tree's nodes up to ``upto`` at positions ``pos``; returns their ids in order."""
        data = bp.tree_step_data(tree, pos, upto)
        with self.watch.edit():
            e, n = self.trace("edges"), self.trace("nodes")
            e.x, e.y = data["edge_x"], data["edge_y"]
            n.x, n.y = data["x"], data["y"]
            n.marker.color = data["colour"]
            n.customdata, n.text = data["ids"], data["text"]
        return data["ids"]

    def finished(self, tree: Any, pos: dict) -> None:
        """The tree panel's title and depth ticks of a finished search."""
        shown = len(pos)
        depths = sorted({d for _, d in pos.values()})
        ticks = depths[:: max(1, len(depths) // 12)]
        with self.watch.edit() as fig:
            fig.layout.annotations[0].text = (
                f"search tree: {len(tree)} nodes"
                + (f" (the first {shown} drawn)" if shown < len(tree) else "")
                + " · click a node"
            )
            fig.layout.yaxis.tickvals = [-d for d in ticks]
            fig.layout.yaxis.ticktext = [str(d) for d in ticks]

    def best(self, s: Any, x: np.ndarray | None) -> None:
        tr = self.trace("best design")
        with self.watch.edit():
            if x is None:
                tr.x, tr.y = [], []
            elif s.network.input_size == 2:
                tr.x, tr.y = [float(x[0])], [float(x[1])]
            else:
                tr.x, tr.y = _unit(s, x).tolist(), list(range(s.network.input_size))

    def step(self, s: Any, tree: Any, pos: dict, upto: int, marked: list[int], res: Any) -> None:
        """Step markers on the ``marked`` nodes, the time of node ``upto`` on the progress, the
        boxes at that step (two inputs)."""
        ys = [p.incumbent for p in res.trace if np.isfinite(p.incumbent)]
        ys += [p.bound for p in res.trace if np.isfinite(p.bound)]
        boxes = bp.boxes_at(tree, upto) if s.network.input_size == 2 else {}
        with self.watch.edit():
            hl = [i for i in marked if i in pos]
            st = self.trace("step")
            st.x, st.y = [pos[i][0] for i in hl], [-pos[i][1] for i in hl]
            if ys:
                t_now = tree.nodes[upto].seconds
                self.trace("now").x, self.trace("now").y = [t_now, t_now], [min(ys), max(ys)]
            for status in bp.STATUS_COLOURS:
                tr = self.trace(f"{status} boxes")
                tr.x, tr.y = boxes.get(status, ([], []))

    def selection(self, s: Any, tree: Any, pos: dict, i: int) -> None:
        """The marker and the box of node ``i`` (none for ``-1``)."""
        sel, box = self.trace("selected"), self.trace("selected box")
        with self.watch.edit():
            if tree is None or i < 0:
                sel.x, sel.y, box.x, box.y = [], [], [], []
                return
            node = tree.nodes[i]
            sel.x, sel.y = ([pos[i][0]], [-pos[i][1]]) if i in pos else ([], [])
            if s.network.input_size == 2:
                box.x, box.y = bp.box_outline(node.lower, node.upper)
                box.fill = "toself"
            else:
                box.x, box.y = _per_input(_unit(s, node.lower), _unit(s, node.upper))
                box.fill = "none"


def step_html(s: Any, tree: Any, steps: list[int], k: int, parent: int, new: list[int]) -> str:
    """What step ``k`` of ``steps`` did: bound the root, or split ``parent`` into ``new``."""
    head = f"<b class='nsm-step-now' data-step='{k}'>step {k} of {len(steps) - 1}</b>"
    if k == 0:
        return f"{head}: the root box bounded, bound {fmt(tree.nodes[0].bound)}"
    p = tree.nodes[parent]
    name = s.input_names[p.split_dim] if p.split_dim >= 0 else "?"
    status = bp.statuses_at(tree, steps[k])
    kids = ", ".join(f"node {i} ({status[i]}, bound {fmt(tree[i].bound)})" for i in new)
    return (
        f"{head}: node {parent} split along {html.escape(name)} at "
        f"{fmt(p.split_value, '.4g')} into {kids}"
    )


def info_html(s: Any, tree: Any, node: Any, res: InversionResult | None) -> str:
    """A node's box, bound, best value, status, split and stable and unstable ReLUs."""
    total = int(s.network.num_relus)
    rows = "".join(
        f"<tr><td>{html.escape(name)}</td><td>[{node.lower[d]:.6g}, {node.upper[d]:.6g}]"
        f"</td><td>{'–' if node.best_x is None else f'{node.best_x[d]:.6g}'}</td></tr>"
        for d, name in enumerate(s.input_names)
    )
    split = "not split"
    if node.split_dim >= 0:
        kids = ", ".join(str(c.id) for c in tree.children(node.id))
        split = (
            f"split along {html.escape(s.input_names[node.split_dim])} at "
            f"{node.split_value:.6g} into nodes {kids}"
        )
    gap = ""
    if res is not None and np.isfinite(res.objective):
        margin = fmt(node.bound - res.objective, ".3g")
        gap = f" (incumbent {fmt(res.objective)}, bound − incumbent {margin})"
    path = " → ".join(str(n.id) for n in tree.path(node.id))
    return (
        f"<div class='nsm-node-info' data-node='{node.id}'>"
        f"<b>node {node.id}</b> · status <b>{node.status}</b> · depth {node.depth}"
        f" · path {path}<br>"
        f"bound β = <b class='nsm-node-bound'>{node.bound:.6g}</b>{gap}"
        f" · best value {fmt(node.best_value)}"
        f" · bounded at {node.seconds:.3f} s<br>"
        f"ReLUs: <b>{node.unstable}</b> unstable, <b>{total - node.unstable}</b> stable"
        f" of {total} · {split}"
        "<table style='border-collapse:collapse;margin-top:4px' cellpadding='3'>"
        f"<tr><th>input</th><th>box</th><th>best x in the box</th></tr>{rows}</table></div>"
    )
