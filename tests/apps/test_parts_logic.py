"""The parts every app is built from, without a browser: the background runner and its
controls, the figure watchdog, the surrogate picker and the target sliders."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import ipywidgets as w
import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib import surrogates
from nsmlib.apps.figure import FigureWatchdog
from nsmlib.apps.presets import GRAY_LEVELS, SurrogatePicker
from nsmlib.apps.runner import BackgroundRun, RunControls, best_so_far
from nsmlib.apps.targets import TargetSliders
from nsmlib.result import TracePoint


class Recorder:
    """The runner's callbacks, recording what they got."""

    def __init__(self) -> None:
        self.progress: list[list[TracePoint]] = []
        self.results: list = []
        self.errors: list[BaseException] = []

    def runner(self, **kw) -> BackgroundRun:
        return BackgroundRun(
            lambda trace, _elapsed: self.progress.append(trace),
            self.results.append,
            self.errors.append,
            **kw,
        )


def _events(n: int, dt: float = 0.02):
    """A solve (as :class:`~nsmlib.methods.run.SolveRun` calls it) emitting ``n`` improving
    events ``dt`` seconds apart; it stops early when asked to."""

    def solve(on_progress, stop):
        trace = []
        for i in range(n):
            if stop.is_set():
                break
            pt = TracePoint(float(i), 10.0 - i, float(i) / 2, "milp", nodes=i)
            trace.append(pt)
            on_progress(pt)
            time.sleep(dt)
        return SimpleNamespace(trace=trace, stopped=stop.is_set())

    return solve


# ------------------------------------------------------------------------------------------
# BackgroundRun
# ------------------------------------------------------------------------------------------


def test_runner_streams_events_in_order_then_reports_the_result():
    rec = Recorder()
    runner = rec.runner(redraw_s=0.01)
    assert not runner.running and runner.wait() is None
    runner.start(_events(15))
    assert runner.running
    with pytest.raises(RuntimeError, match="already running"):
        runner.start(_events(1))
    with pytest.raises(RuntimeError, match="stop the running solve"):
        runner.require_idle()
    res = runner.wait(timeout=10)
    assert res is not None and rec.results == [res] and rec.errors == []
    assert not runner.running and not res.stopped
    # every progress callback saw a prefix of the events, in order, each longer or as long
    assert len(rec.progress) == runner.updates >= 2
    assert rec.progress[0] == []  # the first one at the start, before any event
    for a, b in zip(rec.progress, rec.progress[1:], strict=False):
        assert b[: len(a)] == a
    seconds = [p.seconds for p in rec.progress[-1]]
    assert seconds == sorted(seconds) and rec.progress[-1] == res.trace[: len(seconds)]
    assert runner.trace == res.trace and len(res.trace) == 15
    assert best_so_far(res.trace) == (-4.0, 7.0, 14)
    assert runner.wait() is res  # waiting again: the same result at once


def test_runner_stops_and_keeps_what_was_found():
    rec = Recorder()
    runner = rec.runner(redraw_s=0.01)
    assert runner.stop() is False  # nothing runs
    runner.start(_events(10_000, dt=0.005))
    deadline = time.perf_counter() + 10
    while len(runner.trace) < 3:
        assert time.perf_counter() < deadline, "no events"
        time.sleep(0.01)
    assert runner.stop() is True and runner.stopping
    res = runner.wait(timeout=10)
    assert res is not None and res.stopped and 3 <= len(res.trace) < 10_000
    assert rec.results == [res] and not runner.running


def test_runner_hands_an_error_to_on_error():
    rec = Recorder()
    runner = rec.runner()

    def broken(on_progress, stop):
        raise ValueError("boom")

    runner.start(broken)
    assert runner.wait(timeout=10) is None
    assert rec.results == [] and [str(e) for e in rec.errors] == ["boom"]
    assert isinstance(runner.error, ValueError) and not runner.running


def test_runner_from_another_thread_waits_for_on_result():
    rec = Recorder()
    runner = rec.runner(redraw_s=0.01)
    runner.start(_events(5))
    got = []
    t = threading.Thread(target=lambda: got.append(runner.wait(timeout=10)))
    t.start()
    t.join(15)
    assert got and got[0] is not None and rec.results == got


# ------------------------------------------------------------------------------------------
# RunControls: widgets dlinked to the runner
# ------------------------------------------------------------------------------------------


