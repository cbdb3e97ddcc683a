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

import dataclasses
import html
import time
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import surrogates
from nsmlib.apps._bounds_view import BoundsView
from nsmlib.apps.figure import AppBox, Dashboard
from nsmlib.apps.limits import CHART_BOUNDS_MIN_S, clamp_threads, clamp_time, time_left
from nsmlib.apps.presets import CUSTOM, LABELS
from nsmlib.apps.runner import done_html, live_html
from nsmlib.apps.settings import DEFAULT_TIME_LIMIT, REFRESH_S, Part, design_table, row_layout
from nsmlib.apps.shell import AppShell
from nsmlib.apps.targets import TargetSliders
from nsmlib.apps.upload import ModelUpload
from nsmlib.problem import InverseProblem
from nsmlib.result import InversionResult, TracePoint, relative_gap

__all__ = ["GRID_MODES", "PRESETS", "InversionApp", "rounded_result"]

#: how a surrogate with gridded inputs (integer layer counts, 10 nm shells) is solved
GRID_MODES: dict[str, str] = {
    "integer": "integer (MILP on the grid)",
    "rounded": "rounded (continuous optimum, rounded)",
}

#: target presets of App 1: key -> label shown in the picker
PRESETS: dict[str, str] = {k: LABELS[k] for k in ("simulated", "reachable", "flat", "bump", CUSTOM)}
DEFAULT_PRESET = "simulated"
IDLE = (
    "set a target and press <b>Solve</b> to find the design whose prediction "
    "is closest to it (L1), with a certificate of optimality"
)


