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

from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import surrogates
from nsmlib.apps._export import ExportBar, result_context
from nsmlib.apps._figure import AppBox
from nsmlib.apps._limits import clamp_threads, clamp_time
from nsmlib.apps._presets import GRAY_LEVELS as GRAY_LEVELS  # public here too
from nsmlib.apps._presets import NOISE as NOISE
from nsmlib.apps._presets import SurrogatePicker
from nsmlib.apps._runner import REDRAW_S as REDRAW_S  # public here too
from nsmlib.apps._runner import BackgroundRun, RunControls, done_html, live_html
from nsmlib.apps._search_view import SearchView, info_html, step_html
from nsmlib.apps._settings import Part, _row
from nsmlib.apps._typed import TypedEntry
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


class BranchingExplorerApp(traitlets.HasTraits):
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
    runner, picker, controls, view
        The app's parts (:class:`~nsmlib.apps._runner.BackgroundRun`,
        :class:`~nsmlib.apps._presets.SurrogatePicker`,
        :class:`~nsmlib.apps._runner.RunControls`,
        :class:`~nsmlib.apps._search_view.SearchView`).
    """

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
        self._defaults = {"surrogate": surrogate, "time_limit": float(time_limit)}
        self._defaults.update(preset=preset, seed=int(seed))
        self.error: BaseException | None = None
        self.tree: Any = None
        self._target = np.zeros(0)
        self._pos: dict[int, tuple[float, int]] = {}
        self._steps: list[int] = []
        self._shown_ids: list[int] = []
        self._grid: Any = None
        self._live_problem: InverseProblem | None = None
        self._limit = float(time_limit)
        self.runner = BackgroundRun(
            self._draw_live, self._finish, self._render_status, name="nsm-explorer", noun="search"
        )
        traitlets.dlink((self.runner, "running"), (self, "running"))
        self.picker = p = SurrogatePicker(
            names,
            ("gray", "reachable", "unreachable"),
            default=f"gray-{GRAY_LEVELS[1]:g}",
            fallback="unreachable",
            seed=seed,
            on_target=self._on_target,
            on_error=self._render_status,
            guard=self.runner.require_idle,
        )
        stop_tip = "stop the search; the best design and the tree so far are kept"
        self.controls = c = RunControls(
            self.runner, "Run", self.run, self.reset, time_limit, stop_tip
        )
        c.lock(*p.controls, c.reset_button)
        self._build_step_controls()
        self.view = SearchView(self._on_node_click)
        self.info = w.HTML(layout=w.Layout(margin="0 0 0 8px", min_height="60px"))
        self.info.add_class("nsm-info")
        self.surrogate_picker, self.preset_picker, self.seed_box = p.controls
        self.description = p.description
        self.run_button, self.stop_button, self.reset_button = c.buttons
        self.time_limit_slider, self.status = c.time_limit_slider, c.status
        steps = [
            self.play,
            self.prev_button,
            self.step_slider,
            self.step_entry.text,
            self.next_button,
            self.node_box,
        ]
        self.export = ExportBar(self._export_context)
        self.widget = AppBox(
            [
                *p.rows(hint=False),
                c.row(),
                c.status,
                w.HBox([*steps, self.step_label, self.step_entry.message], layout=_row()),
                self.view.watch.box,
                self.info,
                self.export.row,
            ],
            self.view.watch,
            "nsm-explorer-app",
        )
        p.select(surrogate, preset=preset)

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

    def _repr_mimebundle_(self, **kwargs: Any) -> dict:
        return self.widget._repr_mimebundle_(**kwargs)

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    figure = Part("view", "figure", "The app's FigureWidget (the explorer dashboard).")
    surrogate = Part("picker", "surrogate", "The selected surrogate.")
    preset_design = Part("picker", "preset_design", "The design behind a reachable target.")
    time_limit = Part("controls", "time_limit", "The time limit in seconds.", settable=True)
    trace = Part("runner", "trace", "Progress events of the running (or last) search.")

    @property
    def target(self) -> np.ndarray:
        """The current target (a copy)."""
        return self._target.copy()

    #: ``select_surrogate(name, preset=None)``: select a surrogate, apply a preset (default: its
    #: default preset)
    select_surrogate = Part("picker", "select", "Select a surrogate and apply a preset.")
    #: ``set_target_preset(name, seed=None)``: apply a preset (``gray-0.45``, ``reachable``,
    #: ``unreachable``); returns the target
    set_target_preset = Part("picker", "apply", "Apply a target preset; returns the target.")

    def set_target(self, values: Any, keep_design: bool = False) -> None:
        """Set a target by hand (one value per output); clears the shown search."""
        v = self.picker.check(values)
        if not keep_design:
            self.picker.mark_custom()
        self._on_target(v, False)

    def _on_target(self, target: np.ndarray, new_surrogate: bool) -> None:
        if new_surrogate:  # the objective grid of a two-input surrogate, the boxes' axes
            self.error, self.state = None, "idle"
            s = self.surrogate
            self._grid = None
            if s.network.input_size == 2:
                from nsmlib.analysis.regions import region_grid

                self._grid = region_grid(s.network, s.lower, s.upper, RESOLUTION)
            self.view.axes(s)
        self._target = np.array(target, dtype=np.float64)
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

    def run(self, blocking: bool = False) -> InversionResult | None:
        """Start a search of the current target; with ``blocking`` wait for its result
        (``None`` if it failed: see :attr:`error`)."""
        self.runner.require_idle()
        s, target, opts = self.surrogate, self.target, self.solve_options()

        def solve(**run: Any) -> InversionResult:
            cons = s.design_constraints()
            problem = InverseProblem(s.network, target, s.lower, s.upper, **cons)
            self._live_problem = problem  # its live tree grows while the search runs
            return problem.solve(**opts, **run)

        self._live_problem, self._limit = None, opts["time_limit"]
        self.error, self.state = None, "running"
        self._clear_search()
        self.runner.start(solve)
        return self.runner.wait() if blocking else None

    stop = Part("controls", "stop", "Ask the running search to stop; its tree is kept.")
    wait = Part("runner", "wait", "``wait(timeout=None)``: the result once the search ended.")

    def reset(self) -> None:
        """Stop any search and restore the defaults."""
        self.controls.halt()
        d = self._defaults
        self.time_limit = d["time_limit"]
        self.picker.select(d["surrogate"], preset=d["preset"], seed=d["seed"])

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

    def _export_context(self) -> dict[str, Any] | None:
        nodes = getattr(self.result, "nodes", 0)
        title = f"{self.surrogate.name}: branch-and-bound, {nodes} nodes"
        return result_context(self.result, self.surrogate, title)

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self.view.progress(trace, until=elapsed)
        tree = getattr(self._live_problem, "live_tree", None)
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

    def _finish(self, res: InversionResult) -> None:
        self.view.progress(res.trace, until=res.seconds)
        self.result, self.tree, self.state = res, res.tree, "done"
        self.export.refresh()
        if self.tree is not None and len(self.tree):
            self._pos = bp.tree_layout(self.tree, MAX_TREE_NODES)
            self._steps = bp.tree_steps(self.tree, MAX_TREE_NODES)
            self.view.finished(self.tree, self._pos)
            self.view.best(self.surrogate, res.x)
            self._set_step_controls()
        self._render_status()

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

    def _render_status(self, error: BaseException | None = None) -> None:
        """The status line (of the ``error`` that just happened, where one is given)."""
        if error is not None:
            self.error, self.state = error, "error"
        self.controls.render(self.state, self.error, self.result, IDLE, self._done_html)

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
