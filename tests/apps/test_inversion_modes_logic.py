"""App 1's bound-method picker, its stability chart and the integer-vs-rounded toggle."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib import surrogates
from nsmlib.apps.inversion import InversionApp
from nsmlib.bounds import compute_bounds
from nsmlib.design.space import as_design_space


@pytest.fixture(scope="module")
def app4() -> InversionApp:
    return InversionApp("demo-peaks-4", threads=1, time_limit=30)


def test_each_bound_method_certifies_and_is_drawn(app4):
    app4.set_preset("reachable", seed=2)
    s = app4.surrogate
    unstable = {}
    for method in ("ibp", "crown", "lp"):
        app4.bounds_method = method
        res = app4.solve(blocking=True)
        assert res.status == "optimal" and res.objective == pytest.approx(0.0, abs=1e-6)
        assert np.allclose(res.prediction, s.network.forward(res.x), atol=1e-9)
        # the chart's counts are those of the bounds the solve used, computed again here
        ref = compute_bounds(s.network, s.lower, s.upper, method)
        assert app4.bounds_view.counts()[method] == ref.counts()
        unstable[method] = ref.num_unstable
        assert res.binaries == ref.num_unstable or res.method != "milp"
    assert unstable["lp"] <= unstable["crown"] <= unstable["ibp"]
    assert list(app4.bounds_view.tried) == ["ibp", "crown", "lp"]
    chart = app4.bounds_view.chart
    assert app4.bounds_view.box.children == (chart,)
    bars = {tr.name: tr for tr in chart.data}
    unstable_bars = bars["unstable (one binary each)"]
    per_layer = len(s.network.hidden_sizes)
    assert len(unstable_bars.y) == 3 * per_layer
    assert sum(unstable_bars.y) == sum(unstable.values())
    floor = [tr for tr in chart.data if tr.name.startswith("unstable on samples")][0]
    # no sound bound is below what sampled designs prove unstable
    for layer in range(per_layer):
        for k in range(3):
            assert unstable_bars.y[3 * layer + k] >= floor.y[3 * layer + k]
    # a new surrogate forgets the methods and hides the chart
    app4.select_surrogate("demo-peaks-2")
    assert app4.bounds_view.tried == {} and app4.bounds_view.box.children == ()
    app4.bounds_method = "auto"


def test_unknown_bound_method_is_refused(app4):
    with pytest.raises(ValueError, match="unknown bound method"):
        app4.bounds_method = "magic"
    with pytest.raises(ValueError, match="unknown grid mode"):
        app4.grid_mode = "sometimes"


@pytest.mark.slow
def test_integer_beats_rounding_on_the_grid():
    """Fig. 5 of the paper: the MILP on the grid against the continuous optimum rounded."""
    app = InversionApp("photonics-4shell", threads=1, time_limit=30)
    assert app.grid_toggle.layout.display is None  # shown: the shells are on a 10 nm grid
    s = app.surrogate
    space = as_design_space(s.network, s.lower, s.upper, **s.design_constraints())
    app.grid_mode = "integer"
    integer = app.solve(blocking=True)
    app.grid_mode = "rounded"
    rounded = app.solve(blocking=True)
    assert integer.status == "optimal" and rounded.status == "rounded"
    for res in (integer, rounded):
        assert space.contains(res.x)  # both on the grid, in the box
        assert np.allclose(res.prediction, s.network.forward(res.x), atol=1e-9)
        assert res.objective == pytest.approx(np.abs(res.prediction - res.target).sum())
    # the integer optimum is certified over the grid, so no grid point does better
    assert integer.objective <= rounded.objective + 1e-9
    # the continuous bound is a bound on the grid too, and the continuous optimum is below
    assert rounded.bound <= integer.objective + 1e-6
    assert rounded.milp_objective <= integer.objective + 1e-6
    assert "rounded onto the grid" in rounded.message
    compare = app.status.value
    assert "nsm-grid-compare" in compare
    assert "data-integer=" in compare and "data-rounded=" in compare
    # a surrogate without a grid hides the toggle and ignores it
    app.select_surrogate("demo-peaks-2")
    assert app.grid_toggle.layout.display == "none"
    assert app.constraints() == ({}, False)


@pytest.mark.slow
def test_rounding_restores_a_fixed_total():
    app = InversionApp("contoning-11ink", threads=1, time_limit=10)
    s = app.surrogate
    c = s.design_constraints()
    app.grid_mode = "rounded"
    cons, rounding = app.constraints()
    assert rounding and "grid" not in cons and cons["total"] == c["total"]
    res = app.solve(blocking=True)
    assert res.status in ("rounded",) and res.x is not None
    assert np.allclose(res.x, np.round(res.x)) and res.x.sum() == pytest.approx(c["total"])
    assert surrogates.load("contoning-11ink").network is s.network
