"""Layer pictures: the table lists every layer, the activations follow the layer shapes."""

import numpy as np
import pytest
import torch
from torch import nn

from nsmlib.io.torch_module import read_torch_module
from nsmlib.network import random_mlp
from nsmlib.plots.layers import channel_activations, layer_table


@pytest.fixture(scope="module")
def conv_net():
    torch.manual_seed(0)
    model = nn.Sequential(
        nn.Conv2d(1, 3, 3), nn.ReLU(), nn.Flatten(), nn.Unflatten(1, (3, 25)),
        nn.Conv1d(3, 2, 3), nn.ReLU(), nn.Flatten(), nn.Linear(46, 2),
    ).eval()  # fmt: skip
    return read_torch_module(model.double(), input_shape=(1, 7, 7))


def test_layer_table_lists_kinds_and_nonzeros(conv_net):
    fig = layer_table(conv_net)
    cells = fig.data[0].cells.values
    assert list(cells[1]) == ["conv2d", "conv1d", "dense"]
    assert cells[2][0] == "3 x 5 x 5"
    assert int(cells[5][0].replace(",", "")) == 3 * 9 * 25  # each output sees a 3x3 window


def test_channel_activations_draw_each_channel_layer(conv_net):
    x = np.random.default_rng(0).random(49)
    fig = channel_activations(conv_net, x)
    assert len(fig.data) == 2
    first = np.asarray(fig.data[0].z, dtype=float)
    assert first.shape == (5, 3 * 6)  # three 5x5 channels side by side, a gap column each
    relu = np.maximum(conv_net.pre_activations(x[None])[0][0], 0).reshape(3, 5, 5)
    np.testing.assert_allclose(first[:, :5], relu[0])
    assert np.asarray(fig.data[1].z).shape == (2, 23)


def test_dense_net_has_no_channel_picture():
    fig = channel_activations(random_mlp([3, 4, 2]), np.zeros(3))
    assert len(fig.data) == 0 and "no layer" in fig.layout.title.text
