"""Server-side limits of the apps' solves, whatever a page sends over its websocket.

``make serve`` starts voila with these environment variables, which its kernels inherit:

``NSM_SERVED=1``
    the apps are served to visitors: every solve runs on one thread and waits for a free slot
    of the :class:`SolveQueue` (one slot per core);
``NSM_MAX_SOLVE``
    the cap on one solve's seconds: :func:`clamp_time` clamps every app's time limit to it;
``NSM_SOLVE_SLOTS``
    solves that may run at once on the machine (default: the cores);
``NSM_QUEUE_DIR``
    the folder of the slot files (default: ``nsm-solve-queue-<uid>`` in the temp folder).

Without them (``make app``, a notebook, the tests) nothing is clamped and nothing queues.

The kernels are separate processes, so the queue is a set of files: a solve holds an exclusive
``flock`` on one of ``N`` slot files while it runs; a solve that finds no free slot writes a
ticket (a file it holds locked, named by the time it arrived), and the tickets older than its
own tell it how many solves are ahead.  The kernel dies, its locks go with it: a crashed or
culled kernel never holds a slot.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import math
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

#: seconds between two looks at the slots while a solve waits for one
POLL_S = 0.2

_SEQ = itertools.count()


def served() -> bool:
    """True when ``make serve`` serves the apps (``NSM_SERVED=1``)."""
    return os.environ.get("NSM_SERVED", "") == "1"


def max_solve() -> float | None:
    """The cap on one solve's seconds (``NSM_MAX_SOLVE``), ``None`` when there is none."""
    raw = os.environ.get("NSM_MAX_SOLVE", "").strip()
    try:
        value = float(raw)
    except ValueError:
        return None
    return value if math.isfinite(value) and value > 0 else None


def clamp_time(seconds: float) -> float:
    """``seconds`` clamped to :func:`max_solve` (a value that is no finite positive number
    becomes the cap itself)."""
    cap = max_solve()
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        value = math.nan
    if cap is None:
        return value
    if not math.isfinite(value) or value <= 0:
        return cap
    return min(value, cap)


CHART_BOUNDS_MIN_S = 0.05
"""Seconds that must be left of a solve's time limit for App 1 to compute the bounds its chart
shows after a solve that needed none (the branch-and-bound, enumeration); with less the chart
goes without them."""


def time_left(started: float, limit: float) -> float:
    """Seconds left of a ``limit`` that began at ``started`` (:func:`time.perf_counter`),
    never negative: whatever a served solve does after its method returned (the bounds its
    chart shows, say) fits in it, so the kernel's whole solve stays within the clamped
    limit."""
    return max(0.0, float(limit) - (time.perf_counter() - started))


def clamp_threads(threads: int | None) -> int | None:
    """One thread per visitor when served, else ``threads`` as given."""
    return 1 if served() else threads


def solve_slots() -> int:
    """Solves that may run at once (``NSM_SOLVE_SLOTS``, default: the cores)."""
    try:
        n = int(os.environ.get("NSM_SOLVE_SLOTS", ""))
    except ValueError:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, int(n or 1))


def queue_dir() -> Path:
    """The folder of the slot files (``NSM_QUEUE_DIR``)."""
    given = os.environ.get("NSM_QUEUE_DIR")
    if given:
        return Path(given)
    return Path(tempfile.gettempdir()) / f"nsm-solve-queue-{os.getuid()}"


def default_queue() -> SolveQueue | None:
    """The machine's :class:`SolveQueue` when served, else ``None`` (no queue)."""
    return SolveQueue(queue_dir(), solve_slots()) if served() else None


class QueueCancelled(RuntimeError):
    """The solve was stopped while it waited in the queue."""


