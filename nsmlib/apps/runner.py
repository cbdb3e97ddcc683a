"""One background solve of an app, and the buttons and status line that drive it.

:class:`BackgroundRun` runs a solve through :class:`~nsmlib.methods.run.SolveRun` off the widget
thread, hands its progress events to a callback on the kernel's IO loop (at most every
``redraw_s`` seconds), stops it on request and hands the result (or the error) to a second
callback, once.  Every app holds one (``app.runner``) and passes its callbacks explicitly::

    runner = BackgroundRun(on_progress=draw, on_result=show, on_error=fail)
    runner.start(problem.solve)        # any callable taking ``on_progress`` and ``stop``
    runner.stop()
    result = runner.wait()

:class:`RunControls` holds the run, stop (and reset) buttons, the time-limit slider and the
status line, the buttons and any controls given to :meth:`RunControls.lock` disabled while the
runner runs (``traitlets.dlink`` of :attr:`BackgroundRun.running`).
"""

from __future__ import annotations

import html
import operator
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import ipywidgets as w
import numpy as np
import traitlets

from nsmlib.apps import limits
from nsmlib.apps.settings import fmt, fmt_gap, kernel_loop, row_layout
from nsmlib.apps.typed import TypedEntry
from nsmlib.methods.run import SolveRun
from nsmlib.result import InversionResult, TracePoint, relative_gap

#: seconds between two redraws while a run goes on (at most 5 per second)
REDRAW_S = 0.2

#: result status -> words of the finished status line
STATUS_WORDS = {
    "optimal": "certified optimal",
    "time_limit": "time limit reached, not certified",
    "interrupted": "stopped, not certified",
    "infeasible": "no feasible design",
    "rounded": "continuous optimum rounded onto the grid, not certified on it",
}
_COLORS = {
    "optimal": "#2ca02c",
    "infeasible": "#d62728",
    "error": "#d62728",
    "running": "#1f77b4",
    "solving": "#1f77b4",
    "queued": "#ff7f0e",
}


