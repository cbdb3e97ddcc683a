"""App 1's logic (:class:`nsmlib.apps.inversion.InversionApp`) and its figures, no browser."""

from __future__ import annotations

import math
import re
import time

import ipywidgets
import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib import surrogates
from nsmlib.apps.inversion import PRESETS, InversionApp
from nsmlib.plots import results as rp
from nsmlib.result import TracePoint

DEFAULT = "demo-peaks-2"


@pytest.fixture(scope="module")
def app() -> InversionApp:
    return InversionApp()


def _gap_in_status(app: InversionApp) -> float:
    m = re.search(r"gap ([-+0-9.eE]+) %", app.status.value)
    assert m, app.status.value
    return float(m.group(1))


# ------------------------------------------------------------------------------------------
# surrogate and target
# ------------------------------------------------------------------------------------------


def test_picker_lists_the_registry(app):
    assert list(app.surrogate_picker.options) == surrogates.names()
    assert app.surrogate_name == DEFAULT
    assert app.surrogate_picker.value == DEFAULT
    assert DEFAULT in app.description.value and "val RMSE" in app.description.value
    assert isinstance(app.widget, ipywidgets.VBox)  # the whole app, ready to display
    assert "application/vnd.jupyter.widget-view+json" in str(app._repr_mimebundle_())


@pytest.mark.slow
def test_switching_surrogate_follows_its_sizes(app):
    try:
        for name in surrogates.names():
            s = surrogates.load(name)
            app.surrogate_picker.value = name  # as the dropdown does it
            assert app.surrogate is s
            assert len(app.sliders) == s.network.output_size
            assert len(app.sliders_box.children) == s.network.output_size
            assert app.target.shape == (s.network.output_size,)
            assert len(app.dashboard.trace(rp.TARGET).y) == s.network.output_size
            assert len(app.dashboard.trace(rp.BOX).x) == s.network.input_size
            assert name in app.description.value
            assert app.result is None and app.state == "idle"
    finally:
        app.select_surrogate(DEFAULT)
    assert len(app.sliders) == surrogates.load(DEFAULT).network.output_size


@pytest.mark.parametrize("preset", [p for p in PRESETS if p != "custom"])
def test_presets_give_sensible_targets(app, preset):
    s = app.surrogate
    t = app.set_preset(preset, seed=7)
    assert app.preset_picker.value == preset
    assert t.shape == (s.network.output_size,) and np.all(np.isfinite(t))
    lo, hi = app.picker.output_range
    span = hi - lo
    assert np.all(t >= lo - 0.5 * span) and np.all(t <= hi + 0.5 * span)
    # the sliders and the drawn curve show it
    assert np.allclose([sl.value for sl in app.sliders], t)
    assert np.allclose(app.dashboard.trace(rp.TARGET).y, t)
    assert all(sl.min <= sl.value <= sl.max for sl in app.sliders)
    # seeded: the same seed gives the same target
    assert np.array_equal(app.set_preset(preset, seed=7), t)
    if preset == "reachable":
        assert np.array_equal(t, s.network.forward(app.preset_design))
    if preset == "simulated":
        assert np.allclose(t, s.simulate(app.preset_design[None, :]).reshape(-1))
    if preset == "flat":
        assert np.ptp(t) == 0.0


def test_random_presets_follow_the_seed(app):
    a = app.set_preset("simulated", seed=1)
    b = app.set_preset("simulated", seed=2)
    assert not np.array_equal(a, b)
    app.seed_box.value = 1  # the seed box re-applies the preset
    assert np.array_equal(app.target, a)


def test_editing_a_slider_makes_the_target_custom(app):
    app.set_preset("flat")
    before = app.target
    app.sliders[3].value = app.sliders[3].value + 0.1
    assert app.preset_picker.value == "custom"
    assert app.target[3] == pytest.approx(before[3] + 0.1)
    assert np.array_equal(np.delete(app.target, 3), np.delete(before, 3))
    assert app.dashboard.trace(rp.TARGET).y[3] == pytest.approx(before[3] + 0.1)
    # a view echoing the value in its last digit is no edit
    app.set_preset("bump")
    sl = app.sliders[0]
    sl.value = float(np.nextafter(sl.value, np.inf))
    assert app.preset_picker.value == "bump"
    # set_target moves every slider
    app.set_target(np.full(len(app.sliders), 0.3))
    assert app.preset_picker.value == "custom" and np.all(app.target == 0.3)
    with pytest.raises(ValueError):
        app.set_target([0.1, 0.2])
    with pytest.raises(ValueError):
        app.set_preset("nonsense")


