"""The library's parallel parts on a real client: the same answers as in one process."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.baselines import brute_force_selection
from nsmlib.bounds import compute_bounds
from nsmlib.design import DesignSpace
from nsmlib.network import random_mlp
from nsmlib.robustness import rank_designs


def test_milp_bounds_on_workers_equal_the_serial_run_exactly(client):
    """The paper's Algorithm 1, one task per neuron, layer by layer."""
    net = random_mlp([3, 10, 10, 10, 2], seed=3)
    space = DesignSpace.create(3, 0, 1, total=1.2)
    a = compute_bounds(net, 0, 1, "milp", t_max=5, space=space, cache=False)
    b = compute_bounds(net, 0, 1, "milp", t_max=5, space=space, cache=False, client=client)
    assert a.info["milp_neurons"] == b.info["milp_neurons"] > 0
    for x, y in zip(a.lower + a.upper, b.lower + b.upper, strict=True):
        np.testing.assert_array_equal(x, y)


def test_rank_designs_on_workers_equals_the_serial_ranking(client):
    net = random_mlp([2, 8, 8, 3], seed=4)
    t = net.forward([0.5, 0.5])
    designs = np.array([[0.5, 0.5], [0.1, 0.9], [0.48, 0.53], [0.8, 0.2]])
    opts = dict(time_limit=20, threads=1)
    here = rank_designs(net, designs, t, 0.05, **opts)
    there = rank_designs(net, designs, t, 0.05, client=client, **opts)
    assert [r["index"] for r in there] == [r["index"] for r in here]
    for a, b in zip(here, there, strict=True):
        assert b["status"] == "optimal"
        assert b["worst"] == pytest.approx(a["worst"], rel=1e-4, abs=1e-6)


def test_certified_brute_force_on_workers_prunes_and_agrees(client):
    net = random_mlp([6, 8, 8, 4], seed=0)
    rng = np.random.default_rng(0)
    x = np.zeros((2, 6))
    x[:, [1, 3]] = rng.random((2, 2))
    targets = net.forward(x) + 0.05 * rng.standard_normal((2, 4))
    opts = dict(certify=True, progress=False, mip_gap=1e-9, time_limit=30, threads=1)
    here = brute_force_selection(net, targets, 0.0, 1.0, 2, **opts)
    there = brute_force_selection(net, targets, 0.0, 1.0, 2, client=client, **opts)
    assert here.certified and there.certified
    assert there.objective == pytest.approx(here.objective, abs=1e-6)
    assert there.subset == here.subset
    assert len(there.evaluated) == len(here.evaluated) == 15
    assert all(e.bound >= there.objective - 1e-6 for e in there.evaluated.values())
