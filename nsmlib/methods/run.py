"""A solve running in the background, read as a stream of progress events.

>>> run = problem.start(time_limit=60, hybrid=True)        # doctest: +SKIP
>>> for event in run:                                       # doctest: +SKIP
...     print(event.seconds, event.incumbent, event.bound, event.gap, event.source)
...     if event.gap < 0.01:
...         run.stop()                                      # the best design so far comes back
>>> result = run.result()                                   # doctest: +SKIP

Each event is a :class:`~nsmlib.result.TracePoint` (time, incumbent objective, dual
bound, gap, nodes, where the incumbent came from).  The solve runs off the caller's thread, so a
widget's page stays responsive; :meth:`SolveRun.stop` interrupts HiGHS (or the
branch-and-bound) at its next callback, and the result still carries the best design, bound and
gap.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterator

from nsmlib.result import TracePoint

_DONE = object()


class SolveRun:
    """A background solve: iterate it for events, :meth:`stop` it, ask for :meth:`result`.

    Parameters
    ----------
    solve
        A callable taking ``on_progress`` and ``stop`` keywords (such as
        :meth:`nsmlib.InverseProblem.solve` with its other options bound).
    on_progress
        Also called with every event, from the solving thread.
    """

    def __init__(
        self,
        solve: Callable[..., object],
        on_progress: Callable[[TracePoint], None] | None = None,
    ) -> None:
        self._events: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._result = None
        self._error: BaseException | None = None
        self._listener = on_progress
        self._thread = threading.Thread(target=self._run, args=(solve,), daemon=True)
        self._thread.start()

    def _emit(self, pt: TracePoint) -> None:
        self._events.put(pt)
        if self._listener is not None:
            self._listener(pt)

    def _run(self, solve) -> None:
        try:
            self._result = solve(on_progress=self._emit, stop=self._stop)
        except BaseException as exc:  # handed to the caller by result()
            self._error = exc
        finally:
            self._events.put(_DONE)

    def __iter__(self) -> Iterator[TracePoint]:
        """Events as they arrive, until the solve ends."""
        while True:
            item = self._events.get()
            if item is _DONE:
                self._events.put(_DONE)  # later iterations end at once too
                return
            yield item

    def events(self, timeout: float = 0.0) -> list[TracePoint]:
        """Every event that arrived so far (waiting up to ``timeout`` for the first)."""
        out = []
        try:
            item = self._events.get(timeout=timeout) if timeout > 0 else self._events.get_nowait()
        except queue.Empty:
            return out
        while True:
            if item is _DONE:
                self._events.put(_DONE)
                return out
            out.append(item)
            try:
                item = self._events.get_nowait()
            except queue.Empty:
                return out

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    def stop(self) -> None:
        """Ask the solve to stop; it returns its best design, bound and gap."""
        self._stop.set()

    def result(self, timeout: float | None = None):
        """The :class:`~nsmlib.result.InversionResult` (waits for the solve to end)."""
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise TimeoutError("the solve is still running")
        if self._error is not None:
            raise self._error
        return self._result
