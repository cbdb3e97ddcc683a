"""The shell of a surrogate app: what Apps 1, 3, 4 and 5 share, so that each supplies only its
solve and its drawing (App 2 picks inks from a library, not a surrogate, and has none).

:class:`AppShell` owns

* the surrogate-name check (:func:`~nsmlib.apps.presets.check_surrogate`, through
  :func:`first_surrogate`),
* the surrogate picker (:class:`~nsmlib.apps.presets.SurrogatePicker`: surrogate, target
  preset, seed),
* the background run (:class:`~nsmlib.apps.runner.BackgroundRun`, its ``running`` trait
  followed by the app's),
* the run controls (:class:`~nsmlib.apps.runner.RunControls`: run, stop and reset buttons,
  the time limit, the status line), the picker's widgets locked while a run goes on,
* the target (:meth:`AppShell.set_target`, :attr:`AppShell.target`) and the status line,
* the export bar (:class:`~nsmlib.apps.export.ExportBar`).

An app built on it sets ``idle_text`` (and ``busy_state``, App 1's ``solving``) and supplies
these methods:

``_solver()``
    Read the settings of the next run and return the solve, a callable that
    :meth:`BackgroundRun.start <nsmlib.apps.runner.BackgroundRun.start>` runs off the widget
    thread (it takes ``on_progress`` and ``stop``).
``_clear_for_run()``
    Clear the views before a run starts (the shell has cleared ``result`` and ``error``).
``_draw_for_target(new_surrogate)``
    Draw the new target (and the new surrogate's axes); the shell has set :attr:`AppShell.target`.
``_draw_live(trace, elapsed)``, ``_draw_result(result)``
    Draw the running solve's progress, and its result once it ended.
``_done_html(result)``
    The status line of a finished run.
``_export_title()`` (or ``_export_context()``)
    The title of the exported report (or the whole context of
    :class:`~nsmlib.apps.export.ExportBar`).

and builds its layout from the parts (``picker.rows()``, ``controls.row()``,
``controls.status``, ``export.row``) before it calls ``_select_first()``::

    class MyApp(AppShell):
        idle_text = "press <b>Run</b>"

        def __init__(self, surrogate=None, time_limit=10.0):
            super().__init__(surrogate, surrogates.names(), ("reachable",), "reachable",
                             time_limit=time_limit, run_label="Run", runner_name="nsm-mine")
            self.widget = AppBox([*self.picker.rows(), self.controls.row(), ...], watch, "nsm-x")
            self._select_first()
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import traitlets

from nsmlib.apps.export import ExportBar, result_context
from nsmlib.apps.presets import SurrogatePicker, check_surrogate
from nsmlib.apps.runner import REDRAW_S, BackgroundRun, RunControls
from nsmlib.apps.settings import Part

__all__ = ["AppShell", "first_surrogate"]

STOP_TIP = "stop the solver; the best design so far is kept"


def first_surrogate(
    name: str | None,
    names: Sequence[str],
    preferred: Sequence[str] = (),
    what: str = "shipped surrogate",
) -> str:
    """The surrogate an app selects first.

    Parameters
    ----------
    name
        The surrogate asked for; ``None``: the first of ``preferred`` that is offered, else the
        first of ``names``.
    names
        The surrogates the app offers.
    preferred
        Defaults, best first.
    what
        What the app calls the surrogates it offers, in the errors.

    Raises
    ------
    RuntimeError
        When no surrogate is offered.
    ValueError
        When ``name`` is not one of ``names`` (see :func:`~nsmlib.apps.presets.check_surrogate`).
    """
    if not names:
        raise RuntimeError(f"no {what}s found")
    if name is None:
        return next((n for n in preferred if n in names), names[0])
    return check_surrogate(name, names, what)


class AppShell(traitlets.HasTraits):
    """A surrogate, a target, a background run, its controls and the export of its result.

    Parameters
    ----------
    surrogate
        Surrogate selected first (see :func:`first_surrogate`).
    names
        The surrogates offered.
    presets
        Target presets offered (see :class:`~nsmlib.apps.presets.SurrogatePicker`).
    default_preset
        Preset of a newly selected surrogate (``fallback`` where it is not offered).
    time_limit
        Initial time limit in seconds.
    run_label
        Text of the run button (its CSS class is ``nsm-<label>``).
    runner_name
        Name of the runner's ticker thread.
    preset
        Preset applied to the first surrogate (``None``: ``default_preset``); the reset
        restores it.
    seed
        Seed of the random presets.
    preferred
        Default surrogates, best first, where ``surrogate`` is ``None``.
    what
        What the app calls the surrogates it offers, in the errors.
    fallback
        Preset of a surrogate that does not offer ``default_preset``.
    keep_preset, preset_width
        A newly selected surrogate keeps the current preset; the preset dropdown's width (see
        :class:`~nsmlib.apps.presets.SurrogatePicker`).
    noun
        What the app calls a run in its messages (``solve``, ``search``).
    stop_tip
        Tooltip of the stop button.
    redraw_s
        Seconds between two live redraws.

    Attributes
    ----------
    running : bool
        Trait, true while a run goes on (follows ``runner.running``).
    state : str
        Trait, ``"idle"``, ``"running"`` (``busy_state``), ``"done"`` or ``"error"``.
    result : Any
        Trait, the last finished (or stopped) run's result, ``None`` before one.
    error : BaseException or None
        What the last run (or change) raised.
    runner, picker, controls, export
        The shell's parts (:class:`~nsmlib.apps.runner.BackgroundRun`,
        :class:`~nsmlib.apps.presets.SurrogatePicker`,
        :class:`~nsmlib.apps.runner.RunControls`, :class:`~nsmlib.apps.export.ExportBar`).
    """

    running = traitlets.Bool(False)
    state = traitlets.Unicode("idle")
    result = traitlets.Any(None, allow_none=True)

    #: the idle status line's text (after "idle ·")
    idle_text = ""
    #: ``state`` while a run goes on
    busy_state = "running"

    def __init__(
        self,
        surrogate: str | None,
        names: Sequence[str],
        presets: Sequence[str],
        default_preset: str,
        *,
        time_limit: float,
        run_label: str,
        runner_name: str,
        preset: str | None = None,
        seed: int = 0,
        preferred: Sequence[str] = (),
        what: str = "shipped surrogate",
        fallback: str = "reachable",
        keep_preset: bool = False,
        preset_width: str = "420px",
        noun: str = "solve",
        stop_tip: str = STOP_TIP,
        redraw_s: float = REDRAW_S,
    ) -> None:
        super().__init__()
        name = first_surrogate(surrogate, names, preferred, what)
        self._defaults: dict[str, Any] = {"surrogate": name, "time_limit": float(time_limit)}
        self._defaults.update(preset=preset, seed=int(seed))
        self.error: BaseException | None = None
        self._target = np.zeros(0)
        self.runner = BackgroundRun(
            self._draw_live,
            self._finish,
            self._render_status,
            redraw_s=redraw_s,
            name=runner_name,
            noun=noun,
        )
        traitlets.dlink((self.runner, "running"), (self, "running"))
        self.picker = p = SurrogatePicker(
            names,
            presets,
            default=default_preset,
            fallback=fallback,
            keep_preset=keep_preset,
            seed=seed,
            on_target=self._on_target,
            on_error=self._render_status,
            guard=self.runner.require_idle,
            preset_width=preset_width,
        )
        self.controls = c = RunControls(
            self.runner, run_label, self.run, self.reset, time_limit, stop_tip
        )
        c.lock(*p.controls)
        self.export = ExportBar(self._export_context)
        self.surrogate_picker, self.preset_picker, self.seed_box = p.controls
        self.description = p.description
        self.time_limit_slider, self.status = c.time_limit_slider, c.status
        #: the app's root box, built by the app from the parts
        self.widget: Any = None

    def _select_first(self) -> None:
        """Select the first surrogate and its preset (the app's layout is built)."""
        d = self._defaults
        self.picker.select(d["surrogate"], preset=d["preset"])

    def _repr_mimebundle_(self, **kwargs: Any) -> dict:
        return self.widget._repr_mimebundle_(**kwargs)

    # ------------------------------------------------------------------------------------------
    # surrogate and target
    # ------------------------------------------------------------------------------------------
    surrogate = Part("picker", "surrogate", "The selected surrogate.")
    preset_design = Part("picker", "preset_design", "The design behind a reachable target.")
    time_limit = Part("controls", "time_limit", "The time limit in seconds.", settable=True)
    #: ``select_surrogate(name, preset=None)``: select a surrogate, apply a preset (default: its
    #: default preset)
    select_surrogate = Part("picker", "select", "Select a surrogate and apply a preset.")
    #: ``set_target_preset(name, seed=None)``: apply a preset (``gray-0.45``, ``reachable``,
    #: ...); returns the target
    set_target_preset = Part("picker", "apply", "Apply a target preset; returns the target.")

    @property
    def target(self) -> np.ndarray:
        """The current target (a copy)."""
        return self._target.copy()

    def set_target(self, values: Any, keep_design: bool = False) -> None:
        """Set a target by hand (one value per output); clears the shown run.

        ``keep_design``: keep the preset's design (the picker is not marked ``custom``).
        """
        v = self.picker.check(values)
        if not keep_design:
            self.picker.mark_custom()
        self._on_target(v, False)

    def _on_target(self, target: np.ndarray, new_surrogate: bool) -> None:
        """The picker's target (after a new surrogate where ``new_surrogate``)."""
        if new_surrogate:
            self.error, self.state = None, "idle"
        self._target = np.array(target, dtype=np.float64)
        self.result = None
        self._draw_for_target(new_surrogate)
        self.export.refresh()
        self._render_status()

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    trace = Part("runner", "trace", "Progress events of the running (or last) run.")
    updates = Part("runner", "updates", "Live redraws of the running (or last) run.")
    stop = Part("controls", "stop", "Ask the running run to stop; what it found so far is kept.")
    wait = Part("runner", "wait", "``wait(timeout=None)``: the result once the run ended.")

    def run(self, blocking: bool = False) -> Any:
        """Start a run on the current target; with ``blocking`` wait for its result (``None``
        if it failed: see ``error``)."""
        self.runner.require_idle()
        solve = self._solver()
        self.result, self.error, self.state = None, None, self.busy_state
        self._clear_for_run()
        self.export.refresh()
        self.runner.start(solve)
        return self.runner.wait() if blocking else None

    def reset(self) -> None:
        """Stop any run and restore the defaults (surrogate, preset, seed, time limit and the
        app's own settings)."""
        self.controls.halt()
        d = self._defaults
        self.time_limit = d["time_limit"]
        self._reset_settings()
        self.picker.select(d["surrogate"], preset=d["preset"], seed=d["seed"])

    def _finish(self, res: Any) -> None:
        self.result, self.state = res, "done"
        self.export.refresh()
        self._draw_result(res)
        self._render_status()

    def _render_status(self, error: BaseException | None = None) -> None:
        """The status line (of the ``error`` that just happened, where one is given)."""
        if error is not None:
            self.error, self.state = error, "error"
        self.controls.render(self.state, self.error, self.result, self.idle_text, self._done_html)

    def _export_context(self) -> dict[str, Any] | None:
        """What :class:`~nsmlib.apps.export.ExportBar` exports (``None`` before a result)."""
        if self.result is None:
            return None
        return result_context(self.result, self.surrogate, self._export_title())

    # ------------------------------------------------------------------------------------------
    # what an app supplies
    # ------------------------------------------------------------------------------------------
    def _solver(self) -> Callable[..., Any]:
        raise NotImplementedError

    def _clear_for_run(self) -> None:
        """Clear the views before a run (nothing by default)."""

    def _reset_settings(self) -> None:
        """Restore the app's own settings on reset (nothing by default)."""

    def _draw_for_target(self, new_surrogate: bool) -> None:
        raise NotImplementedError

    def _draw_live(self, trace: list, elapsed: float) -> None:
        raise NotImplementedError

    def _draw_result(self, res: Any) -> None:
        raise NotImplementedError

    def _done_html(self, res: Any) -> str:
        raise NotImplementedError

    def _export_title(self) -> str:
        return self.surrogate.name
