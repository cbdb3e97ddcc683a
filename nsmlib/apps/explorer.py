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

While the search runs, the tree grows live (drawn from the tree that the search hands to the
progress stream, :class:`~nsmlib.methods.options.TreeEvent`, and fills); stepping and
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

from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import surrogates
from nsmlib.apps.figure import AppBox
from nsmlib.apps.limits import clamp_threads, clamp_time
from nsmlib.apps.presets import GRAY_LEVELS as GRAY_LEVELS  # public here too
from nsmlib.apps.presets import NOISE as NOISE
from nsmlib.apps.runner import REDRAW_S as REDRAW_S  # public here too
from nsmlib.apps.runner import done_html, live_html
from nsmlib.apps.search_view import SearchView, info_html, step_html
from nsmlib.apps.settings import Part, row_layout
from nsmlib.apps.shell import AppShell
from nsmlib.apps.typed import TypedEntry
from nsmlib.methods.options import live_tree
from nsmlib.plots import bab as bp
from nsmlib.problem import BAB_MAX_INPUTS, InverseProblem
from nsmlib.result import InversionResult, TracePoint

__all__ = ["GRAY_LEVELS", "MAX_TREE_NODES", "BranchingExplorerApp", "explorable"]

#: nodes drawn and stepped through at most (the first ones: a connected top of the tree)
MAX_TREE_NODES = 3000
#: cells per side of the objective drawn under a two-input search
RESOLUTION = 120
IDLE = "pick a target and press <b>Run</b>; then step through the tree and click its nodes"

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


