import numpy as np
import pytest

from nsmlib.bounds import BOUND_METHODS, compute_bounds
from nsmlib.errors import DimensionError, InputError
from nsmlib.network import random_mlp

NETS = {
    "2-8-8-3": ([2, 8, 8, 3], 0, 1),
    "4-20-20-20-5": ([4, 20, 20, 20, 5], 0, 1),
    "3-16-16-2 shifted box": ([3, 16, 16, 2], -2, 0.5),
}


@pytest.mark.parametrize("method", sorted(BOUND_METHODS))
@pytest.mark.parametrize("key", sorted(NETS))
def test_bounds_are_sound_under_sampling(method, key):
    sizes, lo, up = NETS[key]
    net = random_mlp(sizes, seed=len(key))
    b = compute_bounds(net, lo, up, method)
    rng = np.random.default_rng(1)
    x = lo + (up - lo) * rng.random((20000, sizes[0]))
    corners = lo + (up - lo) * rng.integers(0, 2, size=(2000, sizes[0]))
    assert b.contains(net.pre_activations(np.vstack([x, corners])), tol=1e-9)
    counts = b.counts()
    assert [sum(c.values()) for c in counts] == sizes[1:-1]


@pytest.mark.parametrize("key", sorted(NETS))
def test_lp_never_wider_than_interval(key):
    sizes, lo, up = NETS[key]
    net = random_mlp(sizes, seed=len(key))
    ibp = compute_bounds(net, lo, up, "ibp")
    lp = compute_bounds(net, lo, up, "lp")
    for l_lo, l_up, i_lo, i_up in zip(lp.lower, lp.upper, ibp.lower, ibp.upper, strict=True):
        assert np.all(l_lo >= i_lo - 1e-12) and np.all(l_up <= i_up + 1e-12)
    assert lp.num_unstable <= ibp.num_unstable
    # the first layer is exact under intervals: a box maps to its image's bounding box exactly
    np.testing.assert_allclose(lp.lower[0], ibp.lower[0])


def test_lp_time_budget_keeps_interval_bounds():
    net = random_mlp([4, 30, 30, 30, 2], seed=3)
    b = compute_bounds(net, 0, 1, "lp", time_budget=0.0)
    ibp = compute_bounds(net, 0, 1, "ibp")
    assert b.info["complete"] is False
    assert b.num_unstable == ibp.num_unstable


def test_paper_net_lp_stabilises_neurons(paper_nets_dir):
    from nsmlib.io import read_network

    net = read_network(paper_nets_dir / "photonic_net_smallertst.ckpt")
    ibp = compute_bounds(net, 0, 1, "ibp")
    lp = compute_bounds(net, 0, 1, "lp")
    assert lp.num_unstable < ibp.num_unstable
    x = np.random.default_rng(0).random((20000, 4))
    assert lp.contains(net.pre_activations(x), tol=1e-9)


def test_bad_boxes():
    net = random_mlp([3, 4, 1])
    with pytest.raises(DimensionError, match="lower bound has 2 entries"):
        compute_bounds(net, [0, 0], 1)
    with pytest.raises(InputError, match="above upper bound"):
        compute_bounds(net, [0, 2, 0], 1)
    with pytest.raises(InputError, match="finite"):
        compute_bounds(net, 0, np.inf)
    with pytest.raises(InputError, match="unknown bound method"):
        compute_bounds(net, 0, 1, "milp-someday")


def test_sparse_layers_give_the_same_crown_bounds(monkeypatch):
    """A convolution's matrix is held sparse by ArrayNet; the bounds and the branch-and-bound's
    node bound are those of the dense matrices."""
    import torch
    from torch import nn

    from nsmlib.bab.objective import objective_bound
    from nsmlib.bounds import crown
    from nsmlib.io.torch_module import read_torch_module

    torch.manual_seed(0)
    model = nn.Sequential(
        nn.Linear(4, 32), nn.ReLU(), nn.Unflatten(1, (2, 16)), nn.ConvTranspose1d(2, 4, 4, 2, 1),
        nn.ReLU(), nn.Conv1d(4, 2, 3, padding=1), nn.ReLU(), nn.Flatten(), nn.Linear(64, 3),
    ).eval()  # fmt: skip
    net = read_torch_module(model.double())
    lo, up = np.zeros((3, 4)), np.ones((3, 4))
    lo[1:, 0], up[2, 1] = 0.5, 0.4
    dense_net = crown.ArrayNet(net)
    monkeypatch.setattr(crown, "SPARSE_MIN_SIZE", 0)
    sparse_net = crown.ArrayNet(net)
    assert hasattr(sparse_net.W[1], "toarray") and not hasattr(dense_net.W[1], "toarray")
    a = crown.layer_bounds(dense_net, lo, up, output=True)
    b = crown.layer_bounds(sparse_net, lo, up, output=True)
    for la, lb in zip(a.lower + a.upper, b.lower + b.upper, strict=True):
        np.testing.assert_allclose(la, lb, atol=1e-10)
    t = np.array([0.1, -0.2, 0.3])
    s0 = np.tile(np.array([1.0, -1.0, 1.0]), (3, 1))
    oa = objective_bound(dense_net, a, lo, up, t, s0)
    ob = objective_bound(sparse_net, b, lo, up, t, s0)
    np.testing.assert_allclose(oa.value, ob.value, atol=1e-9)


def test_auto_starts_from_crown_and_stays_sound():
    net = random_mlp([3, 30, 30, 30, 2], seed=8)
    lo, up = np.array([0.2, 0.1, 0.4]), np.array([0.3, 0.25, 0.5])
    crown_b = compute_bounds(net, lo, up, "crown")
    auto_b = compute_bounds(net, lo, up, "auto", cache=False)
    x = lo + (up - lo) * np.random.default_rng(0).random((3000, 3))
    for k, a in enumerate(net.pre_activations(x)):
        assert np.all(auto_b.lower[k] >= crown_b.lower[k] - 1e-9)
        assert np.all(auto_b.upper[k] <= crown_b.upper[k] + 1e-9)
        assert np.all(a >= auto_b.lower[k] - 1e-7) and np.all(a <= auto_b.upper[k] + 1e-7)
    assert "crown_seconds" in auto_b.info
