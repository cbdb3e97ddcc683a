r"""App 3: watch the gap close, for the MILP alone, the hybrid or the branch-and-bound.

Pick a shipped surrogate and a target (flat gray levels for reflectance surrogates, the
surrogate's own prediction at a seeded random design, or that prediction perturbed out of
reach), a mode and a time limit, press *Start*.  The solve runs off the widget thread through
:meth:`nsmlib.problem.InverseProblem.start`; its progress events
(:class:`~nsmlib.result.TracePoint`) grow the incumbent and bound curves live, with
every improving incumbent marked by who found it: HiGHS's own search (``milp``) or a
neural-adjoint design handed to HiGHS during the solve (``adjoint``, the hybrid of
:mod:`nsmlib.methods.hybrid`).  *Stop* interrupts the solver; the best design so far is kept,
with its bound and gap.  The finished (or stopped) solve shows the design in its box and the
target against the re-simulated prediction.

Every finished (or stopped) run on the same surrogate and target is kept
(:mod:`nsmlib.apps.runs`, at most :data:`~nsmlib.apps.runs.MAX_RUNS`, the oldest dropped):
its incumbent (solid) and bound (dashed) stay in the gap panel, one colour per run, under the
live run's curves, as the paper's Fig. 6 compares the MILP alone with the hybrid on one
target; a table under the figure lists them (mode, status, objective, bound, gap, seconds to
the best incumbent, seconds).  *Clear runs* forgets them; another surrogate or target does
too.

Modes: ``milp`` (HiGHS alone, ``method="milp"``), ``hybrid`` (HiGHS fed by the neural adjoint
running in a second process) and, where :data:`nsmlib.problem.METHODS` has it, ``bab``
(nsmlib's own branch-and-bound).  By default every mode starts from a gradient design
(the *gradient start* box, ticked): after at most :data:`BOUNDS_S` seconds of bounds and a
fraction of a second of gradient search, the first incumbent is that design (source
``gradient``), so a design shows within about two seconds.  Untick it and every mode starts
from scratch (``start=None``): on the gray targets of the spectral surrogates the MILP alone
then finds no design within the default 20 s, and the hybrid's designs come only once the
adjoint's process has started and found one (seconds, more on a busy machine).

The notebook ``apps/03-gap-watch.ipynb`` only creates and displays :class:`GapWatchApp`; the
logic is tested without a browser::

    app = GapWatchApp("demo-peaks-4")
    app.set_target_preset("reachable", seed=0)
    app.mode = "hybrid"
    res = app.run(blocking=True)
    app.run_history          # [KeptRun(mode="hybrid", status="optimal", ...)]
"""

from __future__ import annotations

import html
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib import problem as problem_module
from nsmlib import surrogates
from nsmlib.apps.figure import AppBox, Dashboard
from nsmlib.apps.limits import clamp_threads, clamp_time
from nsmlib.apps.presets import GRAY_LEVELS as GRAY_LEVELS  # public here too
from nsmlib.apps.presets import NOISE as NOISE
from nsmlib.apps.runner import REDRAW_S, done_html, live_html
from nsmlib.apps.runs import MAX_RUNS, KeptRun, RunsPanel, problem_key
from nsmlib.apps.settings import Part, design_table, row_layout
from nsmlib.apps.shell import AppShell
from nsmlib.plots import hybrid as hp
from nsmlib.problem import InverseProblem
from nsmlib.result import InversionResult, TracePoint

__all__ = ["GRAY_LEVELS", "MAX_RUNS", "MODES", "REDRAW_S", "GapWatchApp", "available_modes"]

#: mode -> (label, solve options)
MODES: dict[str, tuple[str, dict[str, Any]]] = {
    "milp": ("MILP alone", {"method": "milp", "hybrid": False}),
    "hybrid": ("hybrid (MILP + neural adjoint)", {"method": "milp", "hybrid": True}),
    "bab": ("branch-and-bound", {"method": "bab", "hybrid": False}),
}
#: incumbent sources with a marker trace in the gap panel
SOURCES = ("milp", "adjoint", "bab", "gradient", "polish")
#: seconds of LP tightening of the bounds (``auto``): the start (and so the first design) comes
#: after the bounds, so a short budget shows a design within about two seconds
BOUNDS_S = 2.0
IDLE = "pick a mode and press <b>Start</b> to watch the incumbent and the bound close in"


