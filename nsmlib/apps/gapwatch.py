r"""App 3: watch the gap close, for the MILP alone, the hybrid or the branch-and-bound.

Pick a shipped surrogate and a target (flat gray levels for reflectance surrogates, the
surrogate's own prediction at a seeded random design, or that prediction perturbed out of
reach), a mode and a time limit, press *Start*.  The solve runs off the widget thread through
:meth:`nsmlib.problem.InverseProblem.start`; its progress events
(:class:`~nsmlib.solvers.highs.TracePoint`) grow the incumbent and bound curves live, with
every improving incumbent marked by who found it: HiGHS's own search (``milp``) or a
neural-adjoint design handed to HiGHS during the solve (``adjoint``, the hybrid of
:mod:`nsmlib.hybrid`).  *Stop* interrupts the solver; the best design so far is kept, with its
bound and gap.  The finished (or stopped) solve shows the design in its box and the target
against the re-simulated prediction.

Modes: ``milp`` (HiGHS alone, ``method="milp"``), ``hybrid`` (HiGHS fed by the neural adjoint
running in a second process) and, where :data:`nsmlib.problem.METHODS` has it, ``bab``
(nsmlib's own branch-and-bound).  Every mode starts from scratch (``start=None``) unless the
*gradient start* box is ticked, so the hybrid's head start is visible.

The notebook ``apps/03-gap-watch.ipynb`` only creates and displays :class:`GapWatchApp`; the
logic is tested without a browser::

    app = GapWatchApp("demo-peaks-4")
    app.set_target_preset("reachable", seed=0)
    app.mode = "hybrid"
    res = app.run(blocking=True)
"""

from __future__ import annotations

import html
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import problem as problem_module
from nsmlib import surrogates
from nsmlib.apps._figure import FigureMixin
from nsmlib.apps._presets import GRAY_LEVELS as GRAY_LEVELS  # public here too
from nsmlib.apps._presets import NOISE as NOISE
from nsmlib.apps._presets import PresetMixin
from nsmlib.apps._runner import REDRAW_S, BackgroundRunMixin, _done_numbers
from nsmlib.apps._settings import (
    FIG_HEIGHT,
    FIG_WIDTH,
    _fmt,
    _fmt_gap,
    _row,
)
from nsmlib.apps._targets import TargetMixin
from nsmlib.plots import hybrid as hp
from nsmlib.problem import InverseProblem
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint, relative_gap

__all__ = ["GRAY_LEVELS", "MODES", "REDRAW_S", "GapWatchApp", "available_modes"]

#: mode -> (label, solve options)
MODES: dict[str, tuple[str, dict[str, Any]]] = {
    "milp": ("MILP alone", {"method": "milp", "hybrid": False}),
    "hybrid": ("hybrid (MILP + neural adjoint)", {"method": "milp", "hybrid": True}),
    "bab": ("branch-and-bound", {"method": "bab", "hybrid": False}),
}
#: incumbent sources with a marker trace in the gap panel
SOURCES = ("milp", "adjoint", "bab", "gradient", "polish")


def available_modes() -> list[str]:
    """The modes this nsmlib can run (``bab`` only where the problem module offers it)."""
    return [m for m, (_, opts) in MODES.items() if opts["method"] in problem_module.METHODS]


