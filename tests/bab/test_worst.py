"""The worst-case branch-and-bound (:mod:`nsmlib.bab.worst`): its bounds hold on sampled points,
its certified maxima match the MILP's, dense grids and grid enumeration, and it stops on time."""

from __future__ import annotations

import itertools
import threading
from pathlib import Path

import numpy as np
import pytest

from nsmlib.bab.worst import worst_bab
from nsmlib.bab.worst_bounds import node_bounds
from nsmlib.bounds.crown import ArrayNet, layer_bounds
from nsmlib.network import random_mlp
from nsmlib.robustness import worst_case

TIME_SLACK_S = 5.0
"""Seconds a run may take past its time limit before the test says the limit was not honoured:
generous, so that a loaded 2-core CI machine does not fail it (timings are benchmarks' job)."""

CASES = [  # sizes, eps, seed
    ([2, 10, 10, 4], 0.1, 0),
    ([3, 12, 12, 5], 0.2, 1),
    ([4, 16, 16, 6], 0.1, 2),
    ([3, 20, 20, 12], 0.3, 3),
    ([6, 12, 12, 4], 0.15, 4),
]


def _problem(sizes, eps, seed):
    net = random_mlp(sizes, seed=seed)
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(0.2, 0.8, sizes[0])
    t = net.forward(x0) + rng.normal(0.0, 0.05, sizes[-1])
    return net, t, x0, np.maximum(0.0, x0 - eps), np.minimum(1.0, x0 + eps)


def _l1(net, X, t):
    return np.abs(net.forward(X) - t).sum(axis=-1)


@pytest.mark.parametrize("sizes, eps, seed", CASES)
def test_certified_worst_case_equals_the_milps(sizes, eps, seed):
    net, t, x0, lo, up = _problem(sizes, eps, seed)
    r = worst_bab(net, t, lo, up, time_limit=20, mip_gap=1e-7)
    milp = worst_case(net, x0, t, eps, time_limit=20, threads=1, mip_gap=1e-7, method="milp")
    assert r.status == "optimal" and milp.status == "optimal"
    assert abs(r.objective - milp.objective) <= 1e-5 * max(1.0, milp.objective)
    assert abs(_l1(net, r.x, t) - r.objective) <= 1e-12 * (1 + r.objective)  # re-simulated
    assert np.all(r.x >= lo) and np.all(r.x <= up)
    assert r.objective <= r.bound and r.gap <= 1e-7


@pytest.mark.parametrize("sizes, seed", [([1, 16, 16, 3], 0), ([2, 12, 12, 4], 1)])
def test_one_and_two_inputs_match_a_dense_grid(sizes, seed):
    net, t, _, lo, up = _problem(sizes, 0.3, seed)
    axes = [np.linspace(lo[i], up[i], 2001 if sizes[0] == 1 else 301) for i in range(sizes[0])]
    X = np.array(list(itertools.product(*axes)))
    dense = _l1(net, X, t).max()
    r = worst_bab(net, t, lo, up, time_limit=20, mip_gap=1e-8)
    assert r.status == "optimal"
    assert dense <= r.bound + 1e-9  # no grid point beats the certificate
    assert r.objective >= dense - 1e-9  # the search found at least the grid's worst
    assert abs(_l1(net, r.x, t) - r.objective) <= 1e-12 * (1 + r.objective)


@pytest.mark.parametrize("sizes, eps, seed", CASES)
def test_node_bounds_hold_on_10000_sampled_points(sizes, eps, seed):
    net, t, *_ = _problem(sizes, eps, seed)
    rng = np.random.default_rng(seed + 10)
    n = sizes[0]
    lo = rng.uniform(0.0, 0.7, (6, n))
    up = lo + rng.uniform(0.0, 0.3, (6, n))
    up[0] = lo[0]  # a point box
    tn = ArrayNet(net)
    nb = node_bounds(tn, lo, up, t)
    # the plain bound: sum_k max(U_k - t_k, t_k - L_k) from CROWN output bounds
    out = layer_bounds(tn, lo, up, output=True)
    plain = np.maximum(out.upper[-1] - t, t - out.lower[-1]).sum(-1)
    for i in range(len(lo)):
        X = rng.uniform(lo[i], up[i], (10_000, n))
        corners = np.array(list(itertools.product(*zip(lo[i], up[i], strict=True))))
        sampled = _l1(net, np.vstack([X, corners]), t).max()
        assert sampled <= nb.value[i] + 1e-9 * (1 + sampled)
        assert nb.value[i] <= plain[i] + 1e-9 * (1 + plain[i])  # never looser than the plain sum
        assert np.all(nb.vertex[i] >= lo[i] - 1e-12) and np.all(nb.vertex[i] <= up[i] + 1e-12)
    assert abs(nb.value[0] - _l1(net, lo[0], t)) <= 1e-9 * (1 + nb.value[0])  # exact on a point


