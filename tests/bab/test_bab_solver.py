"""Branch-and-bound (:func:`nsmlib.bab.branch_and_bound`) against the MILP and enumeration."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from nets import small_nets

from nsmlib.bab import BabResult, UnsupportedByBab, branch_and_bound, solve_box
from nsmlib.design import DesignSpace
from nsmlib.design.snap import snap_designs
from nsmlib.errors import InputError
from nsmlib.methods.enumeration import enumerate_grid
from nsmlib.network import random_mlp
from nsmlib.problem import InverseProblem

TIGHT = {"mip_gap": 1e-9, "abs_gap": 1e-9}


def _target(net, seed: int, offset: float = 0.3) -> np.ndarray:
    """A target slightly off the network's range, so the optimum is positive."""
    rng = np.random.default_rng(seed)
    return net.forward(rng.uniform(0.0, 1.0, net.input_size)) + offset


def _sampled_objective_ok(net, target, tree, samples: int = 64, space=None) -> None:
    """Every node's bound holds on sampled designs of its box (on the space's grid, if any)
    where its ReLU phases hold."""
    rng = np.random.default_rng(0)
    for node in tree.nodes:
        X = rng.uniform(node.lower, node.upper, (samples, node.lower.size))
        if space is not None and space.grid is not None:
            X = snap_designs(space, X)
            X = X[np.all((X >= node.lower - 1e-12) & (X <= node.upper + 1e-12), axis=1)]
        pre = net.pre_activations(X)
        keep = np.ones(len(X), dtype=bool)
        for k, i, sign in tree.phases(node.id):
            keep &= sign * pre[k][:, i] >= 0
        obj = np.abs(net.forward(X[keep]) - target).sum(1)
        assert not obj.size or obj.min() >= node.bound - 1e-9, node.as_dict()


@pytest.mark.parametrize("split", ["input", "relu"])
@pytest.mark.parametrize("i", range(len(small_nets())))
def test_same_optimum_as_milp_on_small_nets(i, split, solve_options):
    net = small_nets()[i]
    t = _target(net, seed=i)
    milp = InverseProblem(net, t, 0.0, 1.0).solve(method="milp", mip_gap=1e-9, **solve_options)
    assert milp.certified
    space = DesignSpace.create(net.input_size, 0.0, 1.0)
    res = branch_and_bound(net, t[None], space, time_limit=20.0, split=split, **TIGHT)
    assert isinstance(res, BabResult) and res.status == "optimal"
    assert res.objective == pytest.approx(milp.objective, abs=1e-6)
    assert res.bound <= res.objective + 1e-12 and res.bound >= milp.objective - 1e-6
    assert res.objective == pytest.approx(float(np.abs(net.forward(res.x[0]) - t).sum()))
    _sampled_objective_ok(net, t, res.tree)


@pytest.mark.parametrize("split", ["input", "relu"])
@pytest.mark.parametrize("grid", [[6, 5, 4], [3, 0, 7]])
def test_grid_matches_enumeration_or_milp(grid, split, solve_options):
    net = random_mlp([3, 8, 8, 2], seed=4)
    t = _target(net, seed=2, offset=0.2)
    space = DesignSpace.create(3, 0.0, 1.0, grid=grid)
    res = branch_and_bound(net, t[None], space, time_limit=20.0, split=split, **TIGHT)
    assert res.status == "optimal"
    assert space.contains(res.x[0])
    if all(grid):
        _, best, _ = enumerate_grid(net, t[None], space)
    else:
        milp = InverseProblem(net, t, 0.0, 1.0, grid=grid).solve(
            method="milp", mip_gap=1e-9, **solve_options
        )
        assert milp.certified
        best = milp.objective
    assert res.objective == pytest.approx(best, abs=1e-6)
    _sampled_objective_ok(net, t, res.tree, space=space)


def test_fixed_inputs_respected(solve_options):
    net = random_mlp([3, 10, 10, 2], seed=9)
    t = _target(net, seed=3)
    fixed = {1: 0.3}
    space = DesignSpace.create(3, 0.0, 1.0, fixed=fixed)
    res = branch_and_bound(net, t[None], space, time_limit=20.0, **TIGHT)
    assert res.status == "optimal" and res.x[0, 1] == 0.3
    milp = InverseProblem(net, t, 0.0, 1.0, fixed=fixed).solve(
        method="milp", mip_gap=1e-9, **solve_options
    )
    assert res.objective == pytest.approx(milp.objective, abs=1e-6)