class GapWatchApp(BackgroundRunMixin, PresetMixin, TargetMixin, FigureMixin, traitlets.HasTraits):
    """Start a solve and watch its incumbent and bound; the widget is :attr:`widget`.

    Parameters
    ----------
    surrogate
        Shipped surrogate selected first (default ``spectral-4ink`` when shipped).
    time_limit
        Initial time limit in seconds.
    mode
        Initial mode, one of :func:`available_modes`.
    preset
        Initial target preset (default: the middle gray for reflectance surrogates, else
        ``reachable``); see :meth:`presets`.
    seed
        Seed of the random presets.
    threads
        HiGHS threads (1: the comparison of the modes is fair on one core).
    bounds
        Bound method of the MILP (see :class:`~nsmlib.problem.InverseProblem`).
    gradient_start
        Start from the gradient design instead of from scratch.

    Attributes
    ----------
    mode : str
        Trait, the selected mode (linked to the toggle).
    running : bool
        Trait, true while a solve runs.
    state : str
        Trait, ``"idle"``, ``"running"``, ``"done"`` or ``"error"``.
    result : InversionResult or None
        The last finished (or stopped) solve.
    updates : int
        Live redraws of the running (or last) solve.
    """

    _ticker_name = "nsm-gapwatch"

    mode = traitlets.Unicode("milp")
    running = traitlets.Bool(False)
    state = traitlets.Unicode("idle")
    result = traitlets.Any(None, allow_none=True)

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = 20.0,
        mode: str = "milp",
        preset: str | None = None,
        seed: int = 0,
        threads: int | None = 1,
        bounds: str = "auto",
        gradient_start: bool = False,
    ) -> None:
        super().__init__()
        names = surrogates.names()
        if not names:
            raise RuntimeError("no shipped surrogates found")
        if surrogate is None:
            surrogate = "spectral-4ink" if "spectral-4ink" in names else names[0]
        if surrogate not in names:
            raise ValueError(f"no shipped surrogate {surrogate!r}; choose one of {names}")
        modes = available_modes()
        if mode not in modes:
            raise ValueError(f"unknown mode {mode!r}; choose one of {modes}")
        self.threads = threads
        self.bounds_method = bounds
        self._defaults = {
            "surrogate": surrogate,
            "time_limit": float(time_limit),
            "mode": mode,
            "preset": preset,
            "seed": int(seed),
            "gradient_start": bool(gradient_start),
        }
        self._init_runner(time_limit)
        self._run_mode = mode
        self._syncing = False
        self.preset_design: np.ndarray | None = None
        self.sliders: list = []  # TargetMixin's; this app sets targets by preset only
        self._target = np.zeros(0)
        self._build_widgets(names, modes)
        self.mode = mode
        self.select_surrogate(surrogate, preset=preset)

    # ------------------------------------------------------------------------------------------
    # widgets
    # ------------------------------------------------------------------------------------------
    def _build_widgets(self, names: list[str], modes: list[str]) -> None:
        d = self._defaults
        self._build_preset_widgets(names)
        self.mode_toggle = w.ToggleButtons(
            options=[(MODES[m][0], m) for m in modes],
            value=d["mode"],
            description="Mode",
            style={"button_width": "auto"},
        )
        self.mode_toggle.add_class("nsm-mode")
        self.gradient_box = w.Checkbox(
            value=d["gradient_start"], description="gradient start", indent=False
        )
        self.gradient_box.add_class("nsm-gradient-start")
        self.start_button = w.Button(description="Start", button_style="primary", icon="play")
        self.start_button.add_class("nsm-start")
        self.stop_button = w.Button(
            description="Stop",
            button_style="danger",
            icon="stop",
            disabled=True,
            tooltip="stop the solver; the best design so far is kept",
        )
        self.stop_button.add_class("nsm-stop")
        self.reset_button = w.Button(description="Reset", icon="undo")
        self.reset_button.add_class("nsm-reset")
        self.status = w.HTML(layout=w.Layout(margin="6px 0 6px 0", min_height="24px"))
        self.status.add_class("nsm-status")
        self.figure_rebuilds = 0
        self.figure = self._new_figure()
        self._figure_box = w.Box([self.figure])
        self.details = w.HTML(layout=w.Layout(margin="0 0 0 8px"))
        self.details.add_class("nsm-details")

        self.mode_toggle.observe(self._on_toggle, names="value")
        self.start_button.on_click(lambda _b: self.run(blocking=False))
        self.stop_button.on_click(lambda _b: self.stop())
        self.reset_button.on_click(lambda _b: self.reset())
        self._root = w.VBox(
            [
                w.HBox([self.surrogate_picker, self.description], layout=_row()),
                w.HBox([self.preset_picker, self.seed_box], layout=_row()),
                w.HBox([self.mode_toggle, self.gradient_box], layout=_row()),
                w.HBox(
                    [
                        self.start_button,
                        self.stop_button,
                        self.reset_button,
                        self.time_limit_slider,
                    ],
                    layout=_row(margin="8px 0 0 0"),
                ),
                self.status,
                self._figure_box,
                self.details,
            ],
            layout=w.Layout(width="100%"),
        )
        self._root.add_class("nsm-gapwatch-app")

    def _new_figure(self, source: Any = None) -> Any:
        """The one FigureWidget: the inversion dashboard plus one marker trace per source."""
        import plotly.graph_objects as go

        if source is None:
            fig = hp.gapwatch_dashboard(
                widget=True, sources=SOURCES, width=FIG_WIDTH, height=FIG_HEIGHT
            )
        else:
            fig = go.FigureWidget(data=list(source.data), layout=source.layout)
        fig.add_class("nsm-figure")
        self._trace_index = {tr.name: i for i, tr in enumerate(fig.data)}
        self._fig_ack_id = -1
        self._fig_unacked_since = None
        fig.observe(self._on_figure_ack, names="_js2py_traceDeltas")
        return fig

    # ------------------------------------------------------------------------------------------
    # surrogate, target, mode
    # ------------------------------------------------------------------------------------------
    @property
    def gradient_start(self) -> bool:
        return bool(self.gradient_box.value)

    @gradient_start.setter
    def gradient_start(self, value: bool) -> None:
        self.gradient_box.value = bool(value)

    def set_target(self, values: Any) -> None:
        """Set a target by hand (one value per output)."""
        v = self._checked_target(values)
        self.preset_design = None
        self._set_target(v)

    def _set_target(self, values: np.ndarray) -> None:
        self._target = np.array(values, dtype=np.float64)
        self.result = None
        self._reset_result_figures()

    @traitlets.validate("mode")
    def _check_mode(self, proposal: dict) -> str:
        modes = available_modes()
        if proposal["value"] not in modes:
            raise traitlets.TraitError(f"unknown mode {proposal['value']!r}; choose one of {modes}")
        return proposal["value"]

    @traitlets.observe("mode")
    def _on_mode(self, change: dict) -> None:
        if self.mode_toggle.value != change["new"]:
            self.mode_toggle.value = change["new"]

    def _on_toggle(self, change: dict) -> None:
        if self.mode != change["new"]:
            self.mode = change["new"]

    def solve_options(self) -> dict[str, Any]:
        """What :meth:`run` passes to :meth:`InverseProblem.start` in the current mode."""
        opts = dict(MODES[self.mode][1])
        opts.update(
            time_limit=self.time_limit,
            threads=self.threads,
            start="gradient" if self.gradient_start else None,
        )
        return opts

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    def _problem(self) -> InverseProblem:
        s = self.surrogate
        return InverseProblem(
            s.network,
            self.target,
            s.lower,
            s.upper,
            bounds=self.bounds_method,
            **s.design_constraints(),
        )

    def _clear_run_view(self) -> None:
        self._run_mode = self.mode
        self._clear_prediction()
        self._draw_design(None)
        self.details.value = ""

    def reset(self) -> None:
        """Stop any solve and restore the defaults."""
        if self.running:
            self.stop()
            self.wait(timeout=60)
        d = self._defaults
        self.time_limit = d["time_limit"]
        self.gradient_start = d["gradient_start"]
        self.mode = d["mode"]
        self._syncing = True
        try:
            self.seed_box.value = d["seed"]
        finally:
            self._syncing = False
        self.select_surrogate(d["surrogate"], preset=d["preset"])

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _draw_gap(self, trace: list[TracePoint], until: float | None = None) -> None:
        """The incumbent and bound curves and the improving incumbents by source."""
        super()._draw_gap(trace, until=until)
        marks = hp.incumbents_by_source(trace)
        with self.figure.batch_update():
            for source in SOURCES:
                tr = self._trace(hp.marker_name(source))
                d = marks.get(source, {"x": [], "y": []})
                tr.x, tr.y = d["x"], d["y"]
        self._note_figure_sent()

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self._draw_gap(trace, until=elapsed)

    def _live_status(
        self, trace: list[TracePoint], elapsed: float, inc: float, bnd: float, nodes: int
    ) -> str:
        if self._stopping:
            stage = "stopping at the solver's next checkpoint…"
        elif not trace:
            stage = "bounds and model…"
        elif not np.isfinite(inc):
            stage = "searching for a first design…"
        else:
            stage = "branch and bound…"
        return (
            f"<span class='nsm-state' data-state='running' data-updates='{self.updates}'>"
            "<b style='color:#1f77b4'>running</b></span>"
            f" · {html.escape(MODES[self._run_mode][0])}"
            f" · {elapsed:.1f} s of {self._run_limit:.0f} s · incumbent {_fmt(inc)}"
            f" · bound {_fmt(bnd)} · gap {_fmt_gap(relative_gap(inc, bnd))}"
            f" · nodes {nodes} · {self._sources_text(trace)}"
            f" · <span class='nsm-updates'>update {self.updates}</span>"
            f" · <span style='color:#666'>{stage}</span>"
        )

    @staticmethod
    def _sources_text(trace: list[TracePoint]) -> str:
        marks = hp.incumbents_by_source(trace)
        if not marks:
            return "no design yet"
        return "incumbents: " + ", ".join(f"{s} {len(d['x'])}" for s, d in marks.items())

    def _show_result(self, res: InversionResult) -> None:
        self._draw_gap(res.trace, until=res.seconds)
        if res.x is not None:
            self._draw_prediction(res)
        self._draw_design(res.x)
        self.details.value = self._details_html(res)
        self.result = res
        self.state = "done"
        self._render_status()

    def _idle_html(self) -> str:
        return "pick a mode and press <b>Start</b> to watch the incumbent and the bound close in"

    def _done_html(self, res: InversionResult, color: str, word: str) -> str:
        nodes = max((p.nodes for p in res.trace), default=0)
        design = "no design found" if res.x is None else "design kept"
        return (
            f"<span class='nsm-state' data-state='done' data-status='{res.status}' "
            f"data-updates='{self.updates}'>"
            f"<b style='color:{color}'>{html.escape(res.status)}</b></span>"
            f" ({html.escape(word)}) · {html.escape(MODES[self._run_mode][0])}"
            f" · {_done_numbers(res)}"
            f" · nodes {nodes} · {self._sources_text(res.trace)} · {design}"
            f" · <span class='nsm-updates'>update {self.updates}</span>"
        )

    def _details_html(self, res: InversionResult) -> str:
        s = self.surrogate
        if res.x is None:
            return "<i>no design: the solve ended before any incumbent</i>"
        rows = "".join(
            f"<tr><td>{html.escape(n)}</td><td><b>{res.x[i]:.6g}</b></td>"
            f"<td>[{s.lower[i]:g}, {s.upper[i]:g}]</td></tr>"
            for i, n in enumerate(s.input_names)
        )
        return (
            "<table style='border-collapse:collapse' cellpadding='3'>"
            f"<tr><th>input</th><th>design</th><th>box</th></tr>{rows}</table>"
            f"<div style='color:#555;margin-top:6px;font-size:90%'>method {res.method} · "
            f"{html.escape(res.message or '')}</div>"
        )

    # ------------------------------------------------------------------------------------------
    # callbacks (widget thread)
    # ------------------------------------------------------------------------------------------
    @traitlets.observe("running")
    def _on_running(self, change: dict) -> None:
        busy = bool(change["new"])
        self.start_button.disabled = busy
        self.stop_button.disabled = not busy
        for c in (
            self.surrogate_picker,
            self.preset_picker,
            self.seed_box,
            self.mode_toggle,
            self.gradient_box,
            self.time_limit_slider,
        ):
            c.disabled = busy