def test_reported_bound_holds_on_10000_sampled_points_even_when_stopped_early():
    net, t, _, lo, up = _problem([5, 32, 32, 16], 0.3, 7)
    rng = np.random.default_rng(0)
    sampled = _l1(net, rng.uniform(lo, up, (10_000, 5)), t).max()
    for max_nodes in (1, 50, None):
        r = worst_bab(net, t, lo, up, time_limit=20, max_nodes=max_nodes)
        assert sampled <= r.bound + 1e-9
        assert r.objective <= r.bound


def test_tiny_time_limit_returns_a_design_a_bound_and_a_gap():
    net, t, _, lo, up = _problem([8, 64, 64, 32], 0.3, 3)
    r = worst_bab(net, t, lo, up, time_limit=0.02)
    assert r.status == "time_limit" and r.message == "time limit reached"
    assert r.x.shape == (8,) and np.all(r.x >= lo) and np.all(r.x <= up)
    assert np.isfinite(r.bound) and r.bound >= r.objective and 0 < r.gap < np.inf
    assert r.seconds < 0.02 + TIME_SLACK_S  # the time limit is honoured


def test_stop_event_interrupts():
    net, t, _, lo, up = _problem([8, 64, 64, 32], 0.3, 3)
    stop = threading.Event()
    stop.set()
    r = worst_bab(net, t, lo, up, time_limit=20, stop=stop)
    assert r.status == "interrupted" and r.bound >= r.objective


def test_grid_inputs_match_enumeration_of_the_grid_points():
    net, t, *_ = _problem([3, 16, 16, 6], 0.0, 5)
    steps = np.array([0.1, 0.1, 0.1])
    lo, up = np.array([0.15, 0.3, 0.0]), np.array([0.96, 0.8, 0.5])  # snapped onto 0.1 k
    r = worst_bab(net, t, lo, up, steps=steps, origin=np.zeros(3), time_limit=20)
    axes = [np.arange(a, b + 1e-9, 0.1) for a, b in [(0.2, 0.9), (0.3, 0.8), (0.0, 0.5)]]
    pts = np.array(list(itertools.product(*axes)))
    values = _l1(net, pts, t)
    assert r.status == "optimal"
    assert abs(r.objective - values.max()) <= 1e-4 * values.max()
    assert r.bound >= values.max() - 1e-12
    assert np.allclose(r.x * 10, np.round(r.x * 10), atol=1e-9)  # on the grid


def test_mixed_grid_and_continuous_inputs_agree_with_the_milp():
    net, t, *_ = _problem([3, 12, 12, 5], 0.0, 6)
    x0 = np.array([3 / 7, 0.5, 4 / 7])
    grid = [7, 0, 7]
    a = worst_case(net, x0, t, 0.3, time_limit=20, threads=1, method="bab", grid=grid)
    b = worst_case(net, x0, t, 0.3, time_limit=20, threads=1, method="milp", grid=grid)
    assert a.status == "optimal" and b.status == "optimal"
    assert abs(a.objective - b.objective) <= 1e-4 * max(1.0, b.objective)
    for r in (a, b):
        k = r.worst_design[[0, 2]] * 7
        assert np.allclose(k, np.round(k), atol=1e-7)


def test_paper_photonic_net_eps_005_certifies(paper_nets_dir: Path):
    """``paper_nets_dir`` (tests/conftest.py) skips where ../shared/paper-nets is absent."""
    from nsmlib.io import read_network

    net = read_network(paper_nets_dir / "photonic_net_smallertst.onnx")
    rng = np.random.default_rng(0)
    x_t = rng.uniform(0.1, 0.9, 4)
    x0 = np.clip(x_t + rng.normal(0.0, 0.02, 4), 0.0, 1.0)
    t = net.forward(x_t)
    bab = worst_case(net, x0, t, 0.05, time_limit=30, threads=1, method="bab")
    assert bab.status == "optimal" and bab.method == "bab"
    milp = worst_case(net, x0, t, 0.05, time_limit=3, threads=1, method="milp")
    assert milp.objective <= bab.bound + 1e-9  # the certificate holds for the MILP's design
    assert milp.objective <= bab.objective * (1 + 1e-4) + 1e-9
    assert milp.bound >= bab.objective - 1e-6 * bab.objective  # and the MILP's bound for ours
