"""Ctrl-C (SIGINT) as a stop request: the solve returns its best design with status
``interrupted`` instead of dying with a ``KeyboardInterrupt``.

While :func:`sigint_stops` is active in the main thread, a SIGINT sets a
:class:`threading.Event` that every search checks (HiGHS through its interrupt callbacks, the
branch-and-bound and the robustness search between batches, bound tightening between LPs, the
gradient start between targets), so the solve ends at its next check and reports what it has.
A **second** SIGINT while the first one is being honoured raises :class:`KeyboardInterrupt` as
Python's own handler would (the command line then prints ``{"status": "interrupted"}`` without a
design and exits with 130): a solve stuck where no check is reached can still be left at once.

The handler is installed only in the main thread (signal handlers live there), only when SIGINT
still has Python's default handler (a caller's own handler, or ``SIG_IGN`` of a background job,
is left alone), and the previous handler is restored when the outermost block ends.  Nested blocks
(the command line around a solve, a solve around its sub-solves) share the one handler: a SIGINT
sets the events of every active block.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_LOCK = threading.Lock()
_ACTIVE: list[threading.Event] = []
_STATE: dict = {"previous": None, "installed": False, "count": 0}


def _handler(signum, frame) -> None:  # noqa: ARG001  (the signal module's signature)
    _STATE["count"] += 1
    if _STATE["count"] > 1:
        raise KeyboardInterrupt  # the second Ctrl-C: leave at once
    for event in list(_ACTIVE):
        event.set()


def interrupted() -> bool:
    """Whether a SIGINT arrived while a :func:`sigint_stops` block was active (since the
    outermost block began)."""
    return _STATE["count"] > 0


@contextlib.contextmanager
def sigint_stops(stop: threading.Event | None = None) -> Iterator[threading.Event]:
    """Within the block, SIGINT sets ``stop`` (a new event when ``None``), which is yielded.

    Parameters
    ----------
    stop
        The event to set; a solve passes its ``SolveOptions.stop`` so that a caller's own stop
        and Ctrl-C end it the same way.
    """
    event = stop if stop is not None else threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield event  # only the main thread receives signals: nothing to install
        return
    with _LOCK:
        outermost = not _STATE["installed"]
        if outermost:
            if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
                outermost = None  # someone else's handler (or SIG_IGN): leave it
            else:
                _STATE["previous"] = signal.signal(signal.SIGINT, _handler)
                _STATE["installed"], _STATE["count"] = True, 0
        if outermost is not None:
            _ACTIVE.append(event)
            if _STATE["count"] > 0:  # a Ctrl-C already came during an enclosing block
                event.set()
    try:
        yield event
    finally:
        if outermost is not None:
            with _LOCK:
                with contextlib.suppress(ValueError):
                    _ACTIVE.remove(event)
                if outermost:
                    signal.signal(signal.SIGINT, _STATE["previous"] or signal.default_int_handler)
                    _STATE["installed"], _STATE["previous"] = False, None


__all__ = ["interrupted", "sigint_stops"]
