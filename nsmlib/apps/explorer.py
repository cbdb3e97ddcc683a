r"""App 4: explore a branch-and-bound search box by box.

Pick a shipped surrogate with few inputs, a target (flat gray levels for reflectance
surrogates, the surrogate's own prediction at a seeded random design, or that prediction
perturbed out of reach) and a time limit, press *Run*: nsmlib's branch-and-bound
(:mod:`nsmlib.bab`, ``method="bab"``) runs off the widget thread through
:meth:`nsmlib.problem.InverseProblem.start`, and its incumbent, bound and node count stream
into the progress panel.  When it ends (or *Stop* interrupts it, keeping the best design) the
recorded tree is drawn, and the step controls replay it in processing order: step 0 bounds the
root box :math:`[\underline x, \overline x]`, step :math:`k` splits one box into two and bounds
both.  Each box :math:`[l, u]` carries a certified bound
:math:`\beta \le \min_{x \in [l, u]} \|F(x) - t\|_1`; the search is certified when every leaf
satisfies :math:`\beta \ge f^\star - \epsilon`.

Clicking a node of the tree (or typing its id) selects it: the info panel shows its box, bound,
best value, status, split and its stable and unstable ReLUs.  For two inputs the boxes panel
draws the partition at the current step over the objective, the selected box highlighted; for
more inputs it draws the selected box per input, scaled to the design box.

While the search runs, the tree grows live (drawn from the problem's
:attr:`~nsmlib.problem.InverseProblem.live_tree`, which the search fills); stepping and
clicking work once it ends.

The notebook ``apps/04-branching-explorer.ipynb`` only creates and displays
:class:`BranchingExplorerApp`; the logic is tested without a browser::

    app = BranchingExplorerApp("demo-peaks-2")
    app.set_target_preset("unreachable", seed=0)
    res = app.run(blocking=True)
    app.select_node(3)
    assert "bound" in app.info.value
"""

from __future__ import annotations

import html
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import surrogates
from nsmlib.apps._figure import FigureMixin
from nsmlib.apps._presets import GRAY_LEVELS as GRAY_LEVELS  # public here too
from nsmlib.apps._presets import NOISE as NOISE
from nsmlib.apps._presets import PresetMixin
from nsmlib.apps._runner import REDRAW_S as REDRAW_S  # public here too
from nsmlib.apps._runner import BackgroundRunMixin, _done_numbers
from nsmlib.apps._settings import (
    _fmt,
    _fmt_gap,
    _row,
)
from nsmlib.apps._targets import TargetMixin
from nsmlib.plots import bab as bp
from nsmlib.plots.results import gap_trace_data
from nsmlib.problem import BAB_MAX_INPUTS, InverseProblem
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint, relative_gap

__all__ = ["GRAY_LEVELS", "MAX_TREE_NODES", "BranchingExplorerApp", "explorable"]

#: nodes drawn and stepped through at most (the first ones: a connected top of the tree)
MAX_TREE_NODES = 3000
#: cells per side of the objective drawn under a two-input search
RESOLUTION = 120
FIG_WIDTH, FIG_HEIGHT = 1220, 900

_EXPLORABLE: list[str] | None = None


def explorable() -> list[str]:
    """Shipped surrogates the branch-and-bound handles: at most
    :data:`~nsmlib.problem.BAB_MAX_INPUTS` inputs, no sum or selection constraint."""
    global _EXPLORABLE
    if _EXPLORABLE is None:
        out = []
        for name in surrogates.names():
            try:
                s = surrogates.load(name)
                cons = s.design_constraints()
            except Exception:  # a broken surrogate file is simply not offered
                continue
            if s.network.input_size <= BAB_MAX_INPUTS and not set(cons) - {"grid", "fixed"}:
                out.append(name)
        _EXPLORABLE = out
    return list(_EXPLORABLE)


