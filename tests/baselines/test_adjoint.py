"""The neural adjoint and the tandem: designs inside the box, objectives that re-simulate."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nets import small_nets

from nsmlib.baselines.adjoint import neural_adjoint
from nsmlib.baselines.tandem import train_tandem
from nsmlib.design import DesignSpace
from nsmlib.errors import DimensionError, InputError
from nsmlib.heuristics.adjoint import diagonal_start
from nsmlib.network import random_mlp


def torch_objective(net, x, t) -> float:
    """``||F(x) - t||_1`` through an independent float64 torch forward pass."""
    model = net.to_torch(torch.float64)
    with torch.no_grad():
        y = model(torch.as_tensor(np.atleast_2d(x), dtype=torch.float64)).numpy()[0]
    return float(np.abs(y - t).sum())


@pytest.mark.parametrize(
    "net", small_nets(), ids=lambda n: f"{n.input_size}-{len(n.layers)}-{n.output_size}"
)
@pytest.mark.parametrize("boundary", ["projection", "loss"])
@pytest.mark.parametrize("init", ["random", "informed"])
def test_adjoint_stays_in_box_and_reports_the_resimulated_objective(net, boundary, init):
    lo = np.full(net.input_size, -0.5)
    up = np.linspace(0.2, 1.0, net.input_size)
    t = net.forward(np.full((1, net.input_size), 2.0))[0] + 0.1  # outside the box's reach
    r = neural_adjoint(net, t, lo, up, boundary=boundary, init=init, starts=16, max_iter=300)
    assert r.method == "adjoint" and r.status == "heuristic"
    assert np.all(r.x >= lo) and np.all(r.x <= up)
    assert r.objective == pytest.approx(torch_objective(net, r.x, t), abs=1e-9)
    assert r.bound == -np.inf and not r.certified


def test_adjoint_reaches_a_reachable_target_closely():
    net = random_mlp([3, 16, 16, 4], seed=5)
    t = net.forward(np.array([[0.2, 0.7, 0.4]]))[0]
    r = neural_adjoint(net, t, 0.0, 1.0, starts=50)
    worst = np.abs(net.forward(np.random.default_rng(0).random((200, 3))) - t).sum(1).mean()
    assert r.objective < 0.02 * worst


def test_adjoint_handles_a_batch_of_targets_each_on_its_own():
    net = random_mlp([2, 8, 3], seed=1)
    T = net.forward(np.array([[0.1, 0.9], [0.5, 0.5], [0.8, 0.3]]))
    rs = neural_adjoint(net, T, 0.0, 1.0, starts=20)
    assert isinstance(rs, list) and len(rs) == 3
    for r, t in zip(rs, T, strict=True):
        assert np.allclose(r.target, t)
        assert r.objective == pytest.approx(torch_objective(net, r.x, t), abs=1e-9)
        assert r.objective < 0.05


def test_adjoint_rounds_to_the_grid_and_repairs_selection():
    net = random_mlp([4, 10, 3], seed=2)
    t = net.forward(np.array([[0.3, 0.0, 0.6, 0.0]]))[0]
    space = DesignSpace.create(4, 0.0, 1.0, grid=10)
    r = neural_adjoint(net, t, design=space, starts=20)
    assert space.contains(r.x)
    sel = DesignSpace.create(4, 0.0, 1.0, select=2)
    r = neural_adjoint(net, t, design=sel, starts=20)
    assert sel.contains(r.x) and (np.abs(r.x) > 1e-9).sum() <= 2


def test_adjoint_takes_explicit_starts_and_rejects_wrong_shapes():
    net = random_mlp([2, 6, 1], seed=0)
    t = np.array([0.1])
    r = neural_adjoint(net, t, 0, 1, init=np.array([[0.5, 0.5], [0.1, 0.9]]), max_iter=50)
    assert r.x.shape == (2,)
    with pytest.raises(DimensionError, match="starts must have shape"):
        neural_adjoint(net, t, 0, 1, init=np.zeros((3, 5)))
    with pytest.raises(InputError, match="unknown init"):
        neural_adjoint(net, t, 0, 1, init="clever")
    with pytest.raises(InputError, match="unknown boundary"):
        neural_adjoint(net, t, 0, 1, boundary="wall")


def test_diagonal_start_is_the_best_point_on_the_diagonal():
    net = random_mlp([3, 8, 2], seed=3)
    t = net.forward(np.full((1, 3), 0.35))[0]
    x = diagonal_start(net, t, np.zeros(3), np.ones(3), points=101)
    assert np.allclose(x, x[0]) and abs(x[0] - 0.35) <= 0.011


def test_tandem_inverts_reachable_targets_better_than_chance():
    net = random_mlp([2, 16, 16, 3], seed=4)
    model = train_tandem(net, 0.0, 1.0, samples=1024, epochs=40, hidden=(32, 32))
    rng = np.random.default_rng(1)
    T = net.forward(rng.random((20, 2)))
    rs = model.invert(T)
    assert len(rs) == 20 and all(r.method == "tandem" for r in rs)
    for r, t in zip(rs, T, strict=True):
        assert np.all(r.x >= 0) and np.all(r.x <= 1)
        assert r.objective == pytest.approx(torch_objective(net, r.x, t), abs=1e-9)
    chance = np.abs(net.forward(rng.random((20, 2))) - T).sum(1).mean()
    assert np.mean([r.objective for r in rs]) < 0.5 * chance
    one = model.invert(T[0])
    assert one.x.shape == (2,)
