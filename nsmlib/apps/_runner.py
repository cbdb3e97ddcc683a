"""A solve in the background: start, ticker thread, stop, wait, finish and status lines."""

import html
import threading
import time
from typing import Any

import numpy as np

from nsmlib.apps._settings import FIGURE_ACK_TIMEOUT_S, _fmt, _fmt_gap, _kernel_loop
from nsmlib.problem import InverseProblem
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint

#: seconds between two redraws while a run goes on (at most 5 per second)
REDRAW_S = 0.2

#: result status -> words of the finished status line
STATUS_WORDS = {
    "optimal": "certified optimal",
    "time_limit": "time limit reached, not certified",
    "interrupted": "stopped, not certified",
    "infeasible": "no feasible design",
}


class BackgroundRunMixin:
    """A solve through :meth:`InverseProblem.start <nsmlib.problem.InverseProblem.start>` off
    the widget thread, redrawn by a ticker thread at most every :attr:`_redraw_s` seconds.

    The app provides ``solve_options()`` (with a ``time_limit``), the traits ``running`` (or
    the one :attr:`_busy_trait` names), ``state`` and ``result``, the widgets ``status`` and
    ``stop_button``, and the hooks :meth:`_problem`, :meth:`_clear_run_view`,
    :meth:`_draw_live`, :meth:`_live_status`, :meth:`_show_result`, :meth:`_idle_html` and
    :meth:`_done_html` (and :meth:`_start_run` where the run does not start as
    ``_problem().start(**opts)``).
    """

    #: what the app calls a run in its messages
    _run_noun = "solve"
    #: name of the ticker thread
    _ticker_name = "nsm-run"
    #: collect the last progress events once the run ended, before finishing it
    _drain_when_done = True
    #: the Bool trait that is true while a run goes on
    _busy_trait = "running"
    #: the value of ``state`` while a run goes on
    _running_state = "running"
    #: seconds between two redraws while a run goes on
    _redraw_s = REDRAW_S

    def _init_runner(self, time_limit: float) -> None:
        self._lock = threading.Lock()
        self._render_lock = threading.RLock()
        self._live: list[TracePoint] = []
        self._handle: Any = None
        self._ticker: threading.Thread | None = None
        self._finished = threading.Event()
        self._finished.set()
        self._outcome_ready = threading.Event()
        self._render_pending = False
        self._direct = False
        self._stopping = False
        self._loop = _kernel_loop()
        self._t_start = 0.0
        self._run_limit = float(time_limit)
        self.updates = 0
        self.error: BaseException | None = None

    @property
    def _busy(self) -> bool:
        return bool(getattr(self, self._busy_trait))

    @_busy.setter
    def _busy(self, value: bool) -> None:
        setattr(self, self._busy_trait, value)

    # -- hooks -------------------------------------------------------------------------------
    def _start_run(self, opts: dict[str, Any]) -> Any:
        """Start the solve with ``opts``; returns its :class:`~nsmlib.progress.SolveRun`."""
        return self._problem().start(**opts)

    def _problem(self) -> InverseProblem:
        """The problem a run starts (the current surrogate and target)."""
        raise NotImplementedError

    def _clear_run_view(self) -> None:
        """Forget what the last run showed (called before the new one starts)."""

    def _draw_live(self, trace: list[TracePoint], elapsed: float) -> None:
        """Draw the progress of the running solve."""

    def _live_status(
        self, trace: list[TracePoint], elapsed: float, inc: float, bnd: float, nodes: int
    ) -> str:
        """The status line of the running solve."""
        raise NotImplementedError

    def _show_result(self, res: InversionResult) -> None:
        """Show the finished (or stopped) solve, set :attr:`result` and :attr:`state`."""
        raise NotImplementedError

    def _idle_html(self) -> str:
        """The status line before any run."""
        raise NotImplementedError

    def _done_html(self, res: InversionResult, color: str, word: str) -> str:
        """The status line of a finished run."""
        raise NotImplementedError

    # -- running -----------------------------------------------------------------------------
    def run(self, blocking: bool = False) -> InversionResult | None:
        """Start a solve of the current target.

        Parameters
        ----------
        blocking
            Wait for the result (the figure updates as in the app).

        Returns
        -------
        InversionResult or None
            The result when ``blocking`` (``None`` if the solve failed: see :attr:`error`).
        """
        if self._busy:
            raise RuntimeError(f"a {self._run_noun} is already running; stop it first")
        opts = self.solve_options()
        self._run_limit = float(opts["time_limit"])
        with self._lock:
            self._live = []
        self.updates = 0
        self._stopping = False
        self.error = None
        self.result = None
        self._direct = False
        self._render_pending = False
        self._finished = threading.Event()
        self._outcome_ready = threading.Event()
        self._clear_run_view()
        self._t_start = time.perf_counter()
        self.state = self._running_state
        self._busy = True
        self._handle = self._start_run(opts)
        self._render_live()
        self._ticker = threading.Thread(target=self._tick, name=self._ticker_name, daemon=True)
        self._ticker.start()
        return self.wait() if blocking else None

    def stop(self) -> None:
        """Ask the running solve to stop; the best design so far is kept."""
        if self._busy and self._handle is not None:
            self._stopping = True
            self._handle.stop()
            self.stop_button.disabled = True

    def wait(self, timeout: float | None = None) -> InversionResult | None:
        """Wait for the running solve and its final redraw; returns :attr:`result`."""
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

    @property
    def trace(self) -> list[TracePoint]:
        """Progress events of the running (or last) solve received so far."""
        with self._lock:
            return list(self._live)

    def _require_idle(self) -> None:
        if self._busy:
            raise RuntimeError(f"stop the running {self._run_noun} first")

    # -- ticker thread -----------------------------------------------------------------------
    def _drain(self) -> None:
        got = self._handle.events() if self._handle is not None else []
        if got:
            with self._lock:
                self._live.extend(got)

    def _tick(self) -> None:
        """Ticker thread: collect events, ask for a redraw at most every :attr:`_redraw_s`."""
        handle = self._handle
        while not handle.done:
            time.sleep(self._redraw_s)
            self._drain()
            if not handle.done and not self._render_pending:
                self._render_pending = True
                self._on_ui(self._render_live_once)
        if self._drain_when_done:
            self._drain()
        self._outcome_ready.set()
        self._on_ui(self._finish_once)
        time.sleep(FIGURE_ACK_TIMEOUT_S + 0.5)  # a dead browser model: rebuild the figure
        self._on_ui(self._check_figure)

    def _on_ui(self, fn: Any) -> None:
        """Run ``fn`` on the kernel's thread (directly without a kernel loop)."""
        loop = self._loop
        if loop is None or self._direct or threading.current_thread() is threading.main_thread():
            fn()
        else:
            loop.add_callback(fn)

    def _render_live_once(self) -> None:
        self._render_pending = False
        if self._outcome_ready.is_set():
            return
        try:
            self._render_live()
        except Exception:  # a failed redraw must not stop the solve
            pass

    def _finish_once(self) -> None:
        with self._render_lock:
            if self._finished.is_set():
                return
            try:
                try:
                    res, err = self._handle.result(timeout=0), None
                except BaseException as exc:  # shown in the status line
                    res, err = None, exc
                self._finish(res, err)
            finally:
                self._busy = False
                self._finished.set()

    # -- rendering ---------------------------------------------------------------------------
    def _render_live(self) -> None:
        with self._render_lock:
            if self._finished.is_set() and self.state != self._running_state:
                return
            trace = self.trace
            elapsed = time.perf_counter() - self._t_start
            self.updates += 1
            self._draw_live(trace, elapsed)
            inc = min((p.incumbent for p in trace), default=np.inf)
            bnd = max((p.bound for p in trace), default=-np.inf)
            nodes = max((p.nodes for p in trace), default=0)
            self.status.value = self._live_status(trace, elapsed, inc, bnd, nodes)

    def _finish(self, res: InversionResult | None, err: BaseException | None) -> None:
        if res is None:
            self.error, self.state = err, "error"
            self._render_status()
            return
        with self._lock:
            self._live = list(res.trace)
        self._show_result(res)

    def _render_status(self) -> None:
        if self.state == "error":
            msg = html.escape(f"{type(self.error).__name__}: {self.error}")
            self.status.value = (
                "<span class='nsm-state' data-state='error' data-status='error'>"
                f"<b style='color:#d62728'>error</b></span> · {msg}"
            )
            return
        res = self.result
        if res is None:
            if not self._busy:
                self.status.value = (
                    f"<span class='nsm-state' data-state='idle'><b>ready</b></span> · "
                    f"{self._idle_html()}"
                )
            return
        color = {"optimal": "#2ca02c"}.get(res.status, "#ff7f0e")
        word = STATUS_WORDS.get(res.status, res.status.replace("_", " "))
        self.status.value = self._done_html(res, color, word)


def _done_numbers(res: InversionResult) -> str:
    """Objective, bound, gap and seconds of a finished run."""
    return (
        f"objective {_fmt(res.objective)} · bound {_fmt(res.bound)}"
        f" · <span class='nsm-gap'>gap {_fmt_gap(res.gap)}</span> · {res.seconds:.2f} s"
    )