def test_every_input_fixed_is_one_point():
    net = random_mlp([2, 6, 2], seed=1)
    t = np.zeros(2)
    space = DesignSpace.create(2, 0.0, 1.0, fixed={0: 0.2, 1: 0.7})
    res = branch_and_bound(net, t[None], space, time_limit=5.0)
    assert res.status == "optimal" and res.tree.counts()["point"] == 1
    assert res.objective == pytest.approx(res.bound)
    np.testing.assert_array_equal(res.x[0], [0.2, 0.7])


def test_selection_is_named_as_unsupported():
    net = random_mlp([2, 4, 1], seed=0)
    space = DesignSpace.create(2, 0.0, 1.0, select=1)
    with pytest.raises(UnsupportedByBab, match="'select'") as err:
        branch_and_bound(net, np.zeros((1, 1)), space)
    assert isinstance(err.value, InputError) and "decomposition" in str(err.value)


def test_infeasible_fixed_value():
    net = random_mlp([2, 4, 1], seed=0)
    space = DesignSpace.create(2, 0.0, 1.0, fixed={0: 2.0})
    res = branch_and_bound(net, np.zeros((1, 1)), space)
    assert res.status == "infeasible" and res.x is None


def test_time_limit_honoured_on_hard_problem():
    from nsmlib.surrogates import load

    s = load("spectral-8ink")
    space = DesignSpace.create(8, s.lower, s.upper)
    t0 = time.perf_counter()
    res = branch_and_bound(s.network, np.full((1, 31), 0.45), space, time_limit=0.3)
    assert time.perf_counter() - t0 <= 0.3 + 0.5
    assert res.status == "time_limit" and res.x is not None
    assert np.isfinite(res.objective) and 0.0 <= res.bound <= res.objective


def test_stop_event_and_progress():
    net = random_mlp([4, 30, 30, 30, 6], seed=3)
    t = _target(net, seed=1, offset=0.05)
    stop = threading.Event()
    seen = []

    def progress(pt):
        seen.append(pt)
        if pt.nodes >= 20:
            stop.set()

    space = DesignSpace.create(4, 0.0, 1.0)
    res = branch_and_bound(net, t[None], space, stop=stop, on_progress=progress, **TIGHT)
    assert seen and all(p.source == "bab" for p in seen)
    assert res.status == "interrupted" and res.x is not None
    assert res.trace == seen
    incumbents = [p.incumbent for p in seen]
    assert incumbents == sorted(incumbents, reverse=True)


def test_max_nodes_and_no_tree():
    net = random_mlp([4, 30, 30, 30, 6], seed=3)
    t = _target(net, seed=1, offset=0.05)
    space = DesignSpace.create(4, 0.0, 1.0)
    res = branch_and_bound(net, t[None], space, max_nodes=10, record_tree=False, **TIGHT)
    assert res.tree is None and res.status == "time_limit" and "node" in res.message
    assert 10 <= res.nodes <= 10 + 2 * 64


def test_multiple_targets_sum_of_single_solves():
    net = small_nets()[1]
    T = np.stack([_target(net, seed=s) for s in (0, 1, 2)])
    space = DesignSpace.create(net.input_size, 0.0, 1.0)
    res = branch_and_bound(net, T, space, time_limit=20.0, **TIGHT)
    singles = [branch_and_bound(net, t[None], space, **TIGHT) for t in T]
    assert res.status == "optimal" and res.x.shape == (3, net.input_size)
    assert res.objective == pytest.approx(sum(r.objective for r in singles), abs=1e-6)
    assert res.objective == pytest.approx(float(np.abs(net.forward(res.x) - T).sum()))
    assert {n.target for n in res.tree.nodes} == {0, 1, 2}