# ------------------------------------------------------------------------------------------
# solving
# ------------------------------------------------------------------------------------------


def test_blocking_solve_certifies(app):
    app.set_preset("simulated", seed=0)
    t0 = time.perf_counter()
    res = app.solve(blocking=True)
    assert time.perf_counter() - t0 < 60
    assert res is app.result and app.state == "done" and not app.solving
    assert res.status == "optimal" and res.gap == 0.0, res.summary()
    net = app.surrogate.network
    assert np.allclose(res.prediction, net.forward(res.x), rtol=0, atol=1e-9)
    assert np.all(res.x >= app.surrogate.lower) and np.all(res.x <= app.surrogate.upper)
    # status line: the word for the status and a finite gap
    assert "optimal" in app.status.value and "data-state='done'" in app.status.value
    gap = _gap_in_status(app)
    assert math.isfinite(gap) and gap == 0.0
    assert "binaries" in app.status.value and "unstable" in app.status.value
    # the figure got the trace, the prediction and the design
    inc = app.dashboard.trace(rp.INCUMBENT)
    assert len(inc.x) >= 1 and np.all(np.isfinite(inc.y))
    assert len(app.dashboard.trace(rp.BOUND).x) >= 1
    assert np.allclose(app.dashboard.trace(rp.PREDICTION).y, res.prediction)
    assert np.allclose(app.dashboard.trace(rp.DESIGN).y, res.x)
    assert np.allclose(app.dashboard.trace(rp.RESIDUAL).y, res.prediction - res.target)
    assert "gap 0.00 %" in app.figure.layout.annotations[1].text
    assert "design" in app.details.value
    # buttons back to idle
    assert not app.solve_button.disabled and app.stop_button.disabled
    assert not app.surrogate_picker.disabled and not app.sliders[0].disabled


def test_reachable_target_has_objective_zero(app):
    app.set_preset("reachable", seed=3)
    res = app.solve(blocking=True)
    assert res.status == "optimal" and res.gap == 0.0
    assert res.objective == pytest.approx(0.0, abs=1e-6)
    # editing the target marks the result stale
    app.sliders[0].value = app.sliders[0].value + 0.05
    assert "target edited" in app.status.value


def test_stop_interrupts_a_long_solve():
    app = InversionApp("demo-peaks-4", time_limit=60, preset="flat")
    assert app.time_limit == 60
    app.solve()
    assert app.solving and not app.stop_button.disabled and app.solve_button.disabled
    with pytest.raises(RuntimeError):
        app.solve()
    with pytest.raises(RuntimeError):
        app.select_surrogate(DEFAULT)
    time.sleep(3.0)
    t_stop = time.perf_counter()
    app.stop()
    res = app.wait(timeout=30)
    waited = time.perf_counter() - t_stop
    assert res is not None, "the solve did not return after Stop"
    # HiGHS honours the stop at its next MIP interrupt callback: usually well under a second,
    # several seconds when it is busy in a root LP or cut loop
    assert waited < 20, f"Stop took {waited:.1f} s"
    assert res.status in ("interrupted", "optimal"), res.summary()
    assert res.seconds < 30
    assert res.x is not None and math.isfinite(res.objective)
    assert not app.solving and app.state == "done"
    assert res.status in app.status.value
    assert len(app.dashboard.trace(rp.DESIGN).y) == 4


def test_solver_error_is_shown(monkeypatch, app):
    import nsmlib.apps.inversion as mod

    class Broken:
        def __init__(self, *a, **k):
            raise RuntimeError("boom")

    monkeypatch.setattr(mod, "InverseProblem", Broken)
    assert app.solve(blocking=True) is None
    assert app.state == "error" and "boom" in app.status.value
    assert isinstance(app.error, RuntimeError) and not app.solving


