"""App 3's logic (:class:`nsmlib.apps.gapwatch.GapWatchApp`), no browser.

Solves run on ``demo-peaks-4`` (4 inputs, 16 outputs): the MILP alone needs many seconds on a
reachable target from scratch, the hybrid's neural adjoint finds the exact design, the
branch-and-bound certifies in about a second.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from nsmlib import problem, surrogates
from nsmlib.apps.gapwatch import MODES, SOURCES, GapWatchApp, available_modes
from nsmlib.plots import hybrid as hp

DEMO = "demo-peaks-4"


@pytest.fixture(scope="module")
def app() -> GapWatchApp:
    return GapWatchApp(DEMO, time_limit=10)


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
