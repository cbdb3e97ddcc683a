import numpy as np
import pytest

from nsmlib.errors import InputError
from nsmlib.methods.enumeration import enumerate_patterns
from nsmlib.network import random_mlp


def test_enumeration_not_above_a_dense_grid(tiny_net):
    g = np.linspace(0, 1, 201)
    X = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    for t in (0.25, -0.7, 1.2):
        _, best, _ = enumerate_patterns(tiny_net, [t], 0, 1)
        grid = np.abs(tiny_net.forward(X)[:, 0] - t).min()
        assert best <= grid + 1e-9
        assert best >= grid - 0.02  # the grid is within 1/200 of every point


def test_enumeration_refuses_large_nets():
    with pytest.raises(InputError, match="patterns"):
        enumerate_patterns(random_mlp([2, 20, 2]), [0, 0], 0, 1)
