"""CROWN bounds (:mod:`nsmlib.bab.objective`, :mod:`nsmlib.bounds.crown`) are sound, never looser
than interval bounds, and the same batched as box by box."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nets import small_nets

from nsmlib.bab.objective import objective_bound
from nsmlib.bounds import BOUND_METHODS, compute_bounds
from nsmlib.bounds.crown import TorchNet, layer_bounds
from nsmlib.bounds.interval import interval_bounds
from nsmlib.network import random_mlp

NETS = {f"small{i}": net for i, net in enumerate(small_nets())}
NETS["4-50-50-50-10"] = random_mlp([4, 50, 50, 50, 10], seed=7)


def _boxes(n: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1.0, 0.5, (count, n))
    return lo, lo + rng.uniform(0.05, 1.5, (count, n))


def _t(a) -> torch.Tensor:
    return torch.as_tensor(np.asarray(a, dtype=np.float64), dtype=torch.float64)


@pytest.mark.parametrize("key", sorted(NETS))
def test_crown_sound_and_never_looser_than_interval(key):
    net = NETS[key]
    lo, up = _boxes(net.input_size, 4, seed=len(key))
    rng = np.random.default_rng(1)
    with torch.no_grad():
        b = layer_bounds(TorchNet(net), _t(lo), _t(up), output=True)
    for i in range(len(lo)):
        X = rng.uniform(lo[i], up[i], (10_000, net.input_size))
        ibp = interval_bounds(net, lo[i], up[i])
        for k, a in enumerate(net.pre_activations(X)):
            low, high = b.lower[k][i].numpy(), b.upper[k][i].numpy()
            assert np.all(a >= low - 1e-9) and np.all(a <= high + 1e-9), (i, k)
            assert np.all(low >= ibp.lower[k] - 1e-12) and np.all(high <= ibp.upper[k] + 1e-12)


@pytest.mark.parametrize("key", sorted(NETS))
def test_batched_equals_box_by_box(key):
    net = NETS[key]
    tn = TorchNet(net)
    lo, up = _boxes(net.input_size, 5, seed=3)
    with torch.no_grad():
        batch = layer_bounds(tn, _t(lo), _t(up), output=True)
        for i in range(len(lo)):
            one = layer_bounds(tn, _t(lo[i : i + 1]), _t(up[i : i + 1]), output=True)
            for k in range(len(net.layers)):
                np.testing.assert_allclose(one.lower[k][0], batch.lower[k][i], atol=1e-10)
                np.testing.assert_allclose(one.upper[k][0], batch.upper[k][i], atol=1e-10)


def test_crown_is_registered_and_tighter_on_deep_net():
    assert "crown" in BOUND_METHODS
    net = NETS["4-50-50-50-10"]
    crown = compute_bounds(net, 0.0, 1.0, "crown")
    ibp = compute_bounds(net, 0.0, 1.0, "ibp")
    assert crown.method == "crown"
    assert crown.num_unstable <= ibp.num_unstable
    assert sum(crown.total_width()) < sum(ibp.total_width())
    X = np.random.default_rng(0).uniform(0.0, 1.0, (5000, 4))
    assert crown.contains(net.pre_activations(X))


@pytest.mark.parametrize("steps", [0, 10])
@pytest.mark.parametrize("key", sorted(NETS))
def test_objective_bound_below_sampled_minimum(key, steps):
    net = NETS[key]
    tn = TorchNet(net)
    rng = np.random.default_rng(5)
    lo, up = _boxes(net.input_size, 4, seed=11)
    t = net.forward(rng.uniform(lo[0], up[0])) + 0.1
    with torch.no_grad():
        lb = layer_bounds(tn, _t(lo), _t(up))
    s0 = torch.sign(torch.as_tensor(net.forward((lo + up) / 2) - t))
    ob = objective_bound(tn, lb, _t(lo), _t(up), _t(t), s0, steps=steps)
    for i in range(len(lo)):
        X = rng.uniform(lo[i], up[i], (10_000, net.input_size))
        best = np.abs(net.forward(X) - t).sum(1).min()
        assert float(ob.value[i]) <= best + 1e-9
        corner = ob.corner[i].numpy()
        assert np.all(corner >= lo[i]) and np.all(corner <= up[i])