def test_start_design_and_helper():
    net = small_nets()[0]
    t = _target(net, seed=5)
    res = solve_box(net, t, 0.0, 1.0, start=np.full((1, 2), 0.5), **TIGHT)
    ref = branch_and_bound(net, t[None], DesignSpace.create(2, 0.0, 1.0), **TIGHT)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(ref.objective, abs=1e-9)


@pytest.mark.slow
def test_spectral_4ink_gray_certified(solve_options):
    from nsmlib.surrogates import load

    s = load("spectral-4ink")
    t = np.full(31, 0.45)
    space = DesignSpace.create(4, s.lower, s.upper)
    res = branch_and_bound(s.network, t[None], space, time_limit=30.0)
    assert res.status == "optimal" and res.gap <= 1e-4
    milp = InverseProblem(s.network, t, s.lower, s.upper).solve(
        method="milp", **(solve_options | {"time_limit": 5.0})
    )
    tol = 1e-4 * milp.objective + 1e-6
    if milp.certified:
        assert res.objective == pytest.approx(milp.objective, abs=tol)
    else:
        assert res.objective <= milp.objective + tol
    assert res.bound <= milp.objective + 1e-9
    _sampled_objective_ok(s.network, t, res.tree, samples=16)


def test_injected_designs_become_incumbents_and_are_traced():
    """The hybrid's hook: designs handed in between batches improve the incumbent, the trace
    marks them ``adjoint``, and the certificate is unchanged."""
    from nsmlib.network import random_mlp

    net = random_mlp([3, 12, 12, 4], seed=7)
    x_star = np.array([0.3, 0.8, 0.5])
    t = net.forward(x_star[None])  # reachable: x_star is optimal
    space = DesignSpace.create(3, 0.0, 1.0)
    calls = []

    def inject():
        calls.append(1)
        return x_star[None] if len(calls) == 1 else None

    # no root samples: they would find x_star's piece before the first batch
    res = branch_and_bound(net, t, space, time_limit=20, inject=inject, batch=2, samples=0)
    assert calls, "the search never asked for designs"
    assert res.certified and res.objective < 1e-9
    sources = [p.source for p in res.trace]
    assert "adjoint" in sources
    first = next(p for p in res.trace if p.source == "adjoint")
    assert first.incumbent < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_relu_splits_certify_a_wide_input_net_like_the_milp(seed, solve_options):
    """12 inputs: ``auto`` splits ReLUs (beyond 8 free inputs); the certificate matches the
    MILP's, and every node's bound holds where its phases hold."""
    net = random_mlp([12, 12, 12, 3], seed=seed)
    t = _target(net, seed=seed, offset=0.4)
    milp = InverseProblem(net, t, 0.0, 1.0).solve(method="milp", mip_gap=1e-9, **solve_options)
    assert milp.certified
    space = DesignSpace.create(12, 0.0, 1.0)
    res = branch_and_bound(net, t[None], space, time_limit=30.0, **TIGHT)
    assert res.status == "optimal"
    assert res.objective == pytest.approx(milp.objective, abs=1e-6)
    relu = [n for n in res.tree.nodes if n.split_relu is not None]
    assert relu and all(n.split_dim == -1 for n in relu)
    assert any(res.tree.phases(n.id) for n in res.tree.nodes)
    _sampled_objective_ok(net, t, res.tree, samples=256)


def test_unknown_split_is_named():
    net = random_mlp([2, 4, 1], seed=0)
    with pytest.raises(InputError, match="split must be one of"):
        branch_and_bound(net, [0.0], DesignSpace.create(2, 0.0, 1.0), split="neurons")


def test_root_samples_hit_a_reachable_target_on_a_flat_region():
    """A deep net constant on whole regions (the scaling family): the seeded root sample lands
    in the target's region and certifies at the root."""
    from nsmlib.surrogates import load

    s = load("scaling-depth-6")
    rng = np.random.default_rng(0)
    x = rng.uniform(s.lower, s.upper)
    t = s.network.forward(x)
    space = DesignSpace.create(8, s.lower, s.upper)
    res = branch_and_bound(s.network, t, space, time_limit=20)
    assert res.certified and res.objective <= 1e-9 and res.nodes <= 3
    assert float(np.abs(s.network.forward(res.x[0]) - t).sum()) <= 1e-9
