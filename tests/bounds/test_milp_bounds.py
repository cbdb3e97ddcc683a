"""MILP bound tightening: sound at any time limit (dual bounds), never wider than LP, and
tighter still under design constraints."""

import numpy as np
import pytest

from nsmlib.bounds import compute_bounds
from nsmlib.bounds.cache import bounds_key
from nsmlib.design import DesignSpace
from nsmlib.errors import InputError
from nsmlib.network import random_mlp


def _samples(n, m=20000, seed=0):
    return np.random.default_rng(seed).random((m, n))


@pytest.mark.parametrize("t_max", [0.005, 2.0])
def test_sound_even_when_each_milp_is_cut_short(t_max):
    """With t_max tiny, solves stop early; keeping the dual bound (not the incumbent) keeps
    every sampled pre-activation inside the interval."""
    net = random_mlp([3, 16, 16, 16, 2], seed=5)
    b = compute_bounds(net, 0, 1, "milp", t_max=t_max, cache=False)
    lp = compute_bounds(net, 0, 1, "lp", cache=False)
    x = np.vstack([_samples(3), np.random.default_rng(1).integers(0, 2, (500, 3))])
    assert b.contains(net.pre_activations(x), tol=1e-9)
    for lo, up, llo, lup in zip(b.lower, b.upper, lp.lower, lp.upper, strict=True):
        assert np.all(lo >= llo - 1e-12) and np.all(up <= lup + 1e-12)
    assert b.num_unstable <= lp.num_unstable


def test_exact_milp_bounds_are_attained_on_a_tiny_net():
    """Finished MILPs give the exact range: a dense grid comes within a whisker of it."""
    net = random_mlp([2, 6, 6, 1], seed=2)
    b = compute_bounds(net, 0, 1, "milp", t_max=10, cache=False)
    g = np.linspace(0, 1, 401)
    X = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    pre = net.pre_activations(X)[1]
    uns = (b.lower[1] < 0) & (b.upper[1] > 0)
    assert np.all(pre.min(axis=0) >= b.lower[1] - 1e-7)
    np.testing.assert_allclose(pre.min(axis=0)[uns], b.lower[1][uns], atol=2e-2)
    np.testing.assert_allclose(pre.max(axis=0)[uns], b.upper[1][uns], atol=2e-2)


@pytest.mark.slow
def test_design_constraints_tighten_bounds_and_stay_sound_on_feasible_designs():
    net = random_mlp([4, 12, 12, 12, 2], seed=8)
    space = DesignSpace.create(4, 0, 1, total=1.0)
    box = compute_bounds(net, 0, 1, "milp", t_max=5, cache=False)
    con = compute_bounds(net, 0, 1, "milp", t_max=5, space=space, cache=False)
    widths_box = sum(box.total_width()[1:-1])
    widths_con = sum(con.total_width()[1:-1])
    assert widths_con < widths_box
    x = np.random.default_rng(0).dirichlet(np.ones(4), 5000)  # designs summing to 1
    assert con.contains(net.pre_activations(x), tol=1e-9)


def test_cache_reuses_results(tmp_path, monkeypatch):
    monkeypatch.setenv("NSMLIB_CACHE", str(tmp_path))
    net = random_mlp([3, 8, 8, 2], seed=1)
    a = compute_bounds(net, 0, 1, "milp", t_max=1)
    b = compute_bounds(net, 0, 1, "milp", t_max=1)
    assert b.info.get("cached") and not a.info.get("cached")
    for x, y in zip(a.lower, b.lower, strict=True):
        np.testing.assert_array_equal(x, y)
    space = DesignSpace.create(3, 0, 1, total=1.0)
    k1 = bounds_key(net, 0, 1, "milp", {"t_max": 1})
    k2 = bounds_key(net, 0, 1, "milp", {"t_max": 1, "space": space})
    assert k1 != k2 and len(list(tmp_path.glob("*.npz"))) == 1