def test_controls_follow_the_runner():
    rec = Recorder()
    runner = rec.runner(redraw_s=0.01)
    resets = []
    controls = RunControls(
        runner, "Start", lambda: runner.start(_events(10_000, 0.005)), lambda: resets.append(1)
    )
    other = w.Checkbox()
    controls.lock(other)
    run, stop, reset = controls.buttons
    assert "nsm-start" in run._dom_classes and "nsm-stop" in stop._dom_classes
    assert not run.disabled and stop.disabled and not other.disabled
    run.click()
    assert runner.running
    assert run.disabled and not stop.disabled and other.disabled
    assert controls.time_limit_slider.disabled
    run.click()  # no second run while one goes on
    stop.click()
    assert stop.disabled and runner.stopping  # greyed out once pressed
    controls.halt()
    assert not runner.running
    assert not run.disabled and stop.disabled and not other.disabled
    controls.time_limit = 500
    assert controls.time_limit == 500 and controls.time_limit_slider.max >= 500
    controls.show_idle("hello")
    assert "data-state='idle'" in controls.status.value and "hello" in controls.status.value
    controls.show_error(RuntimeError("bad"))
    assert "data-state='error'" in controls.status.value and "RuntimeError: bad" in (
        controls.status.value
    )
    reset.click()
    assert len(resets) == 1
    assert RunControls(runner, "Solve", lambda: None).reset_button is None


# ------------------------------------------------------------------------------------------
# FigureWatchdog
# ------------------------------------------------------------------------------------------


def _figure() -> go.FigureWidget:
    return go.FigureWidget(
        data=[go.Scatter(x=[0, 1], y=[0, 1], name="a"), go.Scatter(x=[], y=[], name="b")]
    )


def test_watchdog_rebuilds_a_figure_whose_browser_stopped_acknowledging():
    clicks = []
    watch = FigureWatchdog(_figure, clicks={"b": lambda *a: clicks.append(a)}, max_rebuilds=1)
    fig = watch.figure
    assert watch.box.children == (fig,) and "nsm-figure" in fig._dom_classes
    with watch.edit():
        watch.trace("b").x, watch.trace("b").y = [1, 2], [3, 4]
    assert watch.unacked_since is None  # no browser view ever rendered it: nothing to wait for
    watch.on_ack({"new": {"trace_edit_id": fig._last_trace_edit_id}})  # a view rendered it
    with watch.edit():
        watch.trace("a").y = [5, 6]
    assert watch.unacked_since is not None  # that edit waits for its acknowledgement
    assert watch.check() is False  # not for long enough yet
    watch.on_ack({"new": {"trace_edit_id": fig._last_trace_edit_id}})
    assert watch.unacked_since is None  # acknowledged
    with watch.edit():
        watch.trace("a").y = [7, 8]
    watch.unacked_since -= 60  # ... for a minute
    assert watch.check() is True and watch.rebuilds == 1
    new = watch.figure
    assert new is not fig and watch.box.children == (new,)
    assert [t.name for t in new.data] == ["a", "b"] and list(new.data[0].y) == [7, 8]
    assert list(watch.trace("b").x) == [1, 2]
    assert new.data[1]._click_callbacks  # the click handler moved to the new figure
    # the new figure has no browser view yet: edits wait for nothing; rebuilds are capped
    with watch.edit():
        watch.trace("a").y = [9, 9]
    assert watch.unacked_since is None
    watch.ack_id, watch.unacked_since = 0, time.perf_counter() - 60
    assert watch.check() is False and watch.figure is new


# ------------------------------------------------------------------------------------------
# SurrogatePicker
# ------------------------------------------------------------------------------------------


class PickerApp:
    """What an app hands a picker: its target and error callbacks."""

    def __init__(self, **kw) -> None:
        self.targets: list[tuple[np.ndarray, bool]] = []
        self.errors: list[BaseException] = []
        kw.setdefault("presets", ("gray", "reachable", "unreachable"))
        kw.setdefault("default", "gray-0.45")
        self.picker = SurrogatePicker(
            surrogates.names(),
            on_target=lambda t, new: self.targets.append((t, new)),
            on_error=self.errors.append,
            **kw,
        )


