"""Linear regions of small networks (:mod:`nsmlib.analysis.regions`): exact counts on
hand-made nets, exact breakpoints, region grids and the names of the MILP's columns and rows."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.analysis import regions as ar
from nsmlib.bounds import compute_bounds
from nsmlib.errors import DimensionError, InputError
from nsmlib.formulation.matrix import build_milp
from nsmlib.network import mlp, random_mlp


def abs_net():
    """1 -> [2, 1] -> 1: h = (relu(x), relu(-x)), g = relu(|x| - 0.5), F = g.

    Breakpoints on [-1, 1]: -0.5, 0, 0.5; four pieces.
    """
    return mlp(
        [np.array([[1.0], [-1.0]]), np.array([[1.0, 1.0]]), np.array([[1.0]])],
        [np.zeros(2), np.array([-0.5]), np.zeros(1)],
        name="abs",
    )


def sectors_net():
    """2 -> [3] -> 1 with pre-activations x0, x1, x0 + x1: three lines through the origin cut
    the square into six sectors."""
    return mlp(
        [np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), np.ones((1, 3))],
        [np.zeros(3), np.zeros(1)],
        name="sectors",
    )


def bands_net():
    """2 -> [2, 1] -> 1: layer 0 is (relu(x0), relu(-x0)), layer 1 relu(|x0| - 0.5), so the
    regions are the four vertical bands x0 < -0.5, -0.5 < x0 < 0, 0 < x0 < 0.5, x0 > 0.5."""
    return mlp(
        [np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([[1.0, 1.0]]), np.array([[2.0]])],
        [np.zeros(2), np.array([-0.5]), np.zeros(1)],
        name="bands",
    )


# -- patterns --------------------------------------------------------------------------------
def test_codes_and_labels_agree():
    net = random_mlp([2, 5, 4, 2], seed=4)
    X = np.random.default_rng(0).uniform(-1, 1, size=(500, 2))
    codes = ar.activation_codes(net, X)
    assert codes.shape == (500, 9) and codes.dtype == bool
    labels, unique = ar.region_labels(net, X)
    assert np.array_equal(unique[labels], codes)
    assert np.array_equal(codes[7], np.concatenate(net.activation_pattern(X[7])))


def test_pattern_strings_split_by_layer():
    code = np.array([1, 0, 1, 0, 1, 1, 0], dtype=bool)
    assert ar.pattern_string(code, [3, 4]) == "101|0110"
    parts = ar.split_pattern(code, [3, 4])
    assert [p.tolist() for p in parts] == [[True, False, True], [False, True, True, False]]
    with pytest.raises(DimensionError):
        ar.split_pattern(code, [3, 3])


# -- 1-D -------------------------------------------------------------------------------------
def test_breakpoints_of_one_layer():
    net = mlp([np.array([[1.0], [-1.0]]), np.ones((1, 2))], [np.array([-0.5, -0.25]), np.zeros(1)])
    assert np.allclose(ar.breakpoints_1d(net, -1.0, 1.0), [-0.25, 0.5])
    assert np.allclose(ar.breakpoints_1d(net, 0.0, 1.0), [0.5])
    assert ar.breakpoints_1d(net, 0.6, 1.0).size == 0


def test_breakpoints_of_two_layers():
    assert np.allclose(ar.breakpoints_1d(abs_net(), -1.0, 1.0), [-0.5, 0.0, 0.5])


def test_breakpoints_match_sign_changes_on_a_fine_grid():
    net = random_mlp([1, 6, 4, 1], seed=3)
    bps = ar.breakpoints_1d(net, -2.0, 2.0)
    xs = np.linspace(-2.0, 2.0, 200_001)
    codes = ar.activation_codes(net, xs[:, None])
    changes = np.flatnonzero((codes[1:] != codes[:-1]).any(axis=1))
    assert bps.size == changes.size > 3
    step = xs[1] - xs[0]
    assert np.all(np.abs(bps - 0.5 * (xs[changes] + xs[changes + 1])) <= step)


def test_network_is_affine_between_breakpoints():
    net = random_mlp([1, 5, 5, 2], seed=7)
    bps = ar.breakpoints_1d(net, -1.5, 1.5)
    knots = np.concatenate([[-1.5], bps, [1.5]])
    x = np.random.default_rng(1).uniform(-1.5, 1.5, 300)
    exact = net.forward(x[:, None])
    for k in range(2):
        knot_values = net.forward(knots[:, None])[:, k]
        assert np.allclose(np.interp(x, knots, knot_values), exact[:, k], atol=1e-9)


def test_breakpoints_reject_bad_input():
    with pytest.raises(DimensionError):
        ar.breakpoints_1d(sectors_net(), -1.0, 1.0)
    with pytest.raises(InputError):
        ar.breakpoints_1d(abs_net(), 1.0, -1.0)


# -- 2-D -------------------------------------------------------------------------------------
@pytest.mark.parametrize(("net", "regions"), [(sectors_net(), 6), (bands_net(), 4)])
def test_region_counts_on_hand_made_nets(net, regions):
    grid = ar.region_grid(net, -1.0, 1.0, resolution=60)
    assert grid.num_regions == regions
    assert grid.labels.shape == (60, 60)
    assert grid.values.shape == (60, 60, 1)
    assert len(grid.region_strings()) == regions


def test_bands_are_where_they_should_be():
    grid = ar.region_grid(bands_net(), -1.0, 1.0, resolution=40)
    band = np.digitize(grid.x, [-0.5, 0.0, 0.5])
    # every column is one region, and columns of the same band share it
    assert np.all(grid.labels == grid.labels[0][None, :])
    assert len({(b, grid.labels[0, j]) for j, b in enumerate(band)}) == 4
    boundary_cols = np.flatnonzero(grid.boundaries()[0])
    assert np.allclose(grid.x[boundary_cols], [-0.525, -0.025, 0.475])


def test_grid_pattern_matches_the_network():
    net = random_mlp([2, 4, 3, 2], seed=5)
    grid = ar.region_grid(net, [-1.0, 0.0], [1.0, 2.0], resolution=30)
    X = grid.designs
    assert X[:, 0].min() > -1.0 and X[:, 1].max() < 2.0
    i = 123
    pattern = grid.pattern(grid.labels.ravel()[i])
    for got, want in zip(pattern, net.activation_pattern(X[i]), strict=True):
        assert np.array_equal(got, want)
    assert np.allclose(grid.values.reshape(-1, 2), net.forward(X))


def test_grid_minimum_and_objective():
    net = random_mlp([2, 4, 3], seed=2)
    grid = ar.region_grid(net, -1.0, 1.0, resolution=50)
    t = np.array([0.1, -0.2, 0.3])
    obj = grid.objective(t)
    x, m = grid.minimum(t)
    assert m == pytest.approx(obj.min())
    assert m == pytest.approx(np.abs(net.forward(x) - t).sum())


def test_region_grid_rejects_bad_input():
    with pytest.raises(DimensionError):
        ar.region_grid(abs_net(), -1.0, 1.0)
    with pytest.raises(InputError):
        ar.region_grid(sectors_net(), -1.0, 1.0, resolution=1)


# -- the MILP --------------------------------------------------------------------------------
def test_milp_names():
    net = abs_net()
    bounds = compute_bounds(net, -1.0, 1.0, method="ibp")
    milp = build_milp(net, bounds, target=np.array([0.2]))
    cols = ar.milp_column_names(milp)
    rows = ar.milp_row_names(milp)
    assert len(cols) == milp.num_cols and len(set(cols)) == milp.num_cols
    assert len(rows) == milp.num_rows
    assert cols[milp.x_cols[0]] == "x[0]" and cols[milp.e_cols[0]] == "e[0]"
    assert sum(c.startswith("z[") for c in cols) == milp.num_binaries == 3
    assert {r.split("[")[0] for r in rows} >= {"relu_lower", "relu_upper", "relu_on", "output"}
