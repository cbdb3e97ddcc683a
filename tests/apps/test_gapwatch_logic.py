"""App 3's logic (:class:`nsmlib.apps.gapwatch.GapWatchApp`), no browser.

Solves run on ``demo-peaks-4`` (4 inputs, 16 outputs): the MILP alone needs many seconds on a
reachable target from scratch, the hybrid's neural adjoint finds the exact design, the
branch-and-bound certifies in about a second.  The run history (earlier runs on one target
overlaid) runs on ``demo-peaks-2``, where the MILP alone certifies in under a second.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from nsmlib import problem, surrogates
from nsmlib.apps.gapwatch import MAX_RUNS, MODES, SOURCES, GapWatchApp, available_modes
from nsmlib.apps.runs import RunHistory, problem_key, time_to_best
from nsmlib.plots import hybrid as hp
from nsmlib.plots import results as rp

DEMO = "demo-peaks-4"


@pytest.fixture(scope="module")
def app() -> GapWatchApp:
    return GapWatchApp(DEMO, time_limit=10, gradient_start=False)  # from scratch


def _figure(app: GapWatchApp) -> dict:
    return {tr.name: tr for tr in app.figure.data}


def test_modes_follow_the_library(app):
    modes = available_modes()
    assert modes[:2] == ["milp", "hybrid"]
    assert ("bab" in modes) == ("bab" in problem.METHODS)
    assert [v for _, v in app.mode_toggle.options] == modes
    with pytest.raises(Exception, match="unknown mode"):
        app.mode = "nonsense"


def test_mode_toggle_changes_what_runs(app):
    app.mode_toggle.value = "hybrid"
    assert app.mode == "hybrid"
    assert app.solve_options()["hybrid"] is True and app.solve_options()["method"] == "milp"
    app.mode = "milp"
    assert app.mode_toggle.value == "milp"
    opts = app.solve_options()
    assert opts["hybrid"] is False and opts["method"] == "milp" and opts["start"] is None
    assert opts["threads"] == 1 and opts["time_limit"] == app.time_limit
    app.gradient_start = True
    assert app.solve_options()["start"] == "gradient"
    app.gradient_start = False


def test_presets(app):
    net = app.surrogate.network
    assert list(app.picker.presets()) == [
        "reachable",
        "unreachable",
    ]  # no gray for a non-reflectance
    t = app.set_target_preset("reachable", seed=3)
    assert app.preset_design is not None
    assert np.allclose(net.forward(app.preset_design), t)
    u = app.set_target_preset("unreachable", seed=3)
    assert app.preset_design is None and not np.allclose(u, t)
    assert app.preset_picker.value == "unreachable"
    assert np.allclose(_figure(app)["target"].y, u)


def test_gray_presets_for_reflectance_surrogates():
    gray = GapWatchApp("spectral-4ink")
    assert gray.preset_picker.value == "gray-0.45"  # the default preset of a spectral net
    assert np.all(gray.target == 0.45)
    assert np.all(gray.set_target_preset("gray-0.2") == 0.2)


def test_milp_solve_completes_and_draws_the_trace(app):
    app.mode = "milp"
    app.gradient_start = True
    app.time_limit = 6
    app.set_target_preset("reachable", seed=0)
    try:
        res = app.run(blocking=True)
    finally:
        app.gradient_start = False
    assert res is not None and res.status in ("optimal", "time_limit"), app.status.value
    assert res.method == "milp" and res.x is not None
    assert np.all(res.x >= app.surrogate.lower) and np.all(res.x <= app.surrogate.upper)
    fig = _figure(app)
    assert len(fig["incumbent"].x) >= 1 and len(fig["design"].y) == 4
    assert np.allclose(fig["prediction F(x)"].y, res.prediction)
    marks = hp.incumbents_by_source(res.trace)
    for source in SOURCES:
        assert len(fig[hp.marker_name(source)].x) == len(marks.get(source, {"x": []})["x"])
    assert "adjoint" not in marks  # the MILP alone gets no injected designs
    assert "data-state='done'" in app.status.value and app.updates >= 1
    assert not app.running and not app.start_button.disabled and app.stop_button.disabled


def test_hybrid_shows_adjoint_points(app):
    app.mode = "hybrid"
    app.time_limit = 40
    app.set_target_preset("reachable", seed=0)
    res = app.run(blocking=True)
    assert res is not None, app.status.value
    adjoint = hp.incumbents_by_source(res.trace).get("adjoint")
    assert adjoint, [(p.seconds, p.incumbent, p.source) for p in res.trace]
    assert list(_figure(app)[hp.marker_name("adjoint")].x) == adjoint["x"]
    assert "adjoint" in app.status.value
    # a reachable target: the injected design is exact, the hybrid certifies it
    assert res.status == "optimal" and res.objective < 1e-6, app.status.value


def test_stop_interrupts_and_keeps_a_design(app):
    app.mode = "milp"
    app.gradient_start = True
    app.time_limit = 100
    app.set_target_preset("unreachable", seed=1)
    t0 = time.perf_counter()
    try:
        app.run(blocking=False)
        assert app.running and app.stop_button.disabled is False
        deadline = time.perf_counter() + 60
        while not any(np.isfinite(p.incumbent) for p in app.trace):
            assert time.perf_counter() < deadline, "no incumbent within 60 s"
            time.sleep(0.1)
        assert app.running, "finished before the stop"
        app.stop()
        res = app.wait(timeout=60)
    finally:
        app.gradient_start = False
    assert res is not None and res.status == "interrupted", app.status.value
    assert time.perf_counter() - t0 < 90
    assert res.x is not None and np.isfinite(res.objective)
    assert len(_figure(app)["design"].y) == 4
    assert "data-status='interrupted'" in app.status.value and "design kept" in app.status.value
    m = re.search(r"update (\d+)", app.status.value)
    assert m and int(m.group(1)) >= 1


@pytest.mark.skipif("bab" not in problem.METHODS, reason="no branch-and-bound in this nsmlib")
def test_bab_mode_runs_the_branch_and_bound(app):
    app.mode = "bab"
    app.time_limit = 20
    app.set_target_preset("reachable", seed=0)
    res = app.run(blocking=True)
    assert res is not None and res.method == "bab", app.status.value
    assert MODES["bab"][0] in app.status.value


def test_reset_restores_defaults(app):
    app.mode = "hybrid"
    app.time_limit = 33
    app.reset()
    assert app.mode == "milp" and app.time_limit == 10
    assert app.result is None and "data-state='idle'" in app.status.value
    assert app.surrogate.name == DEMO and surrogates.load(DEMO).network.output_size == 16


# ----------------------------------------------------------------------------------------------
# the run history: earlier runs on one target overlaid (the paper's Fig. 6)
# ----------------------------------------------------------------------------------------------
FAST = "demo-peaks-2"  # the MILP alone certifies a reachable target in well under a second


@pytest.fixture(scope="module")
def fast() -> GapWatchApp:
    return GapWatchApp(FAST, time_limit=10, gradient_start=False)


def _overlay(app: GapWatchApp, k: int) -> dict[str, list[float]]:
    fig = _figure(app)
    out = {}
    for key in ("incumbent", "bound"):
        tr = fig[hp.run_trace_name(k, key)]
        out[f"{key}_x"], out[f"{key}_y"] = list(tr.x or []), list(tr.y or [])
    return out


def _rows(app: GapWatchApp) -> list[tuple[str, str]]:
    return re.findall(r"data-mode='(\w+)' data-status='(\w+)'", app.runs.table.value)


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.allclose(a[k], b[k]) for k in a if len(a[k]) or b[k])


def test_runs_on_one_target_are_kept_and_overlaid_under_the_live_one(fast):
    fast.clear_runs()
    fast.set_target_preset("reachable", seed=0)
    results = []
    for mode in ("milp", "hybrid"):
        fast.mode = mode
        results.append(fast.run(blocking=True))
    assert all(r is not None for r in results), fast.status.value
    kept = fast.run_history
    assert [r.mode for r in kept] == ["milp", "hybrid"]
    assert [r.status for r in kept] == [r.status for r in results]
    assert [r.mode_label for r in kept] == [MODES["milp"][0], MODES["hybrid"][0]]
    assert kept[0].label(1).startswith("run 1 · MILP alone · optimal")
    for k, res in enumerate(results, start=1):
        assert kept[k - 1].objective == res.objective and kept[k - 1].seconds == res.seconds
        want = rp.gap_trace_data(res.trace, until=res.seconds)
        assert want["incumbent_x"], "no incumbent to overlay"
        assert _same(_overlay(fast, k), want), k
    assert all(not v for v in _overlay(fast, 3).values())  # the empty slots stay empty
    # the live run keeps its trace names and draws on top of the kept ones
    names = [tr.name for tr in fast.figure.data]
    assert names.index(hp.run_trace_name(6, "bound")) < names.index(rp.INCUMBENT)
    assert np.allclose(_figure(fast)[rp.INCUMBENT].x, _overlay(fast, 2)["incumbent_x"])
    assert _rows(fast) == [("milp", results[0].status), ("hybrid", results[1].status)]
    assert "2 kept of 6" in fast.runs.table.value
    # Clear runs empties history, curves and table
    fast.runs.clear_button.click()
    assert fast.run_history == [] and _rows(fast) == []
    assert all(not v for k in (1, 2) for v in _overlay(fast, k).values())


@pytest.mark.parametrize("change", ["target", "surrogate", "reset"])
def test_another_problem_clears_the_runs(fast, change):
    fast.select_surrogate(FAST, preset="reachable")
    fast.set_target_preset("reachable", seed=0)
    fast.mode = "milp"
    assert fast.run(blocking=True) is not None
    assert len(fast.run_history) >= 1 and _overlay(fast, 1)["incumbent_x"]
    fast.set_target_preset("reachable", seed=0)  # the same target again: kept
    assert len(fast.run_history) >= 1
    if change == "target":
        fast.set_target_preset("reachable", seed=1)
    elif change == "surrogate":
        fast.select_surrogate(DEMO)
    else:
        fast.reset()
    assert fast.run_history == [] and _rows(fast) == []
    assert not _overlay(fast, 1)["incumbent_x"]
    fast.select_surrogate(FAST, preset="reachable")


def test_the_seventh_run_drops_the_oldest(fast):
    fast.select_surrogate(FAST, preset="reachable")
    fast.set_target_preset("reachable", seed=2)
    fast.clear_runs()
    fast.mode = "milp"
    fast.time_limit = 5
    results = [fast.run(blocking=True) for _ in range(7)]
    assert all(r is not None for r in results), fast.status.value
    kept = fast.run_history
    assert len(kept) == 6 == MAX_RUNS
    assert [r.serial for r in kept] == [2, 3, 4, 5, 6, 7]
    assert [r.seconds for r in kept] == [r.seconds for r in results[1:]]
    assert fast.runs.history.dropped == 1
    assert "data-dropped='1'" in fast.runs.table.value and "1 older run dropped" in (
        fast.runs.table.value
    )
    for k, res in enumerate(results[1:], start=1):
        assert _same(_overlay(fast, k), rp.gap_trace_data(res.trace, until=res.seconds)), k
    # every kept run keeps its own colour
    colors = [_figure(fast)[hp.run_trace_name(k, "incumbent")].line.color for k in range(1, 7)]
    assert len(set(colors)) == 6 and colors == [r.color for r in kept]
    fast.clear_runs()
    assert fast.runs.history.dropped == 0 and "data-dropped='0'" in fast.runs.table.value


def test_a_stopped_run_is_kept_as_interrupted(app):
    app.clear_runs()
    app.mode = "milp"
    app.gradient_start = True
    app.time_limit = 100
    app.set_target_preset("unreachable", seed=1)
    try:
        app.run(blocking=False)
        deadline = time.perf_counter() + 60
        while not any(np.isfinite(p.incumbent) for p in app.trace):
            assert time.perf_counter() < deadline, "no incumbent within 60 s"
            time.sleep(0.1)
        app.stop()
        res = app.wait(timeout=60)
    finally:
        app.gradient_start = False
    assert res is not None and res.status == "interrupted", app.status.value
    (kept,) = app.run_history
    assert kept.status == "interrupted" and kept.mode == "milp"
    assert kept.best_at is not None and kept.best_at <= kept.seconds
    assert _rows(app) == [("milp", "interrupted")]
    assert _same(_overlay(app, 1), rp.gap_trace_data(res.trace, until=res.seconds))


def test_time_to_best_and_the_history_alone():
    from nsmlib.result import TracePoint

    trace = [
        TracePoint(0.1, np.inf, -np.inf),
        TracePoint(0.5, 2.0, 0.0),
        TracePoint(1.0, 1.0, 0.5),
        TracePoint(2.0, 1.0, 0.9),
    ]
    assert time_to_best(trace) == 1.0 and time_to_best(trace[:1]) is None
    h = RunHistory(limit=2)
    a, b = problem_key(FAST, [0.1, 0.2]), problem_key(FAST, [0.1, 0.3])
    assert a == problem_key(FAST, np.array([0.1, 0.2])) and a != b
    assert not h.set_problem(a) and h.set_problem(b) is False  # nothing kept: nothing to clear
    with pytest.raises(ValueError):
        RunHistory(limit=0)


def test_default_run_shows_a_design_at_once():
    """The default (spectral-4ink, gray 0.45, MILP alone) starts from the gradient design: the
    first incumbent of the trace is that design, within seconds (measured: 1.7 s on a busy
    2-core machine; from scratch the MILP alone found none in 20 s)."""
    app = GapWatchApp(time_limit=6)  # the notebook's defaults but a shorter time limit
    assert app.gradient_start and app.mode == "milp" and app.surrogate.name == "spectral-4ink"
    assert app.solve_options()["start"] == "gradient"
    res = app.run(blocking=True)
    assert res is not None, app.status.value
    first = next(p for p in res.trace if np.isfinite(p.incumbent))
    assert first.source == "gradient", [(p.seconds, p.incumbent, p.source) for p in res.trace]
    assert first.seconds <= 5.0  # the requirement is about time: bounds 2 s at most, then it
    assert np.isfinite(res.objective) and res.x is not None
    assert first.seconds in list(_figure(app)[hp.marker_name("gradient")].x)