class BackgroundRun(traitlets.HasTraits):
    """A solve off the widget thread, its progress streamed to ``on_progress``.

    Parameters
    ----------
    on_progress
        ``on_progress(trace, elapsed)`` with the events so far, on the kernel's thread: once at
        the start, then at most every ``redraw_s`` seconds while the solve runs.
    on_result
        ``on_result(result)`` once when the solve ended, on the kernel's thread, before
        :attr:`running` turns false.
    on_error
        ``on_error(exception)`` instead, when the solve raised.
    redraw_s
        Seconds between two progress callbacks.
    name
        Name of the ticker thread.
    noun
        What the app calls a run in its messages.
    queue
        The :class:`~nsmlib.apps.limits.SolveQueue` a solve waits in for a free slot;
        default: the machine's queue when served (``NSM_SERVED=1``), else none.
    """

    #: trait, true from :meth:`start` until ``on_result`` (or ``on_error``) returned
    running = traitlets.Bool(False)
    #: solves ahead of this one in the queue while it waits (0: not waiting)
    queued = traitlets.Int(0)

    def __init__(
        self,
        on_progress: Callable[[list[TracePoint], float], None],
        on_result: Callable[[InversionResult], None],
        on_error: Callable[[BaseException], None],
        redraw_s: float = REDRAW_S,
        name: str = "nsm-run",
        noun: str = "solve",
        queue: limits.SolveQueue | None | bool = True,
    ) -> None:
        super().__init__()
        self.queue = limits.default_queue() if queue is True else queue or None
        #: ``listener(runner)`` on the kernel's thread at the start, at every redraw (queued
        #: or not) and at the end of a solve (the run controls draw the time used)
        self.listeners: list[Callable[[BackgroundRun], None]] = []
        self.on_progress, self.on_result, self.on_error = on_progress, on_result, on_error
        self.redraw_s, self.name, self.noun = float(redraw_s), name, noun
        self.loop = kernel_loop()
        self._lock = threading.Lock()
        self._render_lock = threading.RLock()
        self._events: list[TracePoint] = []
        self._run: SolveRun | None = None
        self._ticker: threading.Thread | None = None
        self._finished = threading.Event()
        self._finished.set()
        self._outcome_ready = threading.Event()
        self._outcome_ready.set()
        self._redraw_pending = False
        self._direct = False
        #: true once :meth:`stop` asked the running solve to stop
        self.stopping = False
        #: progress callbacks of the running (or last) solve
        self.updates = 0
        self.started = 0.0
        self.result: InversionResult | None = None
        self.error: BaseException | None = None

    @property
    def trace(self) -> list[TracePoint]:
        """Progress events of the running (or last) solve received so far."""
        with self._lock:
            return list(self._events)

    @property
    def elapsed(self) -> float:
        """Seconds since the running (or last) solve started."""
        return time.perf_counter() - self.started

    def require_idle(self) -> None:
        """Raise :class:`RuntimeError` while a solve runs."""
        if self.running:
            raise RuntimeError(f"stop the running {self.noun} first")

    def start(self, solve: Callable[..., InversionResult]) -> None:
        """Start ``solve`` (called with ``on_progress`` and ``stop`` keywords, as
        :class:`~nsmlib.methods.run.SolveRun` calls it) in its own thread."""
        if self.running:
            raise RuntimeError(f"a {self.noun} is already running; stop it first")
        with self._lock:
            self._events = []
        self.updates, self.stopping, self._direct, self._redraw_pending = 0, False, False, False
        self.result, self.error = None, None
        self._finished, self._outcome_ready = threading.Event(), threading.Event()
        self.started = time.perf_counter()
        self.queued = 0
        self.running = True
        self._run = SolveRun(self._queued(solve) if self.queue is not None else solve)
        self.redraw()
        self._ticker = threading.Thread(target=self._tick, name=self.name, daemon=True)
        self._ticker.start()

    def stop(self) -> bool:
        """Ask the running solve to stop (its best design so far is kept); ``False`` when none
        runs."""
        if not self.running or self._run is None:
            return False
        self.stopping = True
        self._run.stop()
        if not self._outcome_ready.is_set():
            self._on_ui(self._redraw_once)  # the status line says "stopping" at once
        return True

    def wait(self, timeout: float | None = None) -> InversionResult | None:
        """Wait for the running solve and its ``on_result``; the result (``None`` when the solve
        raised, or after ``timeout`` seconds)."""
        if self._ticker is None:
            return self.result
        if threading.current_thread() is threading.main_thread():
            self._direct = True  # the kernel loop cannot run while we block it
            if not self._outcome_ready.wait(timeout):
                return None
            self._finish_once()
        elif not self._finished.wait(timeout):
            return None
        return self.result

    def redraw(self) -> None:
        """Hand the events so far to ``on_progress`` now (while the solve runs; while it waits
        in the queue only the listeners hear of it)."""
        with self._render_lock:
            if self._finished.is_set():
                return
            if not self.queued:
                self.updates += 1
                self.on_progress(self.trace, self.elapsed)
            self._tell()

    def _tell(self) -> None:
        for listener in list(self.listeners):
            try:
                listener(self)
            except Exception:  # a listener must not stop the solve
                pass

    def _queued(self, solve: Callable[..., InversionResult]) -> Callable[..., InversionResult]:
        """``solve`` run once the queue gave it a slot (its time counts from then)."""
        queue = self.queue

        def wait_then_solve(on_progress: Any, stop: threading.Event) -> InversionResult:
            def waiting(n_ahead: int) -> None:
                self.queued = n_ahead  # the next redraw shows it
                self.started = time.perf_counter()

            try:
                with queue.slot(stop, waiting):
                    self.started, self.queued = time.perf_counter(), 0
                    return solve(on_progress=on_progress, stop=stop)
            finally:
                self.queued = 0

        return wait_then_solve

    # -- ticker thread -----------------------------------------------------------------------
    def _drain(self) -> None:
        got = self._run.events()
        if got:
            with self._lock:
                self._events.extend(got)

    def _tick(self) -> None:
        """Collect events; ask for a redraw at most every :attr:`redraw_s`; then finish."""
        run = self._run
        while not run.done:
            time.sleep(self.redraw_s)
            self._drain()
            if not run.done and not self._redraw_pending:
                self._redraw_pending = True
                self._on_ui(self._redraw_once)
        self._drain()
        self._outcome_ready.set()
        self._on_ui(self._finish_once)

    def _on_ui(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the kernel's thread (directly without a kernel loop)."""
        loop = self.loop
        if loop is None or self._direct or threading.current_thread() is threading.main_thread():
            fn()
        else:
            loop.add_callback(fn)

    def _redraw_once(self) -> None:
        self._redraw_pending = False
        if self._outcome_ready.is_set():
            return
        try:
            self.redraw()
        except Exception:  # a failed redraw must not stop the solve
            pass

    def _finish_once(self) -> None:
        with self._render_lock:
            if self._finished.is_set():
                return
            try:
                try:
                    res, err = self._run.result(timeout=0), None
                except BaseException as exc:  # handed to on_error
                    res, err = None, exc
                self.result, self.error = res, err
                if res is None:
                    self.on_error(err)
                else:
                    with self._lock:
                        self._events = list(res.trace)
                    self.on_result(res)
            finally:
                self.running = False
                self._finished.set()
                self._tell()


def best_so_far(trace: Sequence[TracePoint]) -> tuple[float, float, int]:
    """The best incumbent, the best bound and the most nodes among ``trace``'s events."""
    inc = min((p.incumbent for p in trace), default=np.inf)
    bnd = max((p.bound for p in trace), default=-np.inf)
    nodes = max((p.nodes for p in trace), default=0)
    return inc, bnd, nodes


def state_html(state: str, status: str | None = None, updates: int | None = None) -> str:
    """The ``span.nsm-state`` that opens a status line: its ``data-state`` (``idle``, the
    running state, ``done`` or ``error``), ``data-status`` and ``data-updates``."""
    attrs = f"data-state='{state}'"
    if status is not None:
        attrs += f" data-status='{html.escape(status)}'"
    if updates is not None:
        attrs += f" data-updates='{int(updates)}'"
    label = "ready" if state == "idle" else status if state == "done" and status else state
    color = _COLORS.get(status if state == "done" else state, "#ff7f0e" if status else "")
    style = f" style='color:{color}'" if color else ""
    return f"<span class='nsm-state' {attrs}><b{style}>{html.escape(label)}</b></span>"


def done_html(res: InversionResult, updates: int | None = None) -> str:
    """The start of a finished run's status line: status, its words, objective, bound, gap."""
    word = STATUS_WORDS.get(res.status, res.status.replace("_", " "))
    return (
        f"{state_html('done', res.status, updates)} ({html.escape(word)})"
        f" · objective {fmt(res.objective)} · bound {fmt(res.bound)}"
        f" · <span class='nsm-gap'>gap {fmt_gap(res.gap)}</span> · {res.seconds:.2f} s"
    )


def live_html(
    state: str,
    trace: Sequence[TracePoint],
    elapsed: float,
    limit: float,
    stage: str,
    extra: str = "",
    updates: int | None = None,
) -> str:
    """The status line of a running solve: seconds, incumbent, bound, gap, ``extra``, stage."""
    inc, bnd, _ = best_so_far(trace)
    return (
        f"{state_html(state, updates=updates)} · {elapsed:.1f} s of {limit:.0f} s"
        f" · incumbent {fmt(inc)} · bound {fmt(bnd)} · gap {fmt_gap(relative_gap(inc, bnd))}"
        f"{extra} · <span style='color:#666'>{stage}</span>"
    )


def error_html(err: BaseException | None) -> str:
    """The status line of a failed run (or action)."""
    msg = html.escape(f"{type(err).__name__}: {err}")
    return f"{state_html('error', 'error')} · {msg}"


def queued_html(n_ahead: int) -> str:
    """The status line of a solve that waits for a free slot of the server."""
    return (
        f"{state_html('queued')} · <span class='nsm-queued' data-ahead='{int(n_ahead)}'>"
        f"queued ({int(n_ahead)} ahead)</span> · <span style='color:#666'>the server runs "
        "other visitors' solves; yours starts when a core is free</span>"
    )


class RunControls:
    """The run, stop and (optional) reset buttons, the time-limit slider, the bar of the time
    used and the status line.

    Parameters
    ----------
    runner
        The app's runner: the run button and the locked controls are disabled while it runs,
        the stop button while it does not (or once it was pressed).
    label
        Text of the run button; its CSS class is ``nsm-<label>``.
    on_run
        Called by the run button when no run goes on.
    on_reset
        Called by the reset button (no reset button when ``None``).
    time_limit
        Initial value of the time-limit slider (seconds).
    stop_tip
        Tooltip of the stop button.
    """

    def __init__(
        self,
        runner: BackgroundRun,
        label: str,
        on_run: Callable[[], Any],
        on_reset: Callable[[], Any] | None = None,
        time_limit: float = 20.0,
        stop_tip: str = "stop the solver; the best design so far is kept",
    ) -> None:
        self.runner = runner
        self.run_button = w.Button(description=label, button_style="primary", icon="play")
        self.run_button.add_class(f"nsm-{label.lower()}")
        self.stop_button = w.Button(
            description="Stop", button_style="danger", icon="stop", tooltip=stop_tip
        )
        self.stop_button.add_class("nsm-stop")
        self.buttons: list[w.Button] = [self.run_button, self.stop_button]
        self.reset_button: w.Button | None = None
        if on_reset is not None:
            self.reset_button = w.Button(
                description="Reset", icon="undo", tooltip="restore the defaults"
            )
            self.reset_button.add_class("nsm-reset")
            self.reset_button.on_click(lambda _b: on_reset())
            self.buttons.append(self.reset_button)
        cap = limits.max_solve()
        self.time_limit_slider = w.FloatSlider(
            value=limits.clamp_time(time_limit),
            min=1.0,
            max=cap if cap is not None else max(120.0, float(time_limit)),
            step=1.0,
            description="time limit (s)",
            readout_format=".0f",
            continuous_update=False,
            style={"description_width": "90px"},
            layout=w.Layout(width="330px"),
        )
        self.time_limit_slider.add_class("nsm-time-limit")
        # the slider's own readout would clamp a typed 1e9 in silence: a box that says it
        self.time_limit_entry = TypedEntry(
            self.time_limit_slider, fmt=".0f", width="64px", name="time limit"
        )
        self.status = w.HTML(layout=w.Layout(margin="6px 0 6px 0", min_height="24px"))
        self.status.add_class("nsm-status")
        #: the time used of the time limit (of the running or last solve), beside the status
        self.progress = w.FloatProgress(
            value=0.0,
            min=0.0,
            max=1.0,
            description="time used",
            bar_style="info",
            style={"description_width": "70px"},
            layout=w.Layout(width="230px"),
        )
        self.progress.add_class("nsm-progress")
        self._run_limit, self._run_started = self.time_limit, -1.0
        runner.listeners.append(self._on_tick)
        self.run_button.on_click(lambda _b: None if runner.running else on_run())
        self.stop_button.on_click(lambda _b: self.stop())
        traitlets.dlink((runner, "running"), (self.stop_button, "disabled"), operator.not_)
        self.lock(self.run_button, self.time_limit_slider)

    def lock(self, *widgets: Any) -> None:
        """Disable ``widgets`` while the runner runs."""
        for widget in widgets:
            traitlets.dlink((self.runner, "running"), (widget, "disabled"))

    def stop(self) -> None:
        """Stop the running solve (the stop button greys out until the next run)."""
        if self.runner.stop():
            self.stop_button.disabled = True

    def halt(self, timeout: float = 60.0) -> None:
        """Stop the running solve (if any) and wait up to ``timeout`` seconds for it."""
        if self.runner.running:
            self.stop()
            self.runner.wait(timeout)

    @property
    def time_limit(self) -> float:
        """The time-limit slider's value in seconds (clamped to the server's cap on one solve,
        whatever value the page sent)."""
        return limits.clamp_time(self.time_limit_slider.value)

    @time_limit.setter
    def time_limit(self, value: float) -> None:
        value = limits.clamp_time(value)
        self.time_limit_slider.max = max(self.time_limit_slider.max, float(value))
        self.time_limit_slider.value = float(value)

    def row(self, *extra: Any, margin: str = "8px 0 0 0") -> w.HBox:
        """The buttons, the time-limit slider (``extra`` widgets after them) and the bar of
        the time used in a row."""
        return w.HBox(
            [
                *self.buttons,
                self.time_limit_slider,
                self.time_limit_entry.text,
                self.time_limit_entry.message,
                *extra,
                self.progress,
            ],
            layout=row_layout(margin=margin),
        )

    def _on_tick(self, runner: BackgroundRun) -> None:
        """Draw the time used (and the queue while the solve waits in it)."""
        bar = self.progress
        if runner.running:
            if runner.started != self._run_started:  # a new solve (or it left the queue)
                self._run_started, self._run_limit = runner.started, self.time_limit
            if runner.queued:
                bar.value, bar.bar_style, bar.description = 0.0, "warning", "queued"
                self.status.value = queued_html(runner.queued)
                return
            bar.description, bar.bar_style = "time used", "info"
            bar.value = min(1.0, runner.elapsed / max(self._run_limit, 1e-9))
            return
        res = runner.result
        if res is not None:
            bar.value = min(1.0, float(res.seconds) / max(self._run_limit, 1e-9))
            bar.bar_style = "success" if res.status == "optimal" else "warning"
        elif runner.error is not None:
            bar.bar_style = "danger"

    def show(self, text: str) -> None:
        """Replace the status line."""
        self.status.value = text

    def show_idle(self, text: str) -> None:
        self.status.value = f"{state_html('idle')} · {text}"

    def show_error(self, err: BaseException | None) -> None:
        self.status.value = error_html(err)

    def render(
        self,
        state: str,
        error: BaseException | None,
        result: InversionResult | None,
        idle: str,
        done: Callable[[InversionResult], str],
    ) -> None:
        """The status line of an app that is in ``state``: its error, ``done(result)``, or the
        ``idle`` text (while the runner runs, its progress callback writes the line)."""
        if state == "error":
            self.show_error(error)
        elif result is not None:
            self.show(done(result))
        elif not self.runner.running:
            self.show_idle(idle)
