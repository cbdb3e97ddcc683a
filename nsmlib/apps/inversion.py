r"""App 1: certified inverse design of a shipped surrogate, as an ipywidgets app.

Pick a surrogate from the registry (:func:`nsmlib.surrogates.names`), set a target spectrum
(presets, then one slider per output component), press *Solve*: the exact MILP
:math:`\min_x \|F(x) - t\|_1` runs in a background thread
(:meth:`nsmlib.problem.InverseProblem.solve`), the incumbent and the dual bound stream into a
figure as the gap closes, and the result shows the target against the re-simulated prediction,
the design in its box and the certificate (status, objective, bound, gap).

The notebook ``apps/01-inversion.ipynb`` only creates and displays :class:`InversionApp`; all
the logic lives here so it can be tested without a browser::

    app = InversionApp("demo-peaks-2")
    app.set_preset("reachable", seed=3)
    res = app.solve(blocking=True)
    assert res.status == "optimal"
"""

from __future__ import annotations

import html
import time
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import surrogates
from nsmlib.problem import InverseProblem
from nsmlib.progress import SolveRun
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint, relative_gap

__all__ = ["PRESETS", "InversionApp"]
from nsmlib.apps._figure import FigureMixin
from nsmlib.apps._runner import BackgroundRunMixin, _done_numbers
from nsmlib.apps._settings import (
    DEFAULT_PRESET,
    DEFAULT_TIME_LIMIT,
    PRESETS,
    REFRESH_S,
    _fmt,
    _fmt_gap,
    _row,
)
from nsmlib.apps._targets import TargetMixin


