"""The server-side limits of the apps (:mod:`nsmlib.apps.limits`), no browser: the time limit
clamp, one thread per visitor, the cross-process solve queue, and the bar of the time used."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from nsmlib.apps import limits
from nsmlib.apps.limits import QueueCancelled, SolveQueue, clamp_threads, clamp_time
from nsmlib.apps.runner import BackgroundRun, RunControls
from nsmlib.result import InversionResult


@pytest.fixture
def served(monkeypatch, tmp_path):
    """The environment ``make serve`` gives its kernels: a 5 s cap, one slot."""
    monkeypatch.setenv("NSM_SERVED", "1")
    monkeypatch.setenv("NSM_MAX_SOLVE", "5")
    monkeypatch.setenv("NSM_SOLVE_SLOTS", "1")
    monkeypatch.setenv("NSM_QUEUE_DIR", str(tmp_path / "queue"))
    return tmp_path / "queue"


def _wait_until(cond, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        time.sleep(0.02)


def _result(seconds: float = 0.1) -> InversionResult:
    return InversionResult(
        status="optimal",
        x=None,
        prediction=None,
        objective=0.0,
        bound=0.0,
        gap=0.0,
        seconds=seconds,
        binaries=0,
        unstable=[],
    )


# ------------------------------------------------------------------------------------------
# clamps
# ------------------------------------------------------------------------------------------


def test_nothing_is_clamped_when_not_served(monkeypatch):
    for var in ("NSM_SERVED", "NSM_MAX_SOLVE", "NSM_SOLVE_SLOTS"):
        monkeypatch.delenv(var, raising=False)
    assert clamp_time(1e5) == 1e5
    assert clamp_threads(None) is None and clamp_threads(4) == 4
    assert limits.default_queue() is None
    assert BackgroundRun(print, print, print).queue is None


def test_clamps_when_served(served):
    assert clamp_time(1e5) == 5.0 and clamp_time(2) == 2.0
    for bad in (float("inf"), float("nan"), -3, 0, "x", None):
        assert clamp_time(bad) == 5.0
    assert clamp_threads(None) == 1 and clamp_threads(8) == 1
    q = limits.default_queue()
    assert q.slots == 1 and q.folder == served


def test_a_widget_value_beyond_the_cap_is_clamped(served):
    from nsmlib.apps.inversion import InversionApp

    app = InversionApp(time_limit=20)
    assert app.time_limit == 5.0
    assert app.time_limit_slider.max == 5.0
    # as a page would send it over the websocket: the slider's value trait, beyond its max
    app.time_limit_slider.max = 1e6
    app.time_limit_slider.value = 1e5
    assert app.time_limit == 5.0
    assert app.solve_options() == {"time_limit": 5.0, "threads": 1}


@pytest.mark.parametrize("name", ["selection", "gapwatch", "explorer", "robust"])
def test_every_app_clamps_its_solve_options(served, name):
    if name == "selection":
        from nsmlib.apps.selection import SelectionApp

        app = SelectionApp(time_limit=50, threads=4)
        app.time_limit_slider.value = 1e5
        assert app.time_limit == 5.0
        return  # its options are built inside solve(); the clamp is the same call
    if name == "gapwatch":
        from nsmlib.apps.gapwatch import GapWatchApp as App
    elif name == "explorer":
        from nsmlib.apps.explorer import BranchingExplorerApp as App
    else:
        from nsmlib.apps.robust import RobustDesignsApp as App
    app = App(threads=4)
    app.time_limit_slider.max = 1e6
    app.time_limit_slider.value = 1e5
    opts = app.search_options() if name == "robust" else app.solve_options()
    assert opts["time_limit"] == 5.0
    assert opts["threads"] == 1


# ------------------------------------------------------------------------------------------
# the queue
# ------------------------------------------------------------------------------------------


def test_two_runs_with_one_slot_the_second_waits_queued_one_ahead(served):
    release = threading.Event()
    first_in = threading.Event()

    def slow(on_progress, stop):
        first_in.set()
        release.wait(20)
        return _result()

    def quick(on_progress, stop):
        return _result()

    a = BackgroundRun(lambda t, e: None, lambda r: None, lambda e: None, redraw_s=0.02)
    seen: list[int] = []
    b = BackgroundRun(lambda t, e: None, lambda r: None, lambda e: None, redraw_s=0.02)
    b.listeners.append(lambda run: seen.append(run.queued))
    controls = RunControls(b, "Solve", lambda: None)
    assert a.queue is not None and a.queue.slots == 1
    a.start(slow)
    assert first_in.wait(10)
    b.start(quick)
    _wait_until(lambda: b.queued == 1)
    _wait_until(lambda: "queued (1 ahead)" in controls.status.value)
    assert "data-state='queued'" in controls.status.value
    assert controls.progress.description == "queued"
    assert b.running and b.result is None
    release.set()
    assert a.wait(20) is not None and a.result.status == "optimal"
    assert b.wait(20) is not None and b.result.status == "optimal"
    assert 1 in seen and b.queued == 0
    assert controls.progress.bar_style == "success"


def test_a_queued_run_can_be_stopped(served):
    q = SolveQueue(served, 1, poll_s=0.02)
    stop = threading.Event()
    with q.slot():
        waits: list[int] = []
        t = threading.Timer(0.3, stop.set)
        t.start()
        with pytest.raises(QueueCancelled), q.slot(stop, waits.append):
            pass
        assert waits == [1]
    assert q.busy() == 0
    assert not list(served.glob("ticket-*"))  # the ticket went with it


def test_the_queue_counts_across_processes(tmp_path):
    """A slot held by another process (a kernel) keeps ours waiting; its death frees it."""
    folder = tmp_path / "q"
    q = SolveQueue(folder, 1, poll_s=0.02)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from nsmlib.apps.limits import SolveQueue\n"
            f"q = SolveQueue({str(folder)!r}, 1)\n"
            "with q.slot():\n    print('in', flush=True); time.sleep(60)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "in"
        assert q.busy() == 1
        waits: list[int] = []
        threading.Timer(0.5, holder.kill).start()  # the kernel is culled mid-solve
        t0 = time.monotonic()
        with q.slot(None, waits.append):
            assert time.monotonic() - t0 >= 0.4
        assert waits == [1]
    finally:
        holder.kill()
        holder.wait(10)


def test_waiters_are_served_in_order(tmp_path):
    q = SolveQueue(tmp_path / "q", 1, poll_s=0.02)
    order: list[int] = []
    ahead: dict[int, list[int]] = {1: [], 2: []}

    def waiter(i):
        with q.slot(None, ahead[i].append):
            order.append(i)

    with q.slot():
        t1 = threading.Thread(target=waiter, args=(1,))
        t1.start()
        _wait_until(lambda: ahead[1] == [1])
        t2 = threading.Thread(target=waiter, args=(2,))
        t2.start()
        _wait_until(lambda: ahead[2] == [2])
    t1.join(10)
    t2.join(10)
    assert order == [1, 2]
    assert ahead[2][0] == 2


def test_the_progress_bar_follows_the_time_used(monkeypatch):
    monkeypatch.delenv("NSM_SERVED", raising=False)
    monkeypatch.delenv("NSM_MAX_SOLVE", raising=False)
    release = threading.Event()

    def solve(on_progress, stop):
        release.wait(20)
        return _result(seconds=1.0)

    run = BackgroundRun(lambda t, e: None, lambda r: None, lambda e: None, redraw_s=0.02)
    controls = RunControls(run, "Solve", lambda: None, time_limit=2.0)
    assert controls.progress in controls.row().children
    run.start(solve)
    _wait_until(lambda: controls.progress.value > 0.05)
    assert controls.progress.value <= 1.0 and controls.progress.bar_style == "info"
    release.set()
    run.wait(20)
    assert controls.progress.value == pytest.approx(0.5)
    assert controls.progress.bar_style == "success"
