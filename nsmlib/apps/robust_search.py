"""The search of App 5 (:mod:`nsmlib.apps.robust`), apart from its widgets.

:func:`search` asks the neural adjoint for candidate designs, then certifies each one's worst
case in turn on a one-worker pool, publishing every row to a :class:`Live` record that the
widget thread reads; a set ``stop`` event ends it between (or during) worst cases.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: default eps: this fraction of the smallest input range
EPS_FRACTION = 0.01
#: candidates at most, and seconds per worst case at most (a served page is shared)
MAX_COUNT = 16
MAX_TIME_LIMIT = 60.0
#: seconds of the neural-adjoint search, and its starts (per candidate asked, at least 48)
SEARCH_S = 5.0
STARTS_PER_CANDIDATE = 8
MIN_STARTS = 48
#: candidates closer than this (largest difference, as a fraction of each input's range) are one
MIN_DISTANCE = 0.02
#: seconds between two looks at a running worst case (for Stop)
POLL_S = 0.05


@dataclass(frozen=True)
class Progress:
    """One event of a running search: ``stage`` (``candidates``, ``worst`` or ``error``), the
    worst cases ``done`` of ``total``, at ``seconds`` since the start."""

    seconds: float
    stage: str
    done: int
    total: int


@dataclass
class RobustSearch:
    """A finished (or stopped) search of :class:`RobustDesignsApp`.

    Attributes
    ----------
    status
        ``optimal`` (every worst case certified), ``time_limit`` (some not certified) or
        ``interrupted`` (stopped before every worst case ran).
    rows
        One per candidate, sorted by nominal error: ``index`` (the place, 0 = best nominal),
        ``design``, ``objective`` (nominal error) and, once its worst case ran, ``worst``,
        ``bound``, ``gap``, ``status``, ``seconds``, ``method``, ``result``
        (:class:`~nsmlib.robustness.RobustnessResult`); ``status`` ``stopped`` without them.
    """

    status: str
    target: np.ndarray
    eps: float
    count: int
    time_limit: float
    method: str
    rows: list[dict]
    seconds: float
    search_seconds: float
    trace: list[Progress] = field(default_factory=list)

    @property
    def designs(self) -> np.ndarray:
        """The candidates ``(m, n)``, best nominal error first."""
        return np.array([r["design"] for r in self.rows])

    @property
    def certified(self) -> int:
        return sum(r.get("status") == "optimal" for r in self.rows)

    def most_robust(self) -> dict | None:
        """The row of the smallest finite bound (``None`` when none has one)."""
        done = [r for r in self.rows if np.isfinite(r.get("bound", np.inf))]
        return min(done, key=lambda r: (r["bound"], r["index"])) if done else None


class Live:
    """What a running search shares with the widget thread: its rows, under a lock."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.rows: list[dict] = []
        self.version = 0
        self.stage = "search"
        self.current = -1

    def publish(self, rows: list[dict]) -> None:
        with self.lock:
            self.rows = rows
            self.version += 1

    def update(self, i: int, **values: Any) -> None:
        with self.lock:
            self.rows[i] = {**self.rows[i], **values}
            self.version += 1

    def snapshot(self) -> tuple[int, list[dict]]:
        with self.lock:
            return self.version, [dict(r) for r in self.rows]