def _try_lock(path: Path, mode: int = fcntl.LOCK_EX) -> int | None:
    """An open descriptor of ``path`` holding a non-blocking ``flock``, or ``None``."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, mode | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _release(fd: int) -> None:
    with contextlib.suppress(OSError):
        fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


class SolveQueue:
    """``slots`` solves at once among every process that uses ``folder``; the others wait in
    the order they came.

    Parameters
    ----------
    folder
        Folder of the slot and ticket files (created).
    slots
        Solves that may run at once.
    poll_s
        Seconds between two looks at the slots while waiting.
    """

    def __init__(self, folder: str | os.PathLike, slots: int, poll_s: float = POLL_S) -> None:
        self.folder = Path(folder)
        self.slots = max(1, int(slots))
        self.poll_s = float(poll_s)
        self.folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        self._slot_paths = [self.folder / f"slot-{i}.lock" for i in range(self.slots)]

    # -- looking -----------------------------------------------------------------------------
    def _tickets(self) -> list[Path]:
        """The live tickets, oldest first (a ticket nobody holds locked is removed)."""
        live = []
        for path in sorted(self.folder.glob("ticket-*.wait")):
            fd = _try_lock(path, fcntl.LOCK_SH)
            if fd is None:
                live.append(path)  # its owner waits
                continue
            with contextlib.suppress(OSError):
                path.unlink()  # its owner died
            _release(fd)
        return live

    def _grab(self) -> tuple[int | None, int]:
        """A held slot (the first free one) and how many slots are busy besides it."""
        held, busy = None, 0
        for path in self._slot_paths:
            fd = _try_lock(path)
            if fd is None:
                busy += 1
            elif held is None:
                held = fd
            else:
                _release(fd)
        return held, busy

    def busy(self) -> int:
        """Slots in use now."""
        fd, busy = self._grab()
        if fd is not None:
            _release(fd)
        return busy

    # -- waiting -----------------------------------------------------------------------------
    @contextlib.contextmanager
    def slot(
        self,
        stop: threading.Event | None = None,
        on_wait: Callable[[int], None] | None = None,
    ) -> Iterator[None]:
        """Hold a slot for the ``with`` block; while none is free call ``on_wait(n_ahead)``
        (each time ``n_ahead`` changes) and wait.  Raise :class:`QueueCancelled` when ``stop``
        is set before a slot came free."""
        fd = self._acquire(stop, on_wait)
        try:
            yield
        finally:
            _release(fd)

    def _acquire(self, stop: threading.Event | None, on_wait: Callable[[int], None] | None) -> int:
        ticket: Path | None = None
        ticket_fd: int | None = None
        shown = -1
        try:
            while True:
                tickets = self._tickets()
                ahead = sum(1 for t in tickets if ticket is None or t.name < ticket.name)
                fd, busy = self._grab()
                if fd is not None and ahead < self.slots - busy:
                    return fd  # a slot is free for us, and for everyone ahead of us
                if fd is not None:
                    _release(fd)
                    busy += 1  # the slot we let go is for someone ahead
                if ticket is None:
                    ticket, ticket_fd = self._ticket()
                n_ahead = max(1, busy + ahead - self.slots + 1)
                if n_ahead != shown and on_wait is not None:
                    shown = n_ahead
                    on_wait(n_ahead)
                if stop is not None:
                    if stop.wait(self.poll_s):
                        raise QueueCancelled("stopped while queued")
                else:
                    time.sleep(self.poll_s)
        finally:
            if ticket is not None:
                with contextlib.suppress(OSError):
                    ticket.unlink()
            if ticket_fd is not None:
                _release(ticket_fd)

    def _ticket(self) -> tuple[Path, int]:
        """A ticket file, locked, named by the time of arrival (created under a temporary name
        and renamed once locked, so nobody takes it for the ticket of a dead process)."""
        name = f"{time.time_ns():020d}-{os.getpid()}-{next(_SEQ)}"
        tmp = self.folder / f"new-{name}.tmp"
        fd = _try_lock(tmp)
        if fd is None:  # cannot happen: nobody else knows the name
            raise RuntimeError(f"could not lock {tmp}")
        final = self.folder / f"ticket-{name}.wait"
        os.rename(tmp, final)
        return final, fd