class InversionApp(BackgroundRunMixin, TargetMixin, FigureMixin, traitlets.HasTraits):
    """Pick a surrogate, set a target, solve and certify; the widget is :attr:`widget`.

    Parameters
    ----------
    surrogate
        Name of the shipped surrogate selected first (default: ``"demo-peaks-2"`` when shipped,
        else the first of :func:`nsmlib.surrogates.names`).
    time_limit
        Initial solver time limit in seconds.
    preset
        Initial target preset, a key of :data:`PRESETS`.
    seed
        Seed of the random presets.
    threads
        HiGHS threads (``None``: HiGHS's default).

    Attributes
    ----------
    solving : bool
        Trait, true while a solve runs.
    result : InversionResult or None
        Trait, the last finished result (``None`` before the first, or after a surrogate change).
    state : str
        Trait, ``"idle"``, ``"solving"``, ``"done"`` or ``"error"``.
    widget : ipywidgets.VBox
        The whole app.
    """

    _ticker_name = "nsm-inversion-refresh"
    _busy_trait = "solving"
    _running_state = "solving"
    _redraw_s = REFRESH_S

    solving = traitlets.Bool(False)
    result = traitlets.Any(None, allow_none=True)
    state = traitlets.Unicode("idle")

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = DEFAULT_TIME_LIMIT,
        preset: str = DEFAULT_PRESET,
        seed: int = 0,
        threads: int | None = None,
    ) -> None:
        super().__init__()
        names = surrogates.names()
        if not names:
            raise RuntimeError("no shipped surrogates found")
        if surrogate is None:
            surrogate = "demo-peaks-2" if "demo-peaks-2" in names else names[0]
        if surrogate not in names:
            raise ValueError(f"no shipped surrogate {surrogate!r}; choose one of {names}")
        if preset not in PRESETS or preset == "custom":
            raise ValueError(f"unknown preset {preset!r}; choose one of {list(PRESETS)[:-1]}")
        self.threads = threads
        self._defaults = {
            "surrogate": surrogate,
            "time_limit": float(time_limit),
            "preset": preset,
            "seed": int(seed),
        }
        self._syncing = False  # True while code (not the user) moves the target sliders
        self._init_runner(time_limit)
        self._last_target_draw = 0.0
        self._target_draw_pending = False
        self._solve_target: np.ndarray | None = None
        self._target_edited = False
        self.preset_design: np.ndarray | None = None
        self.sliders: list[w.FloatSlider] = []
        self._target = np.zeros(0)
        self._build_widgets(names)
        self.select_surrogate(surrogate)

    # ------------------------------------------------------------------------------------------
    # widgets
    # ------------------------------------------------------------------------------------------
    def _build_widgets(self, names: list[str]) -> None:
        d = self._defaults
        self.surrogate_picker = w.Dropdown(
            options=names,
            value=d["surrogate"],
            description="Surrogate",
            layout=w.Layout(width="260px"),
        )
        self.surrogate_picker.add_class("nsm-surrogate")
        self.description = w.HTML(layout=w.Layout(margin="0 0 0 12px", flex="1 1 0%"))
        self.description.add_class("nsm-description")

        self.preset_picker = w.Dropdown(
            options=[(label, key) for key, label in PRESETS.items()],
            value=d["preset"],
            description="Target",
            layout=w.Layout(width="460px"),
        )
        self.preset_picker.add_class("nsm-preset")
        self.seed_box = w.BoundedIntText(
            value=d["seed"],
            min=0,
            max=2**31 - 1,
            description="seed",
            layout=w.Layout(width="150px"),
            style={"description_width": "40px"},
        )
        self.seed_box.add_class("nsm-seed")
        self.target_hint = w.HTML(layout=w.Layout(margin="0 0 0 12px"))
        self.sliders_box = w.HBox(
            layout=w.Layout(
                flex_flow="row nowrap",  # one row; many outputs scroll sideways
                overflow="auto hidden",
                padding="4px 0 0 0",
                border="1px solid #e0e0e0",
                width="fit-content",
                max_width="100%",
                min_height="188px",
            )
        )
        self.sliders_box.add_class("nsm-sliders")

        self.solve_button = w.Button(
            description="Solve", button_style="primary", icon="play", tooltip="solve and certify"
        )
        self.solve_button.add_class("nsm-solve")
        self.stop_button = w.Button(
            description="Stop",
            button_style="danger",
            icon="stop",
            disabled=True,
            tooltip="stop the solver; the best design so far is kept",
        )
        self.stop_button.add_class("nsm-stop")
        self.reset_button = w.Button(
            description="Reset", icon="undo", tooltip="restore the defaults"
        )
        self.reset_button.add_class("nsm-reset")
        limit_max = max(120.0, d["time_limit"])
        self.time_limit_slider = w.FloatSlider(
            value=d["time_limit"],
            min=1.0,
            max=limit_max,
            step=1.0,
            description="time limit (s)",
            readout_format=".0f",
            continuous_update=False,
            style={"description_width": "90px"},
            layout=w.Layout(width="380px"),
        )
        self.time_limit_slider.add_class("nsm-time-limit")
        self.status = w.HTML(layout=w.Layout(margin="6px 0 6px 0", min_height="24px"))
        self.status.add_class("nsm-status")

        self.figure_rebuilds = 0
        self.figure = self._new_figure()
        self._figure_box = w.Box([self.figure])
        self.details = w.HTML(layout=w.Layout(margin="0 0 0 8px"))
        self.details.add_class("nsm-details")

        self.surrogate_picker.observe(self._on_surrogate_change, names="value")
        self.preset_picker.observe(self._on_preset_change, names="value")
        self.seed_box.observe(self._on_seed_change, names="value")
        self.solve_button.on_click(self._on_solve_click)
        self.stop_button.on_click(self._on_stop_click)
        self.reset_button.on_click(self._on_reset_click)

        self._root = w.VBox(
            [
                w.HBox(
                    [self.surrogate_picker, self.description],
                    layout=w.Layout(align_items="center", flex_flow="row nowrap"),
                ),
                w.HBox([self.preset_picker, self.seed_box, self.target_hint], layout=_row()),
                self.sliders_box,
                w.HBox(
                    [
                        self.solve_button,
                        self.stop_button,
                        self.reset_button,
                        self.time_limit_slider,
                    ],
                    layout=_row(margin="10px 0 0 0"),
                ),
                self.status,
                self._figure_box,
                self.details,
            ],
            layout=w.Layout(width="100%"),
        )
        self._root.add_class("nsm-inversion-app")

    def display(self) -> None:
        """Display the app in the current notebook output."""
        from IPython.display import display

        display(self.widget)

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    @property
    def surrogate_name(self) -> str:
        """Name of the selected surrogate."""
        return self.surrogate.name

    @property
    def target(self) -> np.ndarray:
        """The current target, one entry per output (a copy).

        The sliders show it; the exact values live here, so a preset is solved exactly as
        computed (a slider view may echo a value back rounded in its last digit).
        """
        return self._target.copy()

    @property
    def time_limit(self) -> float:
        """The solver time limit in seconds (the slider's value)."""
        return float(self.time_limit_slider.value)

    def select_surrogate(self, name: str) -> None:
        """Select a shipped surrogate: rebuild the sliders, apply the preset, clear the result.

        Parameters
        ----------
        name
            One of :func:`nsmlib.surrogates.names`.
        """
        self._require_idle()
        if self.surrogate_picker.value != name:
            if name not in self.surrogate_picker.options:
                raise ValueError(
                    f"no shipped surrogate {name!r}; choose one of "
                    f"{list(self.surrogate_picker.options)}"
                )
            self.surrogate_picker.value = name  # re-enters through _on_surrogate_change
            return
        self.surrogate = surrogates.load(name)
        net = self.surrogate.network
        self.output_axis = self._output_axis()
        self.output_range = self._output_range()
        self.description.value = self._description_html()
        preset = self.preset_picker.value
        preset = DEFAULT_PRESET if preset == "custom" else preset
        # sliders are born at the preset's values: a new slider view may echo its first value
        # back, and an echo of a placeholder value would read as an edit
        self._build_sliders(self.preset_target(preset))
        self._set_preset_picker(preset)
        self._target_edited = False
        self.result = None
        self.error = None
        self.state = "idle"
        self._reset_result_figures()
        assert len(self.sliders) == net.output_size

    def solve(self, blocking: bool = False) -> InversionResult | None:
        """Solve for the current target in a background thread.

        Parameters
        ----------
        blocking
            Wait for the result (the figures are updated as in the app).

        Returns
        -------
        InversionResult or None
            The result when ``blocking``; otherwise ``None`` (see :meth:`wait`).
        """
        return self.run(blocking=blocking)

    def stop(self) -> None:
        """Ask a running solve to stop; it returns the best design found so far.

        HiGHS stops at its next interrupt check, which can take a few seconds; the status line
        says "stopping" meanwhile.
        """
        super().stop()
        if self.solving and not self._outcome_ready.is_set():
            self._on_ui(self._render_live_once)

    def reset(self) -> None:
        """Stop any solve and restore the defaults (surrogate, preset, seed, time limit)."""
        if self.solving:
            self.stop()
            self.wait(timeout=30)
        d = self._defaults
        self.time_limit_slider.value = d["time_limit"]
        self._syncing = True
        try:
            self.seed_box.value = d["seed"]
            self.preset_picker.value = d["preset"]
        finally:
            self._syncing = False
        if self.surrogate_picker.value != d["surrogate"]:
            self.surrogate_picker.value = d["surrogate"]  # rebuilds and applies the preset
        else:
            self.select_surrogate(d["surrogate"])

    def solve_options(self) -> dict[str, Any]:
        """What :meth:`solve` passes to :meth:`nsmlib.problem.InverseProblem.solve`."""
        return {"time_limit": self.time_limit, "threads": self.threads}

    def _start_run(self, opts: dict[str, Any]) -> SolveRun:
        """Solve the surrogate and target of now; the problem is built in the solve's thread,
        so that a failure shows in the status line."""
        s, target = self.surrogate, self.target

        def solve(**run: Any) -> InversionResult:
            problem = InverseProblem(
                s.network, target, s.lower, s.upper, bounds="auto", **s.design_constraints()
            )
            return problem.solve(**opts, **run)

        return SolveRun(solve)

    def _clear_run_view(self) -> None:
        self._solve_target = self.target
        self._target_edited = False
        self._clear_prediction()

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        if trace or self.updates <= 1:  # nothing new to draw before the first trace point
            self._draw_gap(trace, until=elapsed)

    def _live_status(
        self, trace: list[TracePoint], elapsed: float, inc: float, bnd: float, nodes: int
    ) -> str:
        if self._stopping:
            stage = "stopping at the solver's next checkpoint…"
        elif not trace:
            stage = "computing bounds and a starting design…"
        elif not np.isfinite(bnd):
            stage = "building the MILP…"
        else:
            stage = "branch and bound…"
        return (
            "<span class='nsm-state' data-state='solving'>"
            "<b style='color:#1f77b4'>solving</b></span>"
            f" · {elapsed:.1f} s of {self._run_limit:.0f} s · incumbent {_fmt(inc)}"
            f" · bound {_fmt(bnd)} · gap {_fmt_gap(relative_gap(inc, bnd))}"
            f" · <span style='color:#666'>{stage}</span>"
        )

    def _show_result(self, res: InversionResult) -> None:
        self._draw_gap(res.trace, until=res.seconds)
        self._draw_prediction(res)
        self._draw_design(res.x)
        self.details.value = self._details_html(res)
        self.result = res
        self.state = "done"
        self._render_status()

    def _idle_html(self) -> str:
        return (
            "set a target and press <b>Solve</b> to find the design whose prediction "
            "is closest to it (L1), with a certificate of optimality"
        )

    def _done_html(self, res: InversionResult, color: str, word: str) -> str:
        if res.status in ("infeasible", "error"):
            color = "#d62728"
        unstable = ", ".join(str(int(u)) for u in res.unstable)
        stale = (
            " · <b style='color:#ff7f0e'>target edited since this solve: press Solve</b>"
            if self._target_edited
            else ""
        )
        return (
            f"<span class='nsm-state' data-state='done' data-status='{res.status}'>"
            f"<b style='color:{color}'>{html.escape(res.status)}</b></span>"
            f" ({html.escape(word)}) · {_done_numbers(res)} · {res.binaries} binaries"
            f" · unstable ReLUs per layer [{unstable}]{stale}"
        )

    def _details_html(self, res: InversionResult) -> str:
        s = self.surrogate
        rows = []
        ref = self.preset_design
        for i, name in enumerate(s.input_names):
            xv = "–" if res.x is None else f"{res.x[i]:.6g}"
            rv = "" if ref is None else f"<td>{ref[i]:.4g}</td>"
            rows.append(
                f"<tr><td>{html.escape(name)}</td><td><b>{xv}</b></td>{rv}"
                f"<td>[{s.lower[i]:g}, {s.upper[i]:g}]</td></tr>"
            )
        ref_head = "" if ref is None else "<th>preset design</th>"
        timings = ", ".join(f"{k} {v:.2f} s" for k, v in res.timings.items())
        err = ""
        if res.x is not None:
            try:
                q = np.asarray(s.simulate(res.x[None, :]), dtype=float).reshape(-1)
                if q.size == res.prediction.size:
                    err = (
                        "<br>surrogate vs process at the design: max |F(x) − process(x)| = "
                        f"{np.max(np.abs(res.prediction - q)):.3g}"
                    )
            except Exception:
                err = ""
        return (
            "<table style='border-collapse:collapse' cellpadding='3'>"
            f"<tr><th>input</th><th>design</th>{ref_head}<th>box</th></tr>{''.join(rows)}"
            "</table>"
            f"<div style='color:#555;margin-top:6px;font-size:90%'>bounds: {res.bounds_method}"
            f" · timings: {timings}{err}</div>"
        )

    @traitlets.observe("solving")
    def _on_solving(self, change: dict) -> None:
        busy = bool(change["new"])
        self.solve_button.disabled = busy
        self.stop_button.disabled = not busy
        for c in (
            self.surrogate_picker,
            self.preset_picker,
            self.seed_box,
            self.time_limit_slider,
            *self.sliders,
        ):
            c.disabled = busy

    def _on_surrogate_change(self, change: dict) -> None:
        try:
            self.select_surrogate(change["new"])
        except Exception as exc:  # a broken surrogate file: say so instead of freezing
            self.error = exc
            self.state = "error"
            self._render_status()

    def _on_preset_change(self, change: dict) -> None:
        if not self._syncing:
            self.set_preset(change["new"])

    def _on_seed_change(self, change: dict) -> None:
        if not self._syncing and self.preset_picker.value != "custom":
            self.set_preset(self.preset_picker.value)

    def _on_slider_change(self, change: dict) -> None:
        if self._syncing:
            return
        slider = change["owner"]
        try:
            i = self.sliders.index(slider)
        except ValueError:  # a slider of a previous surrogate
            return
        new = float(change["new"])
        if abs(new - self._target[i]) <= 1e-9 * max(1.0, abs(slider.max - slider.min)):
            return  # the view echoing the value back in float round-off, not an edit
        self._target[i] = new
        self._schedule_target_draw()
        self._set_preset_picker("custom")
        self.preset_design = None
        self._target_changed()

    def _schedule_target_draw(self) -> None:
        """Redraw the target curve at most every :data:`REFRESH_S` while a slider moves."""
        now = time.perf_counter()
        wait = self._last_target_draw + REFRESH_S - now
        if self._loop is None or wait <= 0:
            self._last_target_draw = now
            self._draw_target()
        elif not self._target_draw_pending:
            self._target_draw_pending = True
            self._loop.call_later(wait, self._deferred_target_draw)

    def _deferred_target_draw(self) -> None:
        self._target_draw_pending = False
        self._last_target_draw = time.perf_counter()
        self._draw_target()

    def _on_solve_click(self, _button: w.Button) -> None:
        if not self.solving:
            self.solve(blocking=False)

    def _on_stop_click(self, _button: w.Button) -> None:
        self.stop()

    def _on_reset_click(self, _button: w.Button) -> None:
        self.reset()
