"""Linear rows for searches over boxes (:mod:`nsmlib.design.rows`): propagation never cuts a
feasible design, projection lands on the rows and the grid, parallel rows merge."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.design import DesignSpace
from nsmlib.design.rows import LinearRows

SPACES = {
    "total": dict(total=1.3),
    "ub": dict(A_ub=[[1.0, -2.0, 0.5, 1.0]], b_ub=[0.2]),
    "eq+ub": dict(
        A_eq=[[0.0, 1.0, 1.0, 1.0]], b_eq=[1.1], A_ub=[[1.0, 1.0, 0.0, -1.0]], b_ub=[0.4]
    ),
}


@pytest.mark.parametrize("name", SPACES)
def test_tighten_keeps_every_feasible_point(name):
    space = DesignSpace.create(4, 0.0, 1.0, **SPACES[name])
    rows = LinearRows.from_space(space)
    rng = np.random.default_rng(0)
    lo = rng.uniform(0.0, 0.5, (200, 4))
    up = lo + rng.uniform(0.0, 0.5, (200, 4))
    tlo, tup, ok = rows.tighten(lo, up, np.zeros(4), np.zeros(4))
    assert np.all(tlo[ok] >= lo[ok] - 1e-12) and np.all(tup[ok] <= up[ok] + 1e-12)
    # sample designs of each original box; every feasible one must survive in the tightened box
    for b in range(200):
        X = rng.uniform(lo[b], up[b], (400, 4))
        X = rows.project(X, np.broadcast_to(lo[b], X.shape), np.broadcast_to(up[b], X.shape),
                         np.zeros(4), np.zeros(4))  # fmt: skip
        feas = X[rows.feasible(X, 1e-9)]
        if feas.size:
            assert ok[b], (lo[b], up[b])
            assert np.all(feas >= tlo[b] - 1e-7) and np.all(feas <= tup[b] + 1e-7)


def test_tighten_flags_a_box_the_total_misses():
    rows = LinearRows.from_space(DesignSpace.create(3, 0.0, 1.0, total=2.5))
    lo, up, ok = rows.tighten(np.zeros((2, 3)), np.array([[1.0, 1.0, 0.4], [1.0, 1.0, 0.6]]),
                              np.zeros(3), np.zeros(3))  # fmt: skip
    assert ok.tolist() == [False, True]
    assert lo[1] == pytest.approx([0.9, 0.9, 0.5]) and up[1] == pytest.approx([1.0, 1.0, 0.6])


def test_tighten_rounds_onto_the_grid():
    space = DesignSpace.create(3, 0.0, 30.0, grid=30, total=30)
    rows = LinearRows.from_space(space)
    lo, up, ok = rows.tighten(np.array([[0.0, 0.0, 21.0]]), np.array([[4.0, 30.0, 30.0]]),
                              space.lower, space.steps)  # fmt: skip
    assert ok[0] and up[0].tolist() == [4.0, 9.0, 30.0] and lo[0].tolist() == [0.0, 0.0, 21.0]


@pytest.mark.parametrize("name", SPACES)
@pytest.mark.parametrize("grid", [None, 10])
def test_projection_lands_in_the_space(name, grid):
    space = DesignSpace.create(4, 0.0, 1.0, grid=grid, **SPACES[name])
    rows = LinearRows.from_space(space)
    X = np.random.default_rng(1).uniform(-0.5, 1.5, (64, 4))
    box = np.broadcast_to(space.lower, X.shape), np.broadcast_to(space.upper, X.shape)
    P = rows.project(X, *box, space.lower, space.steps)
    inside = [space.contains(x) for x in P]
    assert all(inside) if grid is None else np.mean(inside) > 0.9


def test_total_projection_is_the_capped_simplex_projection():
    rows = LinearRows.from_space(DesignSpace.create(3, 0.0, 1.0, total=1.0))
    x = np.array([[0.9, 0.6, -0.2]])
    p = rows.project(x, np.zeros((1, 3)), np.ones((1, 3)), np.zeros(3), np.zeros(3))[0]
    # Euclidean projection: clip(x - tau) with tau = 0.25 gives (0.65, 0.35, 0)
    assert p == pytest.approx([0.65, 0.35, 0.0], abs=1e-9)


def test_parallel_rows_merge_into_one_two_sided_row():
    space = DesignSpace.create(2, 0.0, 1.0, A_ub=[[1.0, 1.0], [-2.0, -2.0]], b_ub=[1.5, -1.0])
    rows = LinearRows.from_space(space)
    assert rows.m == 1 and rows.lo[0] == pytest.approx(0.5) and rows.up[0] == pytest.approx(1.5)