def test_reset_restores_defaults():
    app = InversionApp(DEFAULT, time_limit=20)
    app.select_surrogate("demo-peaks-4")
    app.set_preset("bump", seed=5)
    app.time_limit_slider.value = 77
    app.reset()
    assert app.surrogate_name == DEFAULT
    assert app.preset_picker.value == "simulated" and app.seed_box.value == 0
    assert app.time_limit == 20
    assert np.array_equal(app.target, app.picker.preset_target("simulated", seed=0))
    assert app.result is None


def test_bad_arguments():
    with pytest.raises(ValueError):
        InversionApp("no-such-surrogate")
    with pytest.raises(ValueError):
        InversionApp(preset="custom")


def test_figure_watchdog_replaces_a_dead_figure(app):
    """A figure whose browser model stops acknowledging edits is rebuilt with its data."""
    app.select_surrogate(DEFAULT)
    watch = app.dashboard.watch
    old = app.figure
    rebuilds = watch.rebuilds
    watch.on_ack({"new": {"trace_edit_id": old._last_trace_edit_id}})  # a view rendered
    app.set_preset("bump")  # an edit nobody acknowledges
    assert watch.unacked_since is not None
    watch.unacked_since -= 60  # ... for a minute
    watch.check()
    assert app.figure is not old and watch.rebuilds == rebuilds + 1
    assert watch.box.children == (app.figure,)
    assert "nsm-figure" in app.figure._dom_classes
    assert np.allclose(app.dashboard.trace(rp.TARGET).y, app.target)
    assert [t.name for t in app.figure.data] == [t.name for t in old.data]
    app.set_preset("flat")  # the new figure takes edits
    assert np.allclose(app.dashboard.trace(rp.TARGET).y, app.target)


# ------------------------------------------------------------------------------------------
# plot builders
# ------------------------------------------------------------------------------------------


def test_gap_trace_skips_infinite_values():
    trace = [
        TracePoint(0.5, math.inf, -math.inf, "start"),
        TracePoint(1.0, 2.0, -math.inf, "gradient"),
        TracePoint(1.5, 2.0, 0.5, "milp"),
        TracePoint(2.0, 1.0, 1.0, "milp"),
    ]
    fig = rp.gap_trace(trace, until=3.0)
    assert isinstance(fig, go.Figure)
    inc, bnd = fig.data
    assert list(inc.x) == [1.0, 1.5, 2.0, 3.0] and list(inc.y) == [2.0, 2.0, 1.0, 1.0]
    assert list(bnd.x) == [1.5, 2.0, 3.0] and list(bnd.y) == [0.5, 1.0, 1.0]
    assert "gap 0.00 %" in fig.layout.title.text
    # dicts (InversionResult.to_dict()["trace"]) and widgets work too
    fig2 = rp.gap_trace([p.as_dict() for p in trace], widget=True)
    assert isinstance(fig2, go.FigureWidget) and len(fig2.data[0].x) == 3
    assert rp.gap_trace([]).data[0].x == ()


def test_target_vs_prediction_and_design_builders():
    from nsmlib.problem import InverseProblem

    s = surrogates.load(DEFAULT)
    t = s.network.forward([0.3, 0.7])
    res = InverseProblem(s.network, t, s.lower, s.upper).solve(time_limit=20)
    fig = rp.target_vs_prediction(res, s.output_axis, simulated=res.prediction)
    names = [t.name for t in fig.data]
    assert names == [rp.TARGET, rp.PREDICTION, rp.PROCESS]
    assert np.allclose(fig.data[1].y, res.prediction) and np.allclose(fig.data[0].x, s.output_axis)
    fig = rp.target_vs_prediction((res.target, None))
    assert len(fig.data[0].y) == len(res.target) and len(fig.data[1].y) == 0
    bars = rp.design_bars(res.x, s.lower, s.upper, s.input_names, reference=res.x)
    assert [t.name for t in bars.data] == [rp.BOX, rp.REFERENCE, rp.DESIGN]
    assert list(bars.data[0].y) == s.input_names and np.allclose(bars.data[2].x, res.x)
    assert np.allclose(bars.data[0].base, s.lower) and np.allclose(bars.data[0].customdata, s.upper)
    dash = rp.inversion_dashboard(res, s.output_axis, lower=s.lower, upper=s.upper)
    assert {t.name for t in dash.data} >= {rp.TARGET, rp.INCUMBENT, rp.DESIGN, rp.RESIDUAL}
    with pytest.raises(ValueError):
        rp.design_bars([0.1, 0.2], 0.0, 1.0, names=["only one"])