def test_picker_presets_give_targets_of_the_output_size():
    app = PickerApp()
    p = app.picker
    p.select("spectral-4ink")
    n = surrogates.load("spectral-4ink").network.output_size
    assert list(p.presets()) == [f"gray-{g:g}" for g in GRAY_LEVELS] + ["reachable", "unreachable"]
    assert p.preset == "gray-0.45" and p.preset_picker.value == "gray-0.45"
    assert len(app.targets) == 1 and app.targets[0][1] is True
    assert np.all(app.targets[0][0] == 0.45)
    for name in p.presets():
        t = p.preset_target(name, seed=4)
        assert t.shape == (n,) and np.all(np.isfinite(t))
        assert np.array_equal(t, p.preset_target(name, seed=4))  # seeded
    p.select("demo-peaks-4")  # no gray levels for a non-reflectance surrogate
    assert list(p.presets()) == ["reachable", "unreachable"] and p.preset == "reachable"
    t = p.preset_target("reachable", seed=1)
    assert t.shape == (16,) and np.allclose(p.surrogate.network.forward(p.preset_design), t)
    with pytest.raises(ValueError, match="unknown preset"):
        p.preset_target("gray-0.45")


def test_picker_widgets_follow_its_state_and_report_edits_once():
    app = PickerApp(
        presets=("simulated", "reachable", "flat", "bump", "custom"),
        default="simulated",
        keep_preset=True,
    )
    p = app.picker
    p.select("demo-peaks-2")
    assert p.dropdown.value == "demo-peaks-2" and "demo-peaks-2" in p.description.value
    app.targets.clear()
    # code applies a preset and a seed: the widgets follow, the app hears of it once
    t = p.apply("bump", seed=5)
    assert (p.preset_picker.value, p.seed_box.value) == ("bump", 5)
    assert len(app.targets) == 1 and np.array_equal(app.targets[0][0], t)
    assert "bump" in p.hint.value
    # the user's edits: the seed box, the preset dropdown, the surrogate dropdown
    p.seed_box.value = 6
    assert p.seed == 6 and len(app.targets) == 2 and not np.array_equal(app.targets[1][0], t)
    p.preset_picker.value = "flat"
    assert p.preset == "flat" and len(app.targets) == 3 and np.ptp(app.targets[2][0]) == 0
    p.dropdown.value = "demo-peaks-4"
    assert p.surrogate.name == "demo-peaks-4" and len(app.targets) == 4
    assert app.targets[3][1] is True and p.preset == "flat"  # kept for the new surrogate
    # a target set by hand
    p.mark_custom()
    assert p.preset_picker.value == "custom" and p.preset_design is None
    assert len(app.targets) == 4  # custom computes nothing
    assert p.apply("custom") is None and len(app.targets) == 4
    p.dropdown.value = "demo-peaks-2"  # custom is not kept: the default preset
    assert p.preset == "simulated" and p.preset_design is not None
    # labels work as keys; errors in the widgets reach the app
    assert p.apply("flat level") is not None and p.preset == "flat"
    with pytest.raises(ValueError, match="unknown preset"):
        p.apply("nonsense")
    with pytest.raises(ValueError, match="no shipped surrogate"):
        p.select("nonsense")
    assert p.check(np.zeros(16)).shape == (16,)
    with pytest.raises(ValueError, match="finite"):
        p.check([np.nan] * 16)


def test_picker_guard_blocks_changes():
    def busy():
        raise RuntimeError("stop the running solve first")

    app = PickerApp(guard=busy)
    with pytest.raises(RuntimeError):
        app.picker.select("demo-peaks-2")
    app.picker.dropdown.value = "demo-peaks-4"  # the user's edit: reported, not raised
    assert [str(e) for e in app.errors] == ["stop the running solve first"]


# ------------------------------------------------------------------------------------------
# TargetSliders
# ------------------------------------------------------------------------------------------


def test_sliders_tell_edits_from_code():
    edits, draws = [], []
    sliders = TargetSliders(lambda: edits.append(1), lambda: draws.append(1))
    s = surrogates.load("demo-peaks-2")
    axis = np.arange(s.network.output_size, dtype=float)
    sliders.build(np.full(16, 0.3), s, axis, (0.0, 1.0))
    assert len(sliders.sliders) == 16 and len(sliders.box.children) == 16
    # each slider over its typed-value box (which says when a typed value is out of range)
    assert [c.children for c in sliders.box.children] == [
        (sl, e.text) for sl, e in zip(sliders.sliders, sliders.entries, strict=True)
    ]
    sliders.move(np.linspace(-1.0, 2.0, 16))  # code moves them, the range widens
    assert edits == [] and sliders.sliders[0].min <= -1.0 and sliders.sliders[-1].max >= 2.0
    assert [sl.value for sl in sliders.sliders] == pytest.approx(np.linspace(-1.0, 2.0, 16))
    sliders.sliders[2].value = 0.5  # the user moves one
    assert edits == [1] and draws == [1] and sliders.values[2] == 0.5