class BranchingExplorerApp(
    BackgroundRunMixin, PresetMixin, TargetMixin, FigureMixin, traitlets.HasTraits
):
    """Run the branch-and-bound and step through its tree; the widget is :attr:`widget`.

    Parameters
    ----------
    surrogate
        Shipped surrogate selected first (default ``demo-peaks-2``), one of
        :func:`explorable`.
    time_limit
        Initial time limit in seconds.
    preset
        Initial target preset (default: the middle gray for reflectance surrogates, else
        ``unreachable``); see :meth:`presets`.
    seed
        Seed of the random presets.
    threads
        torch threads of the search.
    mip_gap
        Relative gap at which the search stops.

    Attributes
    ----------
    running : bool
        Trait, true while a search runs.
    state : str
        Trait, ``"idle"``, ``"running"``, ``"done"`` or ``"error"``.
    step : int
        Trait, the step shown (0: the root bounded; linked to the slider).
    selected : int
        Trait, the selected node id (``-1``: none).
    result : InversionResult or None
        The last finished (or stopped) search, its tree in ``result.tree``.
    tree : nsmlib.bab.tree.Tree or None
        The tree shown.
    """

    _run_noun = "search"
    _ticker_name = "nsm-explorer"
    _drain_when_done = False
    _fallback_preset = "unreachable"

    running = traitlets.Bool(False)
    state = traitlets.Unicode("idle")
    step = traitlets.Int(0)
    selected = traitlets.Int(-1)
    result = traitlets.Any(None, allow_none=True)

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = 10.0,
        preset: str | None = None,
        seed: int = 0,
        threads: int = 1,
        mip_gap: float = 1e-4,
    ) -> None:
        super().__init__()
        names = explorable()
        if not names:
            raise RuntimeError("no shipped surrogate the branch-and-bound can search")
        if surrogate is None:
            surrogate = "demo-peaks-2" if "demo-peaks-2" in names else names[0]
        if surrogate not in names:
            raise ValueError(f"surrogate {surrogate!r} is not explorable; choose one of {names}")
        self.threads, self.mip_gap = int(threads), float(mip_gap)
        self._defaults = {
            "surrogate": surrogate,
            "time_limit": float(time_limit),
            "preset": preset,
            "seed": int(seed),
        }
        self._syncing = False
        self._init_runner(time_limit)
        self.preset_design: np.ndarray | None = None
        self.tree: Any = None
        self._pos: dict[int, tuple[float, int]] = {}
        self._steps: list[int] = []
        self._shown_ids: list[int] = []
        self._grid: Any = None
        self._target = np.zeros(0)
        self._build_widgets(names)
        self.select_surrogate(surrogate, preset=preset)

    # ------------------------------------------------------------------------------------------
    # widgets
    # ------------------------------------------------------------------------------------------
    def _build_widgets(self, names: list[str]) -> None:
        self._build_preset_widgets(names)
        self.run_button = w.Button(description="Run", button_style="primary", icon="play")
        self.run_button.add_class("nsm-run")
        self.stop_button = w.Button(
            description="Stop",
            button_style="danger",
            icon="stop",
            disabled=True,
            tooltip="stop the search; the best design and the tree so far are kept",
        )
        self.stop_button.add_class("nsm-stop")
        self.reset_button = w.Button(description="Reset", icon="undo")
        self.reset_button.add_class("nsm-reset")
        self.status = w.HTML(layout=w.Layout(margin="6px 0 6px 0", min_height="24px"))
        self.status.add_class("nsm-status")

        self.play = w.Play(value=0, min=0, max=0, step=1, interval=400, disabled=True)
        self.play.add_class("nsm-play")
        self.step_slider = w.IntSlider(
            value=0,
            min=0,
            max=0,
            description="step",
            continuous_update=False,
            disabled=True,
            layout=w.Layout(width="420px"),
            style={"description_width": "40px"},
        )
        self.step_slider.add_class("nsm-step")
        w.jslink((self.play, "value"), (self.step_slider, "value"))
        self.prev_button = w.Button(description="Prev", icon="step-backward", disabled=True)
        self.prev_button.add_class("nsm-prev")
        self.next_button = w.Button(description="Next", icon="step-forward", disabled=True)
        self.next_button.add_class("nsm-next")
        self.node_box = w.BoundedIntText(
            value=0,
            min=0,
            max=0,
            description="node",
            disabled=True,
            layout=w.Layout(width="150px"),
            style={"description_width": "40px"},
        )
        self.node_box.add_class("nsm-node")
        self.step_label = w.HTML(layout=w.Layout(margin="0 0 0 12px"))
        self.step_label.add_class("nsm-step-label")

        self.figure_rebuilds = 0
        self.figure = self._new_figure()
        self._figure_box = w.Box([self.figure])
        self.info = w.HTML(layout=w.Layout(margin="0 0 0 8px", min_height="60px"))
        self.info.add_class("nsm-info")

        self.step_slider.observe(self._on_step_slider, names="value")
        self.node_box.observe(self._on_node_box, names="value")
        self.run_button.on_click(lambda _b: self.run(blocking=False))
        self.stop_button.on_click(lambda _b: self.stop())
        self.reset_button.on_click(lambda _b: self.reset())
        self.prev_button.on_click(lambda _b: self.set_step(self.step - 1))
        self.next_button.on_click(lambda _b: self.set_step(self.step + 1))
        self._root = w.VBox(
            [
                w.HBox([self.surrogate_picker, self.description], layout=_row()),
                w.HBox([self.preset_picker, self.seed_box], layout=_row()),
                w.HBox(
                    [self.run_button, self.stop_button, self.reset_button, self.time_limit_slider],
                    layout=_row(margin="8px 0 0 0"),
                ),
                self.status,
                w.HBox(
                    [
                        self.play,
                        self.prev_button,
                        self.step_slider,
                        self.next_button,
                        self.node_box,
                        self.step_label,
                    ],
                    layout=_row(),
                ),
                self._figure_box,
                self.info,
            ],
            layout=w.Layout(width="100%"),
        )
        self._root.add_class("nsm-explorer-app")

    def _new_figure(self, source: Any = None) -> Any:
        """The one FigureWidget (:func:`nsmlib.plots.bab.explorer_dashboard`), its node
        markers clickable."""
        import plotly.graph_objects as go

        if source is None:
            fig = bp.explorer_dashboard(widget=True, width=FIG_WIDTH, height=FIG_HEIGHT)
        else:
            fig = go.FigureWidget(data=list(source.data), layout=source.layout)
        fig.add_class("nsm-figure")
        self._trace_index = {tr.name: i for i, tr in enumerate(fig.data)}
        fig.data[self._trace_index["nodes"]].on_click(self._on_node_click)
        self._fig_ack_id = -1
        self._fig_unacked_since = None
        fig.observe(self._on_figure_ack, names="_js2py_traceDeltas")
        return fig

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    def set_target(self, values: Any, keep_design: bool = False) -> None:
        """Set a target by hand (one value per output); clears the shown search."""
        v = self._checked_target(values)
        if not keep_design:
            self.preset_design = None
        self._set_target(v)

    def _set_target(self, values: np.ndarray) -> None:
        self._target = values
        self._grid_objective()
        self._clear_search()

    def _surrogate_loaded(self) -> None:
        """The objective grid of a two-input surrogate and the boxes panel's axes."""
        self._grid = None
        if self.surrogate.network.input_size == 2:
            from nsmlib.plots.regions import region_grid

            s = self.surrogate
            self._grid = region_grid(s.network, s.lower, s.upper, RESOLUTION)
        self._draw_box_axes()

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    def solve_options(self) -> dict[str, Any]:
        """What :meth:`run` passes to :meth:`InverseProblem.start`."""
        return {
            "method": "bab",
            "time_limit": self.time_limit,
            "threads": self.threads,
            "mip_gap": self.mip_gap,
            "start": None,  # the search finds its own incumbents: the tree shows how
        }

    def _problem(self) -> InverseProblem:
        s = self.surrogate
        self._live_problem = InverseProblem(
            s.network, self.target, s.lower, s.upper, **s.design_constraints()
        )
        return self._live_problem

    def _clear_run_view(self) -> None:
        self._clear_search()

    def reset(self) -> None:
        """Stop any search and restore the defaults."""
        if self.running:
            self.stop()
            self.wait(timeout=60)
        d = self._defaults
        self.time_limit = d["time_limit"]
        self._syncing = True
        try:
            self.seed_box.value = d["seed"]
        finally:
            self._syncing = False
        self.select_surrogate(d["surrogate"], preset=d["preset"])

    # ------------------------------------------------------------------------------------------
    # stepping and selecting
    # ------------------------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Steps of the tree shown (0 before a search)."""
        return len(self._steps)

    def set_step(self, k: int) -> None:
        """Show the tree after step ``k`` (clipped to the steps there are)."""
        if not self._steps:
            return
        k = int(np.clip(k, 0, len(self._steps) - 1))
        if self.step_slider.value != k:
            self.step_slider.value = k  # draws through _on_step_slider
        else:
            self.step = k
            self._draw_step()

    def step_nodes(self, k: int | None = None) -> list[int]:
        """The nodes bounded at step ``k`` (default: the current step)."""
        k = self.step if k is None else int(k)
        if not self._steps:
            return []
        first = 0 if k == 0 else self._steps[k - 1] + 1
        return list(range(first, self._steps[k] + 1))

    def select_node(self, i: int) -> None:
        """Select node ``i``: highlight it, show its box and fill the info panel."""
        if self.tree is None or not 0 <= int(i) < len(self.tree):
            raise ValueError(f"no node {i} in the tree shown")
        self.selected = int(i)
        if self.node_box.value != self.selected:
            self._syncing = True
            try:
                self.node_box.value = self.selected
            finally:
                self._syncing = False
        self._draw_selection()
        self.info.value = self._info_html(self.tree.nodes[self.selected])

    def _on_node_click(self, _trace: Any, points: Any, _state: Any) -> None:
        inds = list(getattr(points, "point_inds", []) or [])
        if inds and 0 <= inds[0] < len(self._shown_ids):
            self.select_node(self._shown_ids[inds[0]])

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _trace(self, name: str) -> Any:
        return self.figure.data[self._trace_index[name]]

    def _draw_progress(self, trace: list[TracePoint], until: float | None = None) -> None:
        data = gap_trace_data(trace, until=until)
        with self.figure.batch_update():
            inc, bnd = self._trace("incumbent"), self._trace("bound")
            inc.x, inc.y = data["incumbent_x"], data["incumbent_y"]
            bnd.x, bnd.y = data["bound_x"], data["bound_y"]
        self._note_figure_sent()

    def _grid_objective(self) -> None:
        """The objective under a two-input search (empty for more inputs)."""
        hm = self._trace("objective")
        with self.figure.batch_update():
            if self._grid is None or self._target.size == 0:
                hm.x, hm.y, hm.z = [], [], []
            else:
                obj = self._grid.objective(self._target)
                lo, hi = float(obj.min()), float(np.quantile(obj, 0.6))
                hm.x, hm.y, hm.z = self._grid.x, self._grid.y, obj
                hm.zmin, hm.zmax = lo, max(hi, lo + 1e-12)
        self._note_figure_sent()

    def _draw_box_axes(self) -> None:
        s = self.surrogate
        n = s.network.input_size
        xa, ya, ann = bp.EXPLORER_PANELS["boxes"]
        design = self._trace("design box")
        with self.figure.batch_update():
            if n == 2:
                self.figure.layout[xa].title.text = s.input_names[0]
                self.figure.layout[ya].title.text = s.input_names[1]
                self.figure.layout[xa].range = [float(s.lower[0]), float(s.upper[0])]
                self.figure.layout[ya].range = [float(s.lower[1]), float(s.upper[1])]
                self.figure.layout[ya].tickvals = None
                self.figure.layout[ya].ticktext = None
                xs, ys = bp.box_outline(s.lower, s.upper)
                design.x, design.y = xs, ys
                design.line.width = 2
                title = "boxes at this step, over ‖F(x) − t‖₁"
            else:
                self.figure.layout[xa].title.text = "position in the design box (0 = lower)"
                self.figure.layout[ya].title.text = "input"
                self.figure.layout[xa].range = [-0.05, 1.05]
                self.figure.layout[ya].range = [n - 0.5, -0.5]
                self.figure.layout[ya].tickvals = list(range(n))
                self.figure.layout[ya].ticktext = list(s.input_names)
                xs, ys = [], []
                for i in range(n):
                    xs += [0.0, 1.0, None]
                    ys += [i, i, None]
                design.x, design.y = xs, ys
                design.line.width = 10
                title = "selected box per input"
            self.figure.layout.annotations[ann].text = title
        self._note_figure_sent()

    def _clear_search(self) -> None:
        """Forget the shown tree and result (a new target, surrogate or run)."""
        self.result = None
        self.tree = None
        self._pos, self._steps, self._shown_ids = {}, [], []
        self.selected = -1
        with self.figure.batch_update():
            for name in ("edges", "nodes", "step", "selected", "incumbent", "bound", "now"):
                self._trace(name).x, self._trace(name).y = [], []
            for status in bp.STATUS_COLOURS:
                tr = self._trace(f"{status} boxes")
                tr.x, tr.y = [], []
            for name in ("selected box", "best design"):
                self._trace(name).x, self._trace(name).y = [], []
            self.figure.layout.annotations[0].text = "search tree"
        self._note_figure_sent()
        self._set_step_controls(0)
        self.info.value = ""
        self.step_label.value = ""
        self._render_status()

    def _set_step_controls(self, n: int) -> None:
        self._syncing = True
        try:
            last = max(n - 1, 0)
            self.step_slider.max = last
            self.step_slider.value = last
            self.play.max = last
            self.play.value = last
            self.node_box.max = max(len(self.tree) - 1, 0) if self.tree is not None else 0
        finally:
            self._syncing = False
        self.step = max(n - 1, 0)
        self._enable_steps()

    def _enable_steps(self) -> None:
        off = not self._steps or self.running
        for c in (self.step_slider, self.play, self.prev_button, self.next_button, self.node_box):
            c.disabled = off

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self._draw_progress(trace, until=elapsed)
        tree = getattr(getattr(self, "_live_problem", None), "live_tree", None)
        if tree is None or not len(tree):
            return
        pos = bp.tree_layout(tree, MAX_TREE_NODES)
        if not pos:
            return
        data = bp.tree_step_data(tree, pos, len(pos) - 1)
        with self.figure.batch_update():
            e, n = self._trace("edges"), self._trace("nodes")
            e.x, e.y = data["edge_x"], data["edge_y"]
            n.x, n.y = data["x"], data["y"]
            n.marker.color = data["colour"]
            n.customdata, n.text = data["ids"], data["text"]
        self._note_figure_sent()

    def _live_status(
        self, trace: list[TracePoint], elapsed: float, inc: float, bnd: float, nodes: int
    ) -> str:
        stage = (
            "stopping after the current batch…"
            if self._stopping
            else "branch and bound… (the tree grows; step through it when it ends)"
        )
        return (
            f"<span class='nsm-state' data-state='running' data-updates='{self.updates}'>"
            "<b style='color:#1f77b4'>running</b></span>"
            f" · {elapsed:.1f} s of {self._run_limit:.0f} s · nodes {nodes}"
            f" · incumbent {_fmt(inc)} · bound {_fmt(bnd)}"
            f" · gap {_fmt_gap(relative_gap(inc, bnd))}"
            f" · <span style='color:#666'>{stage}</span>"
        )

    def _show_result(self, res: InversionResult) -> None:
        self._draw_progress(res.trace, until=res.seconds)
        self.result = res
        self.tree = res.tree
        self.state = "done"
        if self.tree is not None and len(self.tree):
            self._pos = bp.tree_layout(self.tree, MAX_TREE_NODES)
            self._steps = bp.tree_steps(self.tree, MAX_TREE_NODES)
            shown = len(self._pos)
            self.figure.layout.annotations[0].text = (
                f"search tree: {len(self.tree)} nodes"
                + (f" (the first {shown} drawn)" if shown < len(self.tree) else "")
                + " · click a node"
            )
            depths = sorted({d for _, d in self._pos.values()})
            every = max(1, len(depths) // 12)
            ticks = depths[::every]
            with self.figure.batch_update():
                self.figure.layout.yaxis.tickvals = [-d for d in ticks]
                self.figure.layout.yaxis.ticktext = [str(d) for d in ticks]
            self._set_step_controls(len(self._steps))
            self._draw_best(res)
            self._draw_step()
        self._render_status()

    def _draw_best(self, res: InversionResult) -> None:
        tr = self._trace("best design")
        s = self.surrogate
        with self.figure.batch_update():
            if res.x is None:
                tr.x, tr.y = [], []
            elif s.network.input_size == 2:
                tr.x, tr.y = [float(res.x[0])], [float(res.x[1])]
            else:
                span = np.where(s.upper > s.lower, s.upper - s.lower, 1.0)
                tr.x = ((res.x - s.lower) / span).tolist()
                tr.y = list(range(s.network.input_size))
        self._note_figure_sent()

    def _draw_step(self) -> None:
        """The tree, the partition and the progress marker at :attr:`step`; selects the box
        the step split (the root at step 0)."""
        tree, k = self.tree, self.step
        if tree is None or not self._steps:
            return
        upto = self._steps[k]
        data = bp.tree_step_data(tree, self._pos, upto)
        self._shown_ids = data["ids"]
        new = self.step_nodes(k)
        parent = tree.nodes[new[0]].parent if k > 0 else 0
        t_now = tree.nodes[upto].seconds
        with self.figure.batch_update():
            e, n = self._trace("edges"), self._trace("nodes")
            e.x, e.y = data["edge_x"], data["edge_y"]
            n.x, n.y = data["x"], data["y"]
            n.marker.color = data["colour"]
            n.customdata, n.text = data["ids"], data["text"]
            hl = [i for i in (parent, *new) if i in self._pos]
            st = self._trace("step")
            st.x, st.y = [self._pos[i][0] for i in hl], [-self._pos[i][1] for i in hl]
            ys = [p.incumbent for p in self.result.trace if np.isfinite(p.incumbent)]
            ys += [p.bound for p in self.result.trace if np.isfinite(p.bound)]
            now = self._trace("now")
            if ys:
                now.x, now.y = [t_now, t_now], [min(ys), max(ys)]
            boxes = bp.boxes_at(tree, upto) if self.surrogate.network.input_size == 2 else {}
            for status in bp.STATUS_COLOURS:
                tr = self._trace(f"{status} boxes")
                tr.x, tr.y = boxes.get(status, ([], []))
        self._note_figure_sent()
        self.step_label.value = self._step_html(k, parent, new)
        self.select_node(parent if k > 0 else 0)

    def _draw_selection(self) -> None:
        tree, i = self.tree, self.selected
        s = self.surrogate
        with self.figure.batch_update():
            sel, box = self._trace("selected"), self._trace("selected box")
            if tree is None or i < 0:
                sel.x, sel.y, box.x, box.y = [], [], [], []
            else:
                node = tree.nodes[i]
                if i in self._pos:
                    sel.x, sel.y = [self._pos[i][0]], [-self._pos[i][1]]
                else:
                    sel.x, sel.y = [], []
                if s.network.input_size == 2:
                    box.x, box.y = bp.box_outline(node.lower, node.upper)
                    box.fill = "toself"
                else:
                    span = np.where(s.upper > s.lower, s.upper - s.lower, 1.0)
                    a, b = (node.lower - s.lower) / span, (node.upper - s.lower) / span
                    xs, ys = [], []
                    for d in range(s.network.input_size):
                        xs += [float(a[d]), float(b[d]), None]
                        ys += [d, d, None]
                    box.x, box.y = xs, ys
                    box.fill = "none"
        self._note_figure_sent()

    def _step_html(self, k: int, parent: int, new: list[int]) -> str:
        tree = self.tree
        last = len(self._steps) - 1
        head = f"<b class='nsm-step-now' data-step='{k}'>step {k} of {last}</b>"
        if k == 0:
            root = tree.nodes[0]
            return f"{head}: the root box bounded, bound {_fmt(root.bound)}"
        p = tree.nodes[parent]
        name = self.surrogate.input_names[p.split_dim] if p.split_dim >= 0 else "?"
        status = bp.statuses_at(tree, self._steps[k])
        kids = ", ".join(f"node {i} ({status[i]}, bound {_fmt(tree[i].bound)})" for i in new)
        return (
            f"{head}: node {parent} split along {html.escape(name)} at "
            f"{_fmt(p.split_value, '.4g')} into {kids}"
        )

    def _info_html(self, node: Any) -> str:
        s = self.surrogate
        net = s.network
        total = int(net.num_relus)
        rows = "".join(
            f"<tr><td>{html.escape(name)}</td><td>[{node.lower[d]:.6g}, {node.upper[d]:.6g}]"
            f"</td><td>{'–' if node.best_x is None else f'{node.best_x[d]:.6g}'}</td></tr>"
            for d, name in enumerate(s.input_names)
        )
        if node.split_dim >= 0:
            split = (
                f"split along {html.escape(s.input_names[node.split_dim])} at "
                f"{node.split_value:.6g} into nodes "
                + ", ".join(str(c.id) for c in self.tree.children(node.id))
            )
        else:
            split = "not split"
        gap = ""
        res = self.result
        if res is not None and np.isfinite(res.objective):
            margin = _fmt(node.bound - res.objective, ".3g")
            gap = f" (incumbent {_fmt(res.objective)}, bound − incumbent {margin})"
        path = " → ".join(str(n.id) for n in self.tree.path(node.id))
        return (
            f"<div class='nsm-node-info' data-node='{node.id}'>"
            f"<b>node {node.id}</b> · status <b>{node.status}</b> · depth {node.depth}"
            f" · path {path}<br>"
            f"bound β = <b class='nsm-node-bound'>{node.bound:.6g}</b>{gap}"
            f" · best value {_fmt(node.best_value)}"
            f" · bounded at {node.seconds:.3f} s<br>"
            f"ReLUs: <b>{node.unstable}</b> unstable, <b>{total - node.unstable}</b> stable"
            f" of {total} · {split}"
            "<table style='border-collapse:collapse;margin-top:4px' cellpadding='3'>"
            f"<tr><th>input</th><th>box</th><th>best x in the box</th></tr>{rows}</table></div>"
        )

    def _idle_html(self) -> str:
        return "pick a target and press <b>Run</b>; then step through the tree and click its nodes"

    def _done_html(self, res: InversionResult, color: str, word: str) -> str:
        counts = (
            ""
            if self.tree is None
            else ", ".join(f"{k} {v}" for k, v in self.tree.counts().items() if v)
        )
        design = "no design found" if res.x is None else "design kept"
        return (
            f"<span class='nsm-state' data-state='done' data-status='{res.status}'>"
            f"<b style='color:{color}'>{html.escape(res.status)}</b></span>"
            f" ({html.escape(word)}) · {_done_numbers(res)}"
            f" · <span class='nsm-nodes'>{res.nodes} nodes</span> ({counts}) · {design}"
        )

    # ------------------------------------------------------------------------------------------
    # callbacks (widget thread)
    # ------------------------------------------------------------------------------------------
    @traitlets.observe("running")
    def _on_running(self, change: dict) -> None:
        busy = bool(change["new"])
        self.run_button.disabled = busy
        self.stop_button.disabled = not busy
        for c in (self.surrogate_picker, self.preset_picker, self.seed_box, self.reset_button):
            c.disabled = busy
        self.time_limit_slider.disabled = busy
        self._enable_steps()

    def _on_step_slider(self, change: dict) -> None:
        if self._syncing:
            return
        self.step = int(change["new"])
        self._draw_step()

    def _on_node_box(self, change: dict) -> None:
        if self._syncing or self.tree is None:
            return
        try:
            self.select_node(int(change["new"]))
        except ValueError:
            pass