@pytest.mark.parametrize(
    ("name", "method"), [("contoning-11ink", "bab"), ("photonics-4shell", "enumeration")]
)
def test_discrete_cases_close_a_real_gap(name, method):
    """Contoning (integer stacks summing to 30) goes to the branch-and-bound, whose bound rises
    above 0 while the app watches; the nanosphere's 10 nm grid is enumerated and certified."""
    app = InversionApp(surrogate=name, preset="simulated", seed=0, time_limit=30)
    res = app.solve(blocking=True)
    assert res.method == method, res.summary()
    s = app.surrogate
    assert s.network.input_size == len(res.x)
    cons = s.design_constraints()
    steps = (s.upper - s.lower) / cons["grid"]
    assert np.allclose((res.x - s.lower) / steps, np.round((res.x - s.lower) / steps))
    if "total" in cons:
        assert res.x.sum() == pytest.approx(cons["total"])
    bounds = [p.bound for p in res.trace if math.isfinite(p.bound)]
    assert bounds and bounds[-1] > 0.0 and res.gap < 1.0, res.summary()
    assert res.bound <= res.objective + 1e-9
    assert np.allclose(app.dashboard.trace(rp.BOUND).y[-1], res.bound, rtol=1e-6) or res.certified


# ------------------------------------------------------------------------------------------
# defaults that teach (issue 27)
# ------------------------------------------------------------------------------------------


def test_default_status_and_chart_count_the_same_relus():
    app = InversionApp(threads=1)
    res = app.solve(blocking=True)
    assert res.status == "optimal"
    # the chart shows the bounds the answer was found on: the status line's counts
    chart_unstable = [c["unstable"] for c in app.bounds_view.counts()[app.bounds_method]]
    assert chart_unstable == [int(u) for u in res.unstable]
    m = re.search(r"unstable ReLUs per layer \[([0-9, ]+)\]", app.status.value)
    assert m and [int(v) for v in m.group(1).split(",")] == chart_unstable
    title = app.bounds_view.chart.layout.title.text
    assert f"{sum(chart_unstable)} = {' + '.join(map(str, chart_unstable))}" in title
    if res.binaries == 0:  # the branch-and-bound answered: the status says why no binaries
        assert res.method.startswith("bab")
        assert "0 binaries (no MILP" in app.status.value and "root" in app.status.value
        assert "CROWN root" in title
    else:
        assert res.binaries == sum(chart_unstable)


def test_a_typed_value_out_of_range_is_said():
    app = InversionApp(threads=1)
    entry = app.controls.time_limit_entry
    top = app.time_limit_slider.max
    msg = entry.type("1e9")
    assert msg == f"1e9 is above the upper limit {top:g}; set to {top:g}"
    assert app.time_limit_slider.value == top and "1e9 is above" in entry.message.value
    assert entry.type("-5") == "-5 is below the lower limit 1; set to 1"
    assert app.time_limit_slider.value == 1
    assert "not a number" in entry.type("abc") and app.time_limit_slider.value == 1
    assert entry.type("7") == "" and app.time_limit == 7 and entry.message.value == ""
    # the target's boxes: said the same way, and the value reaches the target
    t = app.target_sliders.entries[2]
    hi = app.sliders[2].max
    assert t.type("1e9") == f"1e9 is above the upper limit {hi:g}; set to {hi:g}"
    assert app.target[2] == hi and app.preset_picker.value == "custom"
    assert "t[2]: 1e9 is above" in app.target_sliders.message.value
    # the readout boxes are wide enough for the widest value, sign included
    width = int(t.text.layout.width.removesuffix("px"))
    widest = max(len(format(v, t.fmt)) for v in (app.sliders[2].min, hi))
    assert width >= 8 * widest + 8
    # the bound labels fit their buttons
    longest = max(len(label) for label, _ in app.bounds_view.toggle.options)
    assert int(app.bounds_view.toggle.style.button_width.removesuffix("px")) >= 8 * longest + 16