def _l1(net: Any, x: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.abs(np.atleast_2d(net.forward(x)) - target).sum(axis=1)


def search(
    net: Any,
    target: np.ndarray,
    lo: np.ndarray,
    up: np.ndarray,
    opts: dict[str, Any],
    live: Live,
    pool: Any,
    on_progress: Any,
    stop: threading.Event,
) -> RobustSearch:
    """Candidates, then their worst cases, with the options of
    :meth:`~nsmlib.apps.robust.RobustDesignsApp.search_options`.

    The candidates (:func:`candidate_rows`) are published to ``live`` at once, then each one's
    worst case is certified in turn (:func:`certify_rows`); ``on_progress`` gets a
    :class:`Progress` after the candidates and after every worst case.  A set ``stop`` ends the
    search between (or during) worst cases: the rows left are marked ``stopped``
    (:func:`close_rows`).
    """
    t0 = time.perf_counter()
    events: list[Progress] = []

    def emit(stage: str) -> None:
        done = sum("bound" in r or r.get("status") == "error" for r in live.rows)
        ev = Progress(time.perf_counter() - t0, stage, done, len(live.rows))
        events.append(ev)
        on_progress(ev)

    live.publish(candidate_rows(net, target, lo, up, opts, pool, stop))
    search_s = time.perf_counter() - t0
    emit("candidates")
    certify_rows(net, target, lo, up, opts, live, pool, stop, emit)
    status, rows = close_rows(live)
    return RobustSearch(
        status=status,
        target=target,
        eps=opts["eps"],
        count=opts["count"],
        time_limit=opts["time_limit"],
        method=opts["method"],
        rows=rows,
        seconds=time.perf_counter() - t0,
        search_seconds=search_s,
        trace=events,
    )


def candidate_rows(
    net: Any,
    target: np.ndarray,
    lo: np.ndarray,
    up: np.ndarray,
    opts: dict[str, Any],
    pool: Any,
    stop: threading.Event,
) -> list[dict]:
    """The neural adjoint's distinct candidates (:func:`~nsmlib.heuristics.adjoint.adjoint_designs`
    on ``pool``, every start kept), one row each, sorted by nominal error: ``index``,
    ``design``, ``objective``."""
    from nsmlib.heuristics.adjoint import adjoint_designs

    found: Future = pool.submit(
        adjoint_designs,
        net,
        target,
        lo,
        up,
        count=opts["count"],
        starts=opts["starts"],
        min_distance=MIN_DISTANCE,
        seed=opts["seed"],
        time_budget=opts["search_s"],
        stop=stop,
    )
    X, _ = found.result()  # the search honours stop itself
    nominal = _l1(net, X, target)
    order = np.argsort(nominal, kind="stable")
    return [
        {"index": i, "design": X[k].copy(), "objective": float(nominal[k])}
        for i, k in enumerate(order)
    ]


def certify_rows(
    net: Any,
    target: np.ndarray,
    lo: np.ndarray,
    up: np.ndarray,
    opts: dict[str, Any],
    live: Live,
    pool: Any,
    stop: threading.Event,
    emit: Callable[[str], None],
) -> None:
    """Certify the worst case of each of ``live``'s rows in turn
    (:func:`~nsmlib.robustness.worst_case` on ``pool``), updating the row and calling
    ``emit("worst")`` (``emit("error")`` for a worst case that failed) as each one ends; return
    when ``stop`` is set (a worst case that was running runs out in the pool, its result
    dropped)."""
    from nsmlib.robustness import worst_case

    for i, row in enumerate(list(live.rows)):
        if stop.is_set():
            return
        live.stage, live.current = "worst", i
        job = pool.submit(
            worst_case,
            net,
            row["design"],
            target,
            opts["eps"],
            lo,
            up,
            time_limit=opts["time_limit"],
            threads=opts["threads"],
            method=opts["method"],
            seed=opts["seed"],
        )
        while not job.done() and not stop.wait(POLL_S):
            pass
        if not job.done():
            return  # stopped: that worst case runs out in the pool, its result dropped
        try:
            r = job.result()
        except Exception as exc:  # one failed worst case: say so, go on
            live.update(i, status="error", message=f"{type(exc).__name__}: {exc}")
            emit("error")
            continue
        live.update(
            i,
            worst=float(r.objective),
            bound=float(r.bound),
            gap=float(r.gap),
            status=r.status,
            seconds=float(r.seconds),
            method=r.method,
            result=r,
        )
        emit("worst")


def close_rows(live: Live) -> tuple[str, list[dict]]:
    """Mark the rows whose worst case did not run ``stopped``; the search's status
    (``interrupted`` where any did not run, else ``optimal`` where every worst case is
    certified, else ``time_limit``) and the rows."""
    live.current = -1
    rows = live.snapshot()[1]
    pending = [i for i, r in enumerate(rows) if "bound" not in r and "status" not in r]
    for i in pending:
        live.update(i, status="stopped")
    rows = live.snapshot()[1]
    if pending:
        status = "interrupted"
    elif all(r.get("status") == "optimal" for r in rows):
        status = "optimal"
    else:
        status = "time_limit"
    return status, rows
