"""CROWN bounds (:mod:`nsmlib.bab.objective`, :mod:`nsmlib.bounds.crown`) are sound, never looser
than interval bounds, and the same batched as box by box."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nets import small_nets

from nsmlib.bab.objective import _final_pass, _fixed_relaxation, objective_bound
from nsmlib.bounds import BOUND_METHODS, compute_bounds
from nsmlib.bounds.crown import ArrayNet, ArrayRows, layer_bounds
from nsmlib.bounds.interval import interval_bounds
from nsmlib.network import random_mlp

NETS = {f"small{i}": net for i, net in enumerate(small_nets())}
NETS["4-50-50-50-10"] = random_mlp([4, 50, 50, 50, 10], seed=7)


def _boxes(n: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1.0, 0.5, (count, n))
    return lo, lo + rng.uniform(0.05, 1.5, (count, n))


@pytest.mark.parametrize("key", sorted(NETS))
def test_crown_sound_and_never_looser_than_interval(key):
    net = NETS[key]
    lo, up = _boxes(net.input_size, 4, seed=len(key))
    rng = np.random.default_rng(1)
    b = layer_bounds(ArrayNet(net), lo, up, output=True)
    for i in range(len(lo)):
        X = rng.uniform(lo[i], up[i], (10_000, net.input_size))
        ibp = interval_bounds(net, lo[i], up[i])
        for k, a in enumerate(net.pre_activations(X)):
            low, high = b.lower[k][i], b.upper[k][i]
            assert np.all(a >= low - 1e-9) and np.all(a <= high + 1e-9), (i, k)
            assert np.all(low >= ibp.lower[k] - 1e-12) and np.all(high <= ibp.upper[k] + 1e-12)


@pytest.mark.parametrize("key", sorted(NETS))
def test_batched_equals_box_by_box(key):
    net = NETS[key]
    tn = ArrayNet(net)
    lo, up = _boxes(net.input_size, 5, seed=3)
    batch = layer_bounds(tn, lo, up, output=True)
    for i in range(len(lo)):
        one = layer_bounds(tn, lo[i : i + 1], up[i : i + 1], output=True)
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
    tn = ArrayNet(net)
    rng = np.random.default_rng(5)
    lo, up = _boxes(net.input_size, 4, seed=11)
    t = net.forward(rng.uniform(lo[0], up[0])) + 0.1
    lb = layer_bounds(tn, lo, up)
    s0 = np.sign(net.forward((lo + up) / 2) - t)
    ob = objective_bound(tn, lb, lo, up, t, s0, steps=steps)
    for i in range(len(lo)):
        X = rng.uniform(lo[i], up[i], (10_000, net.input_size))
        best = np.abs(net.forward(X) - t).sum(1).min()
        assert float(ob.value[i]) <= best + 1e-9
        corner = ob.corner[i]
        assert np.all(corner >= lo[i]) and np.all(corner <= up[i])


def _torch_bound(
    net, s, alphas, lows, ups, t, xl, xu, rows=None, mu=None, lower_side=None, split=None
):
    """The sign-vector bound written directly in torch (an independent reference)."""
    W = [torch.as_tensor(layer.weight) for layer in net.layers]
    b = [torch.as_tensor(layer.bias) for layer in net.layers]
    lam = s @ W[-1]
    const = (s * (b[-1] - torch.as_tensor(t))).sum(-1)
    for j in range(len(W) - 2, -1, -1):
        lo, up = torch.as_tensor(lows[j]), torch.as_tensor(ups[j])
        unstable = (lo < 0) & (up > 0)
        slope = torch.where(unstable, up / torch.where(unstable, up - lo, 1.0), (lo >= 0) * 1.0)
        c_u = torch.where(unstable, -slope * lo, 0.0)
        a_l = torch.where(unstable, alphas[j], (lo >= 0) * 1.0)
        # lam+ a_l + lam- a_u on z, the upper line's intercept where lam < 0
        lam_z = torch.clamp(lam, min=0) * a_l + torch.clamp(lam, max=0) * slope
        if split is not None:  # the split constraints phi z >= 0, with multipliers beta
            lam_z = lam_z - split[1][j] * torch.as_tensor(split[0][j])
        const = const + (torch.clamp(lam, max=0) * c_u).sum(-1) + lam_z @ b[j]
        lam = lam_z @ W[j]
    shift = 0.0
    if rows is not None:
        A = torch.as_tensor(rows.A)
        lam = lam + torch.as_tensor(mu) @ A
        rup = torch.as_tensor(np.where(np.isfinite(rows.up), rows.up, 0.0))
        rlo = torch.as_tensor(np.where(np.isfinite(rows.lo), rows.lo, 0.0))
        m = torch.as_tensor(mu)
        shift = (m.clamp(min=0) * rup).sum(-1) + (m.clamp(max=0) * rlo).sum(-1)
    xl, xu = torch.as_tensor(xl), torch.as_tensor(xu)
    # the minimising corner; where a coefficient is 0 up to rounding (at the rows' optimal
    # multipliers one is), the side the pass under test took, so that both differentiate the
    # same linear piece
    side = lam >= 0 if lower_side is None else torch.as_tensor(lower_side)
    return const + torch.where(side, lam * xl, lam * xu).sum(-1) - shift


@pytest.mark.parametrize("with_splits", [False, True])
@pytest.mark.parametrize("with_rows", [False, True])
@pytest.mark.parametrize("key", sorted(NETS))
def test_hand_gradient_of_the_bound_matches_torch_autograd(key, with_rows, with_splits):
    """The bound's value and its gradient in (s, alpha, beta), taken by hand through the
    backward pass, against torch's autograd of the same bound written in torch."""
    from nsmlib.bounds.crown import row_multipliers

    net = NETS[key]
    if len(net.layers) < 2:
        pytest.skip("an affine network has no ReLU to relax")
    tn = ArrayNet(net)
    rng = np.random.default_rng(len(key))
    n, K = net.input_size, net.output_size
    lo, up = _boxes(n, 3, seed=21)
    t = rng.normal(size=K)
    n_relu = tn.num_layers - 1
    sizes = [layer.out_features for layer in net.layers[:-1]]
    split = None
    if with_splits:  # random phases on a third of the neurons, random multipliers
        phases = [rng.choice([-1, 0, 0, 1], (3, m)).astype(np.int8) for m in sizes]
        split = (
            [p.astype(np.float64) for p in phases],
            [np.where(p != 0, rng.uniform(0, 1, p.shape), 0.0) for p in phases],
        )
    lb = layer_bounds(tn, lo, up, phases=None if split is None else phases)
    s = rng.uniform(-1, 1, (3, K))
    alphas = [rng.uniform(0, 1, lb.lower[k].shape) for k in range(n_relu)]
    fixed = _fixed_relaxation(lb, n_relu - 1)
    rows = (
        ArrayRows(np.ones((1, n)), np.array([-np.inf]), np.array([0.5 * n])) if with_rows else None
    )
    val, lam, lam_mu, grads, _ = _final_pass(tn, s, alphas, fixed, t, lo, up, rows, True, split)
    g_s, g_alpha, g_beta = grads
    mu = None if rows is None else row_multipliers(lam, np.zeros(3), rows, lo, up)
    s_t = torch.as_tensor(s).requires_grad_(True)
    a_t = [torch.as_tensor(a).requires_grad_(True) for a in alphas]
    b_t = [] if split is None else [torch.as_tensor(b).requires_grad_(True) for b in split[1]]
    side = None if rows is None else lam_mu >= 0
    t_split = None if split is None else (split[0], b_t)
    ref = _torch_bound(net, s_t, a_t, lb.lower, lb.upper, t, lo, up, rows, mu, side, t_split)
    np.testing.assert_allclose(val, ref.detach().numpy(), rtol=1e-10, atol=1e-10)
    grads = torch.autograd.grad(ref.sum(), [s_t, *a_t, *b_t])
    np.testing.assert_allclose(g_s, grads[0].numpy(), rtol=1e-9, atol=1e-9)
    mine = g_alpha + g_beta
    for a, b in zip(mine, grads[1:], strict=True):
        np.testing.assert_allclose(a, b.numpy(), rtol=1e-9, atol=1e-9)