class InversionApp(AppShell):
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
        Trait, true while a solve runs (follows ``runner.running``).
    result : InversionResult or None
        Trait, the last finished result (``None`` before the first, or after a surrogate change).
    state : str
        Trait, ``"idle"``, ``"solving"``, ``"done"`` or ``"error"``.
    runner, picker, controls, export
        The shell's parts (see :class:`~nsmlib.apps.shell.AppShell`); the target sliders
        (:class:`~nsmlib.apps.targets.TargetSliders`), ``dashboard``
        (:class:`~nsmlib.apps.figure.Dashboard`), ``bounds_view`` and ``upload`` are the app's
        own.
    widget : AppBox
        The whole app (an :class:`ipywidgets.VBox`).
    """

    solving = traitlets.Bool(False)
    idle_text = IDLE
    busy_state = "solving"

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = DEFAULT_TIME_LIMIT,
        preset: str = DEFAULT_PRESET,
        seed: int = 0,
        threads: int | None = None,
    ) -> None:
        super().__init__(
            surrogate,
            surrogates.names(),
            PRESETS,
            preset,
            time_limit=time_limit,
            run_label="Solve",
            runner_name="nsm-inversion-refresh",
            preset=preset,
            seed=seed,
            preferred=("demo-peaks-2",),
            keep_preset=True,
            preset_width="460px",
            redraw_s=REFRESH_S,
        )
        if preset not in PRESETS or preset == CUSTOM:
            raise ValueError(f"unknown preset {preset!r}; choose one of {list(PRESETS)[:-1]}")
        self.threads = threads
        self._solve_target: np.ndarray | None = None
        self._target_edited = False
        self._limit = float(time_limit)
        traitlets.dlink((self.runner, "running"), (self, "solving"))
        p, c = self.picker, self.controls
        self.target_sliders = TargetSliders(self._on_slider_edit, self._draw_target)
        c.run_button.tooltip = "solve and certify"
        self.runner.observe(self._lock_sliders, names="running")
        self.dashboard = Dashboard()
        self.details = w.HTML(layout=w.Layout(margin="0 0 0 8px"))
        self.details.add_class("nsm-details")
        self.bounds_view = BoundsView()
        self.grid_toggle = w.ToggleButtons(
            options=[(label, key) for key, label in GRID_MODES.items()],
            value="integer",
            description="grid",
            style={"button_width": "300px", "description_width": "35px"},
            layout=w.Layout(display="none"),
        )
        self.grid_toggle.add_class("nsm-grid-mode")
        self.upload = ModelUpload(p.add, self.runner.require_idle)
        c.lock(self.bounds_view.toggle, self.grid_toggle, self.upload.button)
        #: per (surrogate, target): the objective of each grid mode solved (Fig. 5)
        self._grid_objectives: dict[str, float] = {}
        self._grid_key: tuple | None = None
        self._problem: InverseProblem | None = None
        #: ``(label, NetworkBounds)`` the last answer was found on (see :meth:`_bounds_used`)
        self._used_bounds: tuple[str | None, Any] | None = None
        self.target_hint = p.hint
        self.sliders_box = self.target_sliders.box
        self.solve_button, self.stop_button, self.reset_button = c.buttons
        self.widget = AppBox(
            [
                *p.rows(),
                self.upload.row,
                self.sliders_box,
                self.target_sliders.message,
                w.HBox([self.bounds_view.toggle, self.grid_toggle], layout=row_layout()),
                c.row(margin="10px 0 0 0"),
                c.status,
                self.dashboard.watch.box,
                self.details,
                self.export.row,
                self.bounds_view.box,
            ],
            self.dashboard.watch,
            "nsm-inversion-app",
        )
        self._select_first()

    def display(self) -> None:
        """Display the app in the current notebook output."""
        from IPython.display import display

        display(self.widget)

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    figure = Part("dashboard", "figure", "The app's FigureWidget (the dashboard).")
    preset_design = Part("picker", "preset_design", "The design behind a random preset.")
    sliders = Part("target_sliders", "sliders", "One slider per output component.")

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
        return self.target_sliders.values.copy()

    #: ``select_surrogate(name)``: select a shipped surrogate (one of
    #: :func:`nsmlib.surrogates.names`), rebuild the sliders, apply the preset, clear the result
    select_surrogate = Part("picker", "select", "Select a surrogate; clears the result.")

    def set_preset(self, name: str, seed: int | None = None) -> np.ndarray:
        """Apply a target preset (a key or label of :data:`PRESETS`; ``custom`` keeps the
        sliders as they are); ``seed``: a new seed.  Returns the target now set."""
        self.picker.apply(name, seed)
        return self.target

    def set_target(self, values: np.ndarray | list[float], mark_custom: bool = True) -> None:
        """Set the target, one value per output (the sliders' range widens to hold it), and
        redraw it; ``mark_custom``: switch the preset picker to ``custom``."""
        v = np.asarray(values, dtype=np.float64).reshape(-1)
        if v.size != len(self.sliders):
            raise ValueError(f"target has {v.size} entries, the surrogate {len(self.sliders)}")
        if not np.all(np.isfinite(v)):
            raise ValueError("target holds NaN or infinite values")
        self.target_sliders.move(v)
        self._draw_target()
        if mark_custom:
            self._on_slider_edit()

    def _on_target(self, target: np.ndarray, new_surrogate: bool) -> None:
        """The picker's target: new sliders and a cleared result for a new surrogate."""
        p = self.picker
        if new_surrogate:
            self.target_sliders.build(target, p.surrogate, p.output_axis, p.output_range)
            self.result, self.error, self.state = None, None, "idle"
            self.dashboard.reset(p.surrogate, p.output_axis, target, p.preset_design)
            self.details.value = ""
            self.bounds_view.reset(p.surrogate)
            gridded = "grid" in p.surrogate.design_constraints()
            self.grid_toggle.layout.display = None if gridded else "none"
            self.export.refresh()
        else:
            self.target_sliders.move(target)
            self._draw_target()
        self._target_edited = False
        self._target_changed()

    def _on_slider_edit(self) -> None:
        self.picker.mark_custom()
        self._target_changed()

    def _draw_target(self) -> None:
        self.dashboard.draw_target(self.picker.output_axis, self.target)

    def _target_changed(self) -> None:
        """Mark the shown result as stale when the target differs from the solved one."""
        if self.result is not None and self._solve_target is not None:
            self._target_edited = not np.array_equal(self.target, self._solve_target)
        self._render_status()

    def _lock_sliders(self, change: dict) -> None:
        for sl in self.sliders:
            sl.disabled = bool(change["new"])

    # ------------------------------------------------------------------------------------------
    # solving
    # ------------------------------------------------------------------------------------------
    def solve_options(self) -> dict[str, Any]:
        """What :meth:`solve` passes to :meth:`nsmlib.problem.InverseProblem.solve`."""
        return {"time_limit": clamp_time(self.time_limit), "threads": clamp_threads(self.threads)}

    @property
    def bounds_method(self) -> str:
        """The bound method of the next solve (a key of :func:`nsmlib.bounds.compute_bounds`)."""
        return self.bounds_view.method

    @bounds_method.setter
    def bounds_method(self, value: str) -> None:
        self.bounds_view.method = value

    @property
    def grid_mode(self) -> str:
        """``integer`` (the MILP on the grid) or ``rounded`` (the continuous optimum rounded
        onto the grid); it matters only for a surrogate with gridded inputs."""
        return str(self.grid_toggle.value)

    @grid_mode.setter
    def grid_mode(self, value: str) -> None:
        if value not in GRID_MODES:
            raise ValueError(f"unknown grid mode {value!r}; one of {list(GRID_MODES)}")
        self.grid_toggle.value = value

    def constraints(self) -> tuple[dict[str, Any], bool]:
        """The design constraints the next solve passes, and whether it rounds afterwards."""
        c = dict(self.surrogate.design_constraints())
        rounding = "grid" in c and self.grid_mode == "rounded"
        if rounding:
            c.pop("grid")
        return c, rounding

    def load_model(self, name: str, content: bytes) -> Any:
        """Read an uploaded model file (``.onnx`` or ``.pt``, see :mod:`nsmlib.apps.upload`)
        and select it; ``None`` (and a message beside the upload button) when refused."""
        return self.upload.load(name, content)

    def solve(self, blocking: bool = False) -> InversionResult | None:
        """Solve for the current target in a background thread.

        Parameters
        ----------
        blocking
            Wait for the result (the figures are updated as in the app).

        Returns
        -------
        InversionResult or None
            The result when ``blocking`` (``None`` if the solve failed: see :attr:`error`);
            otherwise ``None`` (see :meth:`wait`).
        """
        return self.run(blocking)

    def _solver(self) -> Any:
        """The solve of the current target (see :meth:`~nsmlib.apps.shell.AppShell.run`)."""
        s, target, opts = self.surrogate, self.target, self.solve_options()
        method, (constraints, rounding) = self.bounds_method, self.constraints()

        def solve(**run: Any) -> InversionResult:
            started = time.perf_counter()  # the whole solve, bounds included, fits the limit
            # built in the solve's thread, so that a failure shows in the status line
            problem = InverseProblem(
                s.network, target, s.lower, s.upper, bounds=method, **constraints
            )
            self._problem = problem
            # a chosen bound method means the MILP on those bounds (one binary per unstable
            # ReLU); ``auto`` lets the portfolio pick (the branch-and-bound brings its own)
            chosen = {} if method == "auto" else {"method": "milp"}
            res = problem.solve(**opts, **chosen, **run)
            self._used_bounds = self._bounds_used(problem, res, started, opts, run.get("stop"))
            return rounded_result(res, s) if rounding else res

        self._limit = opts["time_limit"]
        self._solve_target, self._target_edited = target, False
        return solve

    def _clear_for_run(self) -> None:
        self.dashboard.clear_prediction()
        self._problem, self._used_bounds = None, None

    @staticmethod
    def _bounds_used(problem, res, started, opts, stop) -> tuple[str, Any] | None:
        """``(label, NetworkBounds)`` for the chart: the bounds the answer was found on, so
        that the chart and the status line count the same unstable ReLUs.

        The MILP uses :attr:`~nsmlib.problem.InverseProblem.bounds` (one binary per unstable
        ReLU); the branch-and-bound (``auto``'s pick on a small box) builds no MILP, so it has
        no binaries, and splits the input box from CROWN bounds on the whole box (its root),
        computed again here (milliseconds).  Enumeration uses no bounds: the chart then shows
        ``auto``'s bounds, labelled as not used, within what is left of the limit.
        """
        method = str(res.method)
        if not problem.bounds_pending and res.bounds_method == problem.bounds.method:
            return None, problem.bounds
        if res.bounds_method == "crown" and res.binaries == 0:
            from nsmlib.bounds import compute_bounds

            lo, up = problem.space.bound_box()
            return f"{method}: CROWN root", compute_bounds(problem.network, lo, up, "crown")
        left = time_left(started, opts["time_limit"])
        if problem.bounds_pending and left > CHART_BOUNDS_MIN_S:
            problem.bounds_within(min(5.0, opts["time_limit"] / 4, left), stop)
        if problem.bounds_pending:
            return None
        return f"not used by {method}", problem.bounds

    #: ask a running solve to stop; it returns the best design found so far (HiGHS stops at its
    #: next interrupt check, which can take a few seconds; the status line says "stopping")
    stop = Part("controls", "stop", "Ask a running solve to stop; the best design is kept.")

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        if trace or self.runner.updates <= 1:  # nothing new to draw before the first event
            self.dashboard.draw_gap(trace, until=elapsed)
        if self.runner.stopping:
            stage = "stopping at the solver's next checkpoint…"
        elif not trace:
            stage = "computing bounds and a starting design…"
        elif not any(np.isfinite(p.bound) for p in trace):
            stage = "building the MILP…"
        else:
            stage = "branch and bound…"
        self.controls.show(live_html("solving", trace, elapsed, self._limit, stage))

    def _draw_result(self, res: InversionResult) -> None:
        self.dashboard.show(res, self.surrogate, self.picker.output_axis, self.preset_design)
        self.details.value = self._details_html(res)
        used = self._used_bounds
        if used is not None:
            label, bounds = used
            self.bounds_view.add(self.bounds_view.method, bounds, label)
        if "grid" in self.surrogate.design_constraints() and res.x is not None:
            key = (self.surrogate.name, self._solve_target.tobytes())
            if key != self._grid_key:
                self._grid_key, self._grid_objectives = key, {}
            self._grid_objectives["rounded" if res.status == "rounded" else "integer"] = float(
                res.objective
            )

    def _export_context(self) -> dict[str, Any] | None:
        res = self.result
        if res is None or self._solve_target is None:
            return None
        notes = [f"bounds: {res.bounds_method}", f"target preset: {self.picker.preset}"]
        if res.message:
            notes.append(res.message)
        return {"result": res, "target": self._solve_target, "surrogate": self.surrogate,
                "notes": notes}  # fmt: skip

    def _done_html(self, res: InversionResult) -> str:
        stale = (
            " · <b style='color:#ff7f0e'>target edited since this solve: press Solve</b>"
            if self._target_edited
            else ""
        )
        return f"{done_html(res)} · {self._binaries_html(res)}{self._grid_html()}{stale}"

    @staticmethod
    def _binaries_html(res: InversionResult) -> str:
        """Binaries and unstable ReLUs, saying which bounds they count and why a method
        without a MILP has no binaries."""
        unstable = ", ".join(str(int(u)) for u in res.unstable)
        method = str(res.method)
        if res.binaries == 0 and method.startswith(("bab", "decomposition")):
            return (
                f"{html.escape(method)}: 0 binaries (no MILP: the branch-and-bound splits the"
                f" input box instead) · unstable ReLUs per layer [{unstable}] under"
                f" {html.escape(res.bounds_method)} bounds on the whole box (its root)"
            )
        if res.binaries == 0 and not res.unstable:
            return f"{html.escape(method)}: 0 binaries (no MILP, no bounds used)"
        return (
            f"{html.escape(method)}: {res.binaries} binaries (one per unstable ReLU)"
            f" · unstable ReLUs per layer [{unstable}] under {html.escape(res.bounds_method)}"
            " bounds"
        )

    def _grid_html(self) -> str:
        """The integer optimum against the rounded continuous optimum (the paper's Fig. 5),
        once both were solved for this target."""
        g = self._grid_objectives
        if not g:
            return ""
        attrs = " ".join(f"data-{k}='{v:.9g}'" for k, v in g.items())
        text = " vs ".join(f"{k} {v:.4g}" for k, v in sorted(g.items()))
        if len(g) == 2 and g["integer"] > 0:
            text += f" (rounding costs {100 * (g['rounded'] / g['integer'] - 1):+.0f} %)"
        return f" · <span class='nsm-grid-compare' {attrs}>{html.escape(text)}</span>"

    def _details_html(self, res: InversionResult) -> str:
        s = self.surrogate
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
        note = f"bounds: {res.bounds_method} · timings: {timings}{err}"
        return design_table(s, res.x, self.preset_design, note)


def rounded_result(res: InversionResult, surrogate: Any) -> InversionResult:
    r"""The continuous optimum ``res`` rounded onto ``surrogate``'s grid (the paper's Fig. 5).

    The design is moved to the nearest grid point that keeps the design constraints
    (:func:`nsmlib.design.snap.snap_designs`: a fixed total is restored step by step), then
    re-simulated.  The continuous problem's dual bound stays a valid bound, since the grid's
    designs are among the continuous ones, so the gap says how far the rounded design may be
    from the integer optimum; the status is ``"rounded"``.
    """
    from nsmlib.design.snap import snap_designs
    from nsmlib.design.space import as_design_space

    if res.x is None:
        return res
    net = surrogate.network
    space = as_design_space(net, surrogate.lower, surrogate.upper, **surrogate.design_constraints())
    x = snap_designs(space, res.x)[0]
    pred = net.forward(x)
    target = np.asarray(res.target, dtype=float)
    obj = float(np.abs(pred - target).sum())
    return dataclasses.replace(
        res,
        status="rounded",
        x=x,
        prediction=pred,
        objective=obj,
        gap=relative_gap(obj, res.bound),
        method=f"{res.method}+rounding",
        milp_objective=res.objective,
        message=(
            f"continuous optimum {res.objective:.6g} ({res.status}, gap "
            f"{100 * res.gap:.2f} %) rounded onto the grid: {obj:.6g}"
        ),
    )
