import numpy as np
import pytest

from nsmlib.heuristics.gradient import gradient_search
from nsmlib.heuristics.polish import piece_maps, polish
from nsmlib.network import random_mlp


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_piece_maps_reproduce_the_network(seed):
    net = random_mlp([3, 8, 8, 2], seed=seed)
    x = np.random.default_rng(seed).random(3)
    maps = piece_maps(net, net.activation_pattern(x))
    for (A, c), pre in zip(maps, net.pre_activations(x.reshape(1, -1)), strict=True):
        np.testing.assert_allclose(A @ x + c, pre[0], atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_then_polish_improves_and_stays_in_box(seed):
    net = random_mlp([4, 16, 16, 6], seed=seed)
    lo, up = np.full(4, -0.5), np.full(4, 0.5)
    t = net.forward(np.random.default_rng(seed).uniform(-0.5, 0.5, 4))  # reachable
    g = gradient_search(net, t, lo, up, seed=seed, time_budget=2.0)
    assert np.all(g.x >= lo) and np.all(g.x <= up)
    assert abs(g.objective - np.abs(net.forward(g.x) - t).sum()) < 1e-12
    p = polish(net, g.x, t, lo, up)
    assert p.objective <= g.objective + 1e-12
    assert np.all(p.x >= lo - 1e-12) and np.all(p.x <= up + 1e-12)
    assert abs(p.objective - np.abs(net.forward(p.x) - t).sum()) < 1e-12


def test_gradient_search_is_seeded():
    net = random_mlp([3, 8, 2], seed=0)
    t = np.array([0.3, -0.2])
    a = gradient_search(net, t, np.zeros(3), np.ones(3), seed=4, iterations=50, time_budget=30)
    b = gradient_search(net, t, np.zeros(3), np.ones(3), seed=4, iterations=50, time_budget=30)
    np.testing.assert_array_equal(a.x, b.x)


def test_dense_rows_pack_as_scipy_does():
    """solve_highs packs polishing's dense LPs without scipy, entry for entry as csr_matrix."""
    import scipy.sparse as sp

    from nsmlib.solvers.highs import csr_arrays

    rng = np.random.default_rng(0)
    for shape in [(7, 5), (1, 4), (3, 0), (0, 3)]:
        dense = rng.normal(size=shape) * (rng.random(shape) < 0.5)
        if dense.size:
            dense[0, 0] = np.nan
        want = sp.csr_matrix(dense)
        got_shape, indptr, indices, data = csr_arrays(dense)
        assert got_shape == want.shape
        np.testing.assert_array_equal(indptr, want.indptr)
        np.testing.assert_array_equal(indices, want.indices)
        np.testing.assert_array_equal(data, want.data)
        assert csr_arrays(want)[0] == want.shape
