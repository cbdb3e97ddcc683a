"""Combinatorial design constraints: checked against brute force (subsets, patterns, grids)."""

import itertools

import numpy as np
import pytest

from nsmlib import InverseProblem, invert
from nsmlib.design import DesignSpace, InfeasibleDesignError
from nsmlib.methods.enumeration import enumerate_grid, enumerate_patterns
from nsmlib.network import random_mlp

SOLVE = {"time_limit": 60.0, "threads": 1, "mip_gap": 1e-9}


def _net(seed, sizes=(3, 4, 4, 2)):
    return random_mlp(list(sizes), seed=seed)


def _targets(net, k, seed):
    rng = np.random.default_rng(seed)
    return net.forward(rng.random((k, net.input_size))) + rng.normal(0, 0.2, (k, net.output_size))


def _best_with_support(net, t, subset, lo=0.0, up=1.0):
    n = net.input_size
    lower = np.where(np.isin(np.arange(n), subset), lo, 0.0)
    upper = np.where(np.isin(np.arange(n), subset), up, 0.0)
    return enumerate_patterns(net, t, lower, upper)[1]


@pytest.mark.parametrize("method", ["milp", "decomposition"])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("select", [1, 2])
def test_selection_equals_brute_force_over_subsets(seed, select, method):
    net = _net(seed)
    t = _targets(net, 1, seed)[0]
    brute = min(_best_with_support(net, t, s) for s in itertools.combinations(range(3), select))
    res = invert(net, t, 0, 1, select=select, method=method, **SOLVE)
    assert res.status == "optimal" and res.method == method
    assert abs(res.objective - brute) <= 1e-6
    assert len(res.selected) <= select
    assert np.count_nonzero(res.x) <= select


def test_several_targets_share_one_selection():
    net = _net(3)
    T = _targets(net, 3, 3)
    brute = min(sum(_best_with_support(net, t, (i,)) for t in T) for i in range(net.input_size))
    res = invert(net, T, 0, 1, select=1, **SOLVE)
    assert res.status == "optimal"
    assert res.x.shape == (3, 3) and res.prediction.shape == (3, 2)
    assert abs(res.objective - brute) <= 1e-6
    support = np.flatnonzero((np.abs(res.x) > 1e-9).any(axis=0))
    assert len(support) <= 1 and list(support) == res.selected
    np.testing.assert_allclose(res.prediction, net.forward(res.x), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("select", [None, 2])
def test_grid_milp_equals_enumeration_of_every_point(seed, select):
    net = _net(seed)
    t = _targets(net, 1, seed + 10)[0]
    space = DesignSpace.create(3, 0, 1, grid=4, select=select)
    _, brute, points = enumerate_grid(net, t, space)
    assert points == (125 if select is None else 1 + 3 * 4 + 3 * 16)  # supports of size <= 2
    milp = InverseProblem(net, t, design=space).solve(method="milp", **SOLVE)
    auto = InverseProblem(net, t, design=space).solve(**SOLVE)
    assert milp.status == "optimal" and milp.method == "milp"
    assert auto.method == "enumeration" and auto.gap == 0.0
    assert abs(milp.objective - brute) <= 1e-6 and abs(auto.objective - brute) <= 1e-12
    assert space.contains(milp.x) and space.contains(auto.x)


def test_fixed_total_and_linear_constraints_hold_and_match_the_pyomo_form():
    import pyomo.environ as pyo

    net = _net(4, (4, 6, 6, 3))
    t = _targets(net, 1, 4)[0]
    res = invert(net, t, 0, 1, total=1.5, A_ub=[[1, -1, 0, 0]], b_ub=[0.1], fixed={3: 0.2}, **SOLVE)
    assert res.status == "optimal"
    assert abs(res.x.sum() - 1.5) < 1e-7 and res.x[0] - res.x[1] <= 0.1 + 1e-7
    assert abs(res.x[3] - 0.2) < 1e-9
    p = InverseProblem(net, t, 0, 1)
    m = p.model
    m.total = pyo.Constraint(expr=sum(m.x[i] for i in range(4)) == 1.5)
    m.diff = pyo.Constraint(expr=m.x[0] - m.x[1] <= 0.1)
    m.x[3].fix(0.2)
    other = p.solve(**SOLVE)
    assert other.status == "optimal"
    assert abs(other.objective - res.objective) <= 1e-6


@pytest.mark.parametrize(
    "constraints, words",
    [
        ({"total": 5.0}, "sum 5 is out of reach"),
        ({"total": 1.5, "select": 1}, "sum 1.5 is out of reach"),
        ({"grid": 2, "total": 0.25}, "the grid"),
        ({"A_ub": [[1, 1, 1]], "b_ub": [-1.0]}, "A_ub"),
        ({"select": 1, "fixed": {0: 0.5, 1: 0.5}}, "select 1 conflicts"),
    ],
)
def test_infeasible_combinations_are_named(constraints, words):
    net = _net(0)
    t = _targets(net, 1, 0)[0]
    res = invert(net, t, 0, 1, time_limit=20, **constraints)
    assert res.status == "infeasible" and res.x is None
    assert words in res.message
    with pytest.raises(InfeasibleDesignError, match=words.split()[0]):
        DesignSpace.create(3, 0, 1, **constraints).check_feasible()


def test_contoning_like_counts_sum_on_a_grid():
    net = random_mlp([5, 8, 8, 4], seed=6)
    t = _targets(net, 1, 6)[0]
    res = invert(net, t, 0, 10, grid=10, total=10, method="milp", **SOLVE)
    assert res.status == "optimal"
    assert np.allclose(res.x, np.round(res.x)) and abs(res.x.sum() - 10) < 1e-9
    enum = invert(net, t, 0, 10, grid=10, total=10, method="enumeration", time_limit=60)
    assert abs(enum.objective - res.objective) <= 1e-6


def test_paper_net_10nm_grid_is_certified_exactly(paper_nets_dir):
    """4 inputs on the 10 nm grid (8 values each, 4096 designs): the certified optimum is the
    minimum over all 4096 designs."""
    from nsmlib.io import read_network

    net = read_network(paper_nets_dir / "photonic_net_smallertst.ckpt")
    rng = np.random.default_rng(0)
    g = np.linspace(0, 1, 8)
    X = np.array(np.meshgrid(g, g, g, g, indexing="ij")).reshape(4, -1).T
    Y = net.forward(X)
    for _ in range(3):
        t = net.forward(rng.random(4))  # off the grid: not reachable on it
        res = invert(net, t, 0, 1, grid=7, time_limit=120, threads=1)
        assert res.status == "optimal" and res.method == "enumeration" and res.gap == 0.0
        assert abs(res.objective - np.abs(Y - t).sum(axis=1).min()) <= 1e-9
        assert np.all(np.isclose(res.x * 7, np.round(res.x * 7)))
