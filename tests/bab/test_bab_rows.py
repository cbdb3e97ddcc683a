"""The branch-and-bound under linear design rows (a fixed total, ``A_ub``, ``A_eq``, grids):
certified optima against HiGHS on the MILP and against enumeration of every feasible grid point;
bounds checked by sampling; the elimination of equalities (:mod:`nsmlib.bab.reduce`)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nsmlib.bab import branch_and_bound
from nsmlib.bab.reduce import eliminate
from nsmlib.design import DesignSpace
from nsmlib.network import random_mlp
from nsmlib.problem import invert

TIGHT = {"mip_gap": 1e-9, "abs_gap": 1e-9}
ROWS_GAP = {"mip_gap": 1e-5, "abs_gap": 1e-9}
"""Several rows' multipliers are found by coordinate ascent, which can stall a little short of
the LP value on boxes the rows cut, so continuous cases certify to 1e-5 (grids: exactly)."""
ROWS = {
    "total": dict(total=1.5),
    "rows": dict(A_ub=[[1.0, -1.0, 0.5, 0.0]], b_ub=[0.2], A_eq=[[0.0, 1.0, 1.0, 1.0]], b_eq=[1.2]),
    "ub only": dict(A_ub=[[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 0.0, 0.0]], b_ub=[1.8, 0.1]),
    "fixed+total": dict(total=1.5, fixed={2: 0.25}),
}


def _target(net, seed):
    return net.forward(np.random.default_rng(seed).uniform(0.0, 1.0, net.input_size)) + 0.3


@pytest.mark.parametrize("name", ROWS)
@pytest.mark.parametrize("seed", [0, 1])
def test_same_optimum_as_the_milp(name, seed, solve_options):
    net = random_mlp([4, 12, 12, 3], seed=seed)
    t = _target(net, seed)
    space = DesignSpace.create(4, 0.0, 1.0, **ROWS[name])
    res = branch_and_bound(net, t, space, time_limit=30.0, **ROWS_GAP)
    milp = invert(net, t, 0.0, 1.0, method="milp", mip_gap=1e-9, **ROWS[name], **solve_options)
    assert res.status == "optimal" and milp.certified
    assert res.objective == pytest.approx(milp.objective, rel=2e-5)
    assert res.bound <= milp.objective + 1e-7
    assert space.contains(res.x[0])
    assert res.objective == pytest.approx(float(np.abs(net.forward(res.x[0]) - t).sum()))
    assert res.bound <= res.objective + 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_integer_stack_matches_enumeration(seed):
    """Integer layer counts with a fixed total, as contoning: every stack enumerated."""
    net = random_mlp([4, 10, 10, 3], seed=seed)
    t = net.forward(np.array([1.0, 2.0, 3.0, 3.0])) + 0.05
    space = DesignSpace.create(4, 0.0, 6.0, grid=6, total=9)
    res = branch_and_bound(net, t, space, time_limit=30.0, **TIGHT)
    pts = np.array(list(itertools.product(range(7), repeat=4)), dtype=float)
    pts = pts[pts.sum(1) == 9]
    best = np.abs(net.forward(pts) - t).sum(1).min()
    assert res.status == "optimal" and space.contains(res.x[0])
    assert res.objective == pytest.approx(best, abs=1e-9)


def test_infeasible_rows_say_so():
    net = random_mlp([3, 6, 2], seed=0)
    space = DesignSpace.create(3, 0.0, 1.0, total=3.5)
    res = branch_and_bound(net, np.zeros(2), space, time_limit=5.0)
    assert res.status == "infeasible" and res.x is None and "sum" in res.message


def test_node_bounds_hold_on_the_polytope():
    net = random_mlp([3, 10, 10, 2], seed=3)
    t = _target(net, 3)
    space = DesignSpace.create(3, 0.0, 1.0, A_ub=[[1.0, 2.0, -1.0]], b_ub=[0.6])
    res = branch_and_bound(net, t, space, time_limit=20.0, max_nodes=300, **ROWS_GAP)
    rng = np.random.default_rng(0)
    for node in res.tree.nodes:
        if node.status == "infeasible":
            continue
        X = rng.uniform(node.lower, node.upper, (256, 3))
        X = X[X @ np.array([1.0, 2.0, -1.0]) <= 0.6]
        if X.size:
            assert np.abs(net.forward(X) - t).sum(1).min() >= node.bound - 1e-9


def test_elimination_is_the_same_function_on_the_constraint():
    net = random_mlp([4, 8, 2], seed=5)
    space = DesignSpace.create(4, 0.0, 30.0, grid=30, total=30, fixed={1: 3.0})
    red = eliminate(net, space)
    assert red is not None and red.space.n == 2 and red.space.grid is not None
    Z = np.random.default_rng(0).integers(0, 14, (50, 2)).astype(float)
    X = red.lift(Z)
    assert np.allclose(X.sum(1), 30.0) and np.all(X[:, 1] == 3.0)
    assert np.allclose(red.network.forward(Z), net.forward(X))
    ok = [space.contains(x) for x in X]
    assert ok == [bool(red.space.contains(z)) for z in Z]


def test_solve_through_invert_reports_bab():
    net = random_mlp([4, 12, 3], seed=2)
    t = _target(net, 2)
    res = invert(net, t, 0.0, 1.0, total=2.0, method="bab", time_limit=20.0, threads=1)
    assert res.method == "bab" and res.certified and abs(res.x.sum() - 2.0) < 1e-7
    assert res.forward_error < 1e-9