def available_modes() -> list[str]:
    """The modes this nsmlib can run (``bab`` only where the problem module offers it)."""
    return [m for m, (_, opts) in MODES.items() if opts["method"] in problem_module.METHODS]


class GapWatchApp(AppShell):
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
        ``reachable``); see ``picker.presets()``.
    seed
        Seed of the random presets.
    threads
        HiGHS threads (1: the comparison of the modes is fair on one core).
    bounds
        Bound method of the MILP (see :class:`~nsmlib.problem.InverseProblem`).
    gradient_start
        Start from the gradient design (the default: a design within seconds) instead of from
        scratch.

    Attributes
    ----------
    mode : str
        Trait, the selected mode (linked to the toggle).
    running : bool
        Trait, true while a solve runs (follows ``runner.running``).
    state : str
        Trait, ``"idle"``, ``"running"``, ``"done"`` or ``"error"``.
    result : InversionResult or None
        The last finished (or stopped) solve.
    run_history : list of KeptRun
        The finished (or stopped) runs kept on the current surrogate and target, oldest first.
    runner, picker, controls, export
        The shell's parts (see :class:`~nsmlib.apps.shell.AppShell`).
    dashboard, runs
        The app's own parts (:class:`~nsmlib.apps.figure.Dashboard`,
        :class:`~nsmlib.apps.runs.RunsPanel`).
    """

    mode = traitlets.Unicode("milp")
    idle_text = IDLE

    def __init__(
        self,
        surrogate: str | None = None,
        time_limit: float = 20.0,
        mode: str = "milp",
        preset: str | None = None,
        seed: int = 0,
        threads: int | None = 1,
        bounds: str = "auto",
        gradient_start: bool = True,
    ) -> None:
        super().__init__(
            surrogate,
            surrogates.names(),
            ("gray", "reachable", "unreachable"),
            f"gray-{GRAY_LEVELS[1]:g}",
            time_limit=time_limit,
            run_label="Start",
            runner_name="nsm-gapwatch",
            preset=preset,
            seed=seed,
            preferred=("spectral-4ink",),
        )
        modes = available_modes()
        if mode not in modes:
            raise ValueError(f"unknown mode {mode!r}; choose one of {modes}")
        self.threads = threads
        self.bounds_method = bounds
        self._defaults.update(mode=mode, gradient_start=bool(gradient_start))
        self._run: dict[str, Any] = {"mode": mode, "time_limit": float(time_limit), "key": None}
        self.mode_toggle = w.ToggleButtons(
            options=[(MODES[m][0], m) for m in modes],
            value=mode,
            description="Mode",
            style={"button_width": "auto"},
        )
        self.mode_toggle.add_class("nsm-mode")
        self.gradient_box = w.Checkbox(
            value=bool(gradient_start), description="gradient start", indent=False
        )
        self.gradient_box.add_class("nsm-gradient-start")
        c = self.controls
        c.lock(self.mode_toggle, self.gradient_box)
        self.mode = mode
        traitlets.link((self, "mode"), (self.mode_toggle, "value"))
        self.dashboard = Dashboard(sources=SOURCES, runs=MAX_RUNS)
        self.runs = RunsPanel(self.dashboard, MAX_RUNS)
        c.lock(self.runs.clear_button)
        self.details = w.HTML(layout=w.Layout(margin="0 0 0 8px"))
        self.details.add_class("nsm-details")
        self.start_button, self.stop_button, self.reset_button = c.buttons
        self.widget = AppBox(
            [
                *self.picker.rows(hint=False),
                w.HBox([self.mode_toggle, self.gradient_box], layout=row_layout()),
                c.row(),
                c.status,
                self.dashboard.watch.box,
                self.runs.box,
                self.details,
                self.export.row,
            ],
            self.dashboard.watch,
            "nsm-gapwatch-app",
        )
        self._select_first()

    # ------------------------------------------------------------------------------------------
    # surrogate, target, mode
    # ------------------------------------------------------------------------------------------
    figure = Part("dashboard", "figure", "The app's FigureWidget (dashboard and sources).")
    gradient_start = Part("gradient_box", "value", "Start from the gradient design.", True)

    @property
    def run_history(self) -> list[KeptRun]:
        """The runs kept on the current surrogate and target, oldest first."""
        return self.runs.runs

    def clear_runs(self) -> None:
        """Forget the kept runs (what *Clear runs* does)."""
        self.runs.clear()

    def _draw_for_target(self, new_surrogate: bool) -> None:
        p = self.picker
        self.runs.set_problem(problem_key(p.surrogate.name, self._target))
        self.dashboard.reset(p.surrogate, p.output_axis, self._target, p.preset_design)
        self.details.value = ""

    @traitlets.validate("mode")
    def _check_mode(self, proposal: dict) -> str:
        modes = available_modes()
        if proposal["value"] not in modes:
            raise traitlets.TraitError(f"unknown mode {proposal['value']!r}; choose one of {modes}")
        return proposal["value"]

    def solve_options(self) -> dict[str, Any]:
        """What :meth:`run` passes to :meth:`InverseProblem.solve` in the current mode."""
        opts = dict(MODES[self.mode][1])
        opts.update(
            time_limit=clamp_time(self.time_limit),
            threads=clamp_threads(self.threads),
            start="gradient" if self.gradient_start else None,
        )
        return opts

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    def _solver(self) -> Any:
        """The solve of the current target in the current mode (see
        :meth:`~nsmlib.apps.shell.AppShell.run`)."""
        s, target, opts = self.surrogate, self.target, self.solve_options()
        bounds = self.bounds_method

        def solve(**run: Any) -> InversionResult:
            cons = s.design_constraints()
            problem = InverseProblem(
                s.network, target, s.lower, s.upper, bounds=bounds, bounds_budget=BOUNDS_S, **cons
            )
            return problem.solve(**opts, **run)

        key = problem_key(s.name, target)
        self._run = {"mode": self.mode, "time_limit": opts["time_limit"], "key": key}
        return solve

    def _clear_for_run(self) -> None:
        self.dashboard.clear_prediction()
        self.dashboard.draw_design(self.surrogate, None, self.preset_design)
        self.details.value = ""

    def _reset_settings(self) -> None:
        d = self._defaults
        self.gradient_start = d["gradient_start"]
        self.mode = d["mode"]

    def reset(self) -> None:
        """Stop any solve and restore the defaults (the kept runs are forgotten)."""
        super().reset()
        self.runs.clear()

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        self.dashboard.draw_gap(trace, until=elapsed)
        if self.runner.stopping:
            stage = "stopping at the solver's next checkpoint…"
        elif not trace:
            stage = "bounds and model…"
        elif not any(np.isfinite(p.incumbent) for p in trace):
            stage = "searching for a first design…"
        else:
            stage = "branch and bound…"
        u = self.runner.updates
        extra = (
            f" · {html.escape(MODES[self._run['mode']][0])}"
            f" · nodes {max((p.nodes for p in trace), default=0)} · {self._sources_text(trace)}"
            f" · <span class='nsm-updates'>update {u}</span>"
        )
        limit = self._run["time_limit"]
        self.controls.show(live_html("running", trace, elapsed, limit, stage, extra, updates=u))

    @staticmethod
    def _sources_text(trace: list[TracePoint]) -> str:
        marks = hp.incumbents_by_source(trace)
        if not marks:
            return "no design yet"
        return "incumbents: " + ", ".join(f"{s} {len(d['x'])}" for s, d in marks.items())

    def _draw_result(self, res: InversionResult) -> None:
        mode, key = self._run["mode"], self._run["key"]
        if key == problem_key(self.surrogate.name, self._target):  # else: not comparable
            self.runs.keep(mode, MODES[mode][0], res, key)
        self.dashboard.show(res, self.surrogate, self.picker.output_axis, self.preset_design)
        self.details.value = self._details_html(res)

    def _export_title(self) -> str:
        return f"{self.surrogate.name}: {MODES[self._run['mode']][0]}"

    def _done_html(self, res: InversionResult) -> str:
        nodes = max((p.nodes for p in res.trace), default=0)
        design = "no design found" if res.x is None else "design kept"
        u = self.runner.updates
        return (
            f"{done_html(res, updates=u)} · {html.escape(MODES[self._run['mode']][0])}"
            f" · nodes {nodes} · {self._sources_text(res.trace)} · {design}"
            f" · <span class='nsm-updates'>update {u}</span>"
        )

    def _details_html(self, res: InversionResult) -> str:
        if res.x is None:
            return "<i>no design: the solve ended before any incumbent</i>"
        note = f"method {res.method} · {html.escape(res.message or '')}"
        return design_table(self.surrogate, res.x, note=note)