def test_jobs_are_gone_in_favour_of_a_client():
    net = random_mlp([3, 10, 10, 2], seed=3)
    with pytest.raises(InputError, match="client="):
        compute_bounds(net, 0, 1, "milp", t_max=5, jobs=2, cache=False)


def test_time_budget_is_honoured_inside_a_layer_and_the_bounds_stay_sound():
    """A wide layer of unstable neurons (each MILP allowed 2 s) under a 1.5 s budget: the
    tightening stops in time, says it is incomplete, and every bound still holds."""
    import time

    net = random_mlp([8, 60, 60, 60, 3], seed=3)
    t0 = time.perf_counter()
    b = compute_bounds(net, 0, 1, "milp", t_max=2.0, time_budget=1.5, cache=False)
    assert time.perf_counter() - t0 <= 1.5 + 2.5  # one HiGHS call may overrun its limit a little
    assert b.info["complete"] is False
    assert b.contains(net.pre_activations(_samples(8)), tol=1e-9)


def test_inverse_problem_gives_milp_bounds_a_share_of_the_time_limit():
    from nsmlib.problem import InverseProblem

    net = random_mlp([8, 60, 60, 60, 3], seed=3)
    t = net.forward(np.full(8, 0.5)) + 0.3
    r = InverseProblem(net, t, 0.0, 1.0, bounds="milp").solve(
        method="milp", time_limit=4.0, threads=1
    )
    assert r.timings["bounds"] <= 0.25 * 4.0 + 2.5
    assert r.seconds <= 4.0 + 2.5


@pytest.mark.slow
def test_a_start_from_lp_bounds_gives_the_same_bounds_without_the_lp_stage():
    # small enough that every MILP finishes within its t_max however busy the machine: the
    # bounds are then exact, and the same from either start
    net = random_mlp([3, 8, 8, 2], seed=5)
    lp = compute_bounds(net, 0, 1, "lp", cache=False)
    full = compute_bounds(net, 0, 1, "milp", t_max=60.0, cache=False)
    started = compute_bounds(net, 0, 1, "milp", t_max=60.0, cache=False, start=lp)
    for b in (full, started):
        assert b.info["milp_optimal"] == b.info["milp_neurons"] > 0, b.info
    for a, b in zip(full.lower + full.upper, started.lower + started.upper, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7)
    # from interval bounds instead: still sound (sampled), and no wider than the start
    ibp = compute_bounds(net, 0, 1, "ibp")
    loose = compute_bounds(net, 0, 1, "milp", t_max=60.0, cache=False, start=ibp)
    assert loose.contains(net.pre_activations(_samples(3)), tol=1e-9)
    assert all(np.all(lo >= l0 - 1e-12) for lo, l0 in zip(loose.lower, ibp.lower, strict=True))


@pytest.mark.parametrize(
    ("start", "says"),
    [
        (lambda net: compute_bounds(net, 0, 0.5, "lp", cache=False), "another box"),
        (lambda net: compute_bounds(random_mlp([3, 8, 2], seed=1), 0, 1, "ibp"), "layer sizes"),
        (lambda net: compute_bounds(net, 0, 1, "milp", t_max=0.01, cache=False), "'milp'"),
        (lambda net: "lp", "NetworkBounds"),
    ],
)
def test_a_start_that_may_not_hold_is_refused(start, says):
    net = random_mlp([3, 16, 16, 16, 2], seed=5)
    with pytest.raises(InputError, match=says):
        compute_bounds(net, 0, 1, "milp", t_max=0.01, cache=False, start=start(net))


def test_a_start_skips_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NSMLIB_CACHE", str(tmp_path))
    net = random_mlp([3, 8, 8, 2], seed=3)
    ibp = compute_bounds(net, 0, 1, "ibp")
    compute_bounds(net, 0, 1, "milp", t_max=0.5, start=ibp)
    assert not list(tmp_path.glob("milp-*.npz"))
    compute_bounds(net, 0, 1, "milp", t_max=0.5)  # without a start: stored as before
    assert list(tmp_path.glob("milp-*.npz"))