class BranchingExplorerApp(AppShell):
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
        ``unreachable``); see ``picker.presets()``.
    seed
        Seed of the random presets.
    threads
        BLAS threads of the search (one by default).
    mip_gap
        Relative gap at which the search stops.

    Attributes
    ----------
    running : bool
        Trait, true while a search runs (follows ``runner.running``).
    state : str
        Trait, ``"idle"``, ``"running"``, ``"done"`` or ``"error"``.
    step : int
        Trait, the step shown (0: the root bounded; linked to the slider).
    selected : int
        Trait, the selected node id (``-1``: none; linked to the node box).
    result : InversionResult or None
        The last finished (or stopped) search, its tree in ``result.tree``.
    tree : nsmlib.bab.tree.Tree or None
        The tree shown.
    runner, picker, controls, export
        The shell's parts (see :class:`~nsmlib.apps.shell.AppShell`).
    view
        The app's own part, a :class:`~nsmlib.apps.search_view.SearchView`.
    """

    step = traitlets.Int(0)
    selected = traitlets.Int(-1)
    idle_text = IDLE

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = 10.0,
        preset: str | None = None,
        seed: int = 0,
        threads: int = 1,
        mip_gap: float = 1e-4,
    ) -> None:
        super().__init__(
            surrogate,
            explorable(),
            ("gray", "reachable", "unreachable"),
            f"gray-{GRAY_LEVELS[1]:g}",
            time_limit=time_limit,
            run_label="Run",
            runner_name="nsm-explorer",
            preset=preset,
            seed=seed,
            preferred=("demo-peaks-2",),
            what="explorable surrogate",
            fallback="unreachable",
            noun="search",
            stop_tip="stop the search; the best design and the tree so far are kept",
        )
        self.threads, self.mip_gap = int(threads), float(mip_gap)
        self.tree: Any = None
        self._pos: dict[int, tuple[float, int]] = {}
        self._steps: list[int] = []
        self._shown_ids: list[int] = []
        self._grid: Any = None
        self._limit = float(time_limit)
        c = self.controls
        c.lock(c.reset_button)
        self._build_step_controls()
        self.view = SearchView(self._on_node_click)
        self.info = w.HTML(layout=w.Layout(margin="0 0 0 8px", min_height="60px"))
        self.info.add_class("nsm-info")
        self.run_button, self.stop_button, self.reset_button = c.buttons
        steps = [
            self.play,
            self.prev_button,
            self.step_slider,
            self.step_entry.text,
            self.next_button,
            self.node_box,
        ]
        self.widget = AppBox(
            [
                *self.picker.rows(hint=False),
                c.row(),
                c.status,
                w.HBox([*steps, self.step_label, self.step_entry.message], layout=row_layout()),
                self.view.watch.box,
                self.info,
                self.export.row,
            ],
            self.view.watch,
            "nsm-explorer-app",
        )
        self._select_first()

    def _build_step_controls(self) -> None:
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
        # the slider's own readout would clamp a typed step in silence: a box that says it
        self.step_entry = TypedEntry(self.step_slider, fmt="d", width="56px", name="step")
        self.step_entry.text.add_class("nsm-step-typed")
        w.jslink((self.play, "value"), (self.step_slider, "value"))
        traitlets.link((self, "step"), (self.step_slider, "value"))
        self.prev_button = w.Button(description="Prev", icon="step-backward", disabled=True)
        self.prev_button.add_class("nsm-prev")
        self.next_button = w.Button(description="Next", icon="step-forward", disabled=True)
        self.next_button.add_class("nsm-next")
        self.prev_button.on_click(lambda _b: self.set_step(self.step - 1))
        self.next_button.on_click(lambda _b: self.set_step(self.step + 1))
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
        traitlets.link((self, "selected"), (self.node_box, "value"))
        self.step_label = w.HTML(layout=w.Layout(margin="0 0 0 12px"))
        self.step_label.add_class("nsm-step-label")
        self.runner.observe(lambda _c: self._enable_steps(), names="running")

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    figure = Part("view", "figure", "The app's FigureWidget (the explorer dashboard).")

    def _draw_for_target(self, new_surrogate: bool) -> None:
        if new_surrogate:  # the objective grid of a two-input surrogate, the boxes' axes
            s = self.surrogate
            self._grid = None
            if s.network.input_size == 2:
                from nsmlib.analysis.regions import region_grid

                self._grid = region_grid(s.network, s.lower, s.upper, RESOLUTION)
            self.view.axes(s)
        self.view.objective(self._grid, self._target)
        self._clear_search()

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    def solve_options(self) -> dict[str, Any]:
        """What :meth:`run` passes to :meth:`InverseProblem.solve`."""
        return {
            "method": "bab",
            "time_limit": clamp_time(self.time_limit),
            "threads": clamp_threads(self.threads),
            "mip_gap": self.mip_gap,
            "start": None,  # the search finds its own incumbents: the tree shows how
        }

    def _solver(self) -> Any:
        """The search of the current target (see :meth:`~nsmlib.apps.shell.AppShell.run`)."""
        s, target, opts = self.surrogate, self.target, self.solve_options()

        def solve(**run: Any) -> InversionResult:
            cons = s.design_constraints()
            problem = InverseProblem(s.network, target, s.lower, s.upper, **cons)
            return problem.solve(**opts, **run)  # its live tree arrives as progress events

        self._limit = opts["time_limit"]
        return solve

    def _clear_for_run(self) -> None:
        self._clear_search()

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
        if self.step != k:
            self.step = k  # draws through _on_step (and moves the slider)
        else:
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
        if self.selected != int(i):
            self.selected = int(i)  # draws through _on_selected (and fills the node box)
        else:
            self._draw_selection()

    @traitlets.observe("step")
    def _on_step(self, _change: dict) -> None:
        self._draw_step()

    @traitlets.observe("selected")
    def _on_selected(self, _change: dict) -> None:
        self._draw_selection()

    def _on_node_click(self, _trace: Any, points: Any, _state: Any) -> None:
        inds = list(getattr(points, "point_inds", []) or [])
        if inds and 0 <= inds[0] < len(self._shown_ids):
            self.select_node(self._shown_ids[inds[0]])

    def _enable_steps(self) -> None:
        off = not self._steps or self.runner.running
        for c in (self.step_slider, self.play, self.prev_button, self.next_button, self.node_box):
            c.disabled = off

    def _set_step_controls(self) -> None:
        """The step controls' ranges for the tree shown, at its last step."""
        last = max(len(self._steps) - 1, 0)
        self.step_slider.max = self.play.max = last
        self.play.value = last
        self.node_box.max = max(len(self.tree) - 1, 0) if self.tree is not None else 0
        self._enable_steps()
        self.set_step(last)

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _clear_search(self) -> None:
        """Forget the shown tree and result (a new target, surrogate or run)."""
        self.result, self.tree = None, None
        self._pos, self._steps, self._shown_ids = {}, [], []
        self.view.clear()
        self.selected = -1
        self._set_step_controls()
        self.info.value = ""
        self.step_label.value = ""
        self.export.refresh()
        self._render_status()

    def _export_title(self) -> str:
        nodes = getattr(self.result, "nodes", 0)
        return f"{self.surrogate.name}: branch-and-bound, {nodes} nodes"

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self.view.progress(trace, until=elapsed)
        tree = live_tree(trace)  # the search's TreeEvent: its tree grows as the search runs
        pos = bp.tree_layout(tree, MAX_TREE_NODES) if tree is not None and len(tree) else {}
        if pos:
            self.view.tree(tree, pos, len(pos) - 1)
        stage = (
            "stopping after the current batch…"
            if self.runner.stopping
            else "branch and bound… (the tree grows; step through it when it ends)"
        )
        nodes = f" · nodes {max((p.nodes for p in trace), default=0)}"
        u = self.runner.updates
        self.controls.show(live_html("running", trace, elapsed, self._limit, stage, nodes, u))

    def _draw_result(self, res: InversionResult) -> None:
        self.view.progress(res.trace, until=res.seconds)
        self.tree = res.tree
        if self.tree is not None and len(self.tree):
            self._pos = bp.tree_layout(self.tree, MAX_TREE_NODES)
            self._steps = bp.tree_steps(self.tree, MAX_TREE_NODES)
            self.view.finished(self.tree, self._pos)
            self.view.best(self.surrogate, res.x)
            self._set_step_controls()

    def _draw_step(self) -> None:
        """The tree, the partition and the progress marker at :attr:`step`; selects the box
        the step split (the root at step 0)."""
        tree, k, s = self.tree, self.step, self.surrogate
        if tree is None or not self._steps:
            return
        upto = self._steps[k]
        new = self.step_nodes(k)
        parent = tree.nodes[new[0]].parent if k > 0 else 0
        self._shown_ids = self.view.tree(tree, self._pos, upto)
        self.view.step(s, tree, self._pos, upto, [parent, *new], self.result)
        self.step_label.value = step_html(s, tree, self._steps, k, parent, new)
        self.select_node(parent)

    def _draw_selection(self) -> None:
        """The selected node's marker, its box and the info panel."""
        tree, i, s = self.tree, self.selected, self.surrogate
        self.view.selection(s, tree, self._pos, i)
        shown = tree is not None and i >= 0
        self.info.value = info_html(s, tree, tree.nodes[i], self.result) if shown else ""

    def _done_html(self, res: InversionResult) -> str:
        tree = self.tree
        counts = (
            "" if tree is None else ", ".join(f"{k} {v}" for k, v in tree.counts().items() if v)
        )
        design = "no design found" if res.x is None else "design kept"
        return (
            f"{done_html(res)} · <span class='nsm-nodes'>{res.nodes} nodes</span> ({counts})"
            f" · {design}"
        )
