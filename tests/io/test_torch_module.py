import numpy as np
import pytest
import torch
from torch import nn

from nsmlib.errors import UnsupportedLayerError
from nsmlib.io import read_network


def _check(model, n_in, atol=1e-6):
    model.eval()
    net = read_network(model)
    x = torch.rand(64, n_in, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        ref = model(x).double().numpy()
    np.testing.assert_allclose(net.forward(x.double().numpy()), ref, atol=atol)
    return net


def _bn(n, seed):
    torch.manual_seed(seed)
    bn = nn.BatchNorm1d(n)
    bn.running_mean.uniform_(-1, 1)
    bn.running_var.uniform_(0.5, 2)
    bn.weight.data.uniform_(0.5, 1.5)
    bn.bias.data.uniform_(-0.5, 0.5)
    return bn


@pytest.mark.parametrize(
    "build",
    [
        lambda: nn.Sequential(nn.Linear(3, 5), nn.ReLU(), nn.Linear(5, 2)),
        lambda: nn.Sequential(
            nn.Linear(3, 5), nn.Dropout(0.3), nn.ReLU(), nn.Identity(), nn.Linear(5, 2)
        ),
        lambda: nn.Sequential(nn.Linear(3, 5), _bn(5, 1), nn.ReLU(), nn.Linear(5, 4), _bn(4, 2)),
        lambda: nn.Sequential(
            nn.Sequential(nn.Linear(3, 4), nn.ReLU()), nn.Linear(4, 4), nn.ReLU()
        ),
        lambda: nn.Sequential(
            nn.Linear(3, 6), nn.ReLU(), nn.Linear(6, 6), nn.Linear(6, 6), nn.ReLU(), nn.Linear(6, 1)
        ),
    ],
    ids=["plain", "dropout-identity", "batchnorm", "nested-relu-last", "folded-linears"],
)
def test_sequential_matches_torch(build):
    torch.manual_seed(0)
    _check(build(), 3)


def test_batchnorm_folded_into_one_layer():
    torch.manual_seed(0)
    net = _check(nn.Sequential(nn.Linear(3, 5), _bn(5, 1), nn.ReLU(), nn.Linear(5, 2)), 3)
    assert net.hidden_sizes == [5]


@pytest.mark.parametrize(
    "bad, kind, pos",
    [
        (nn.Sigmoid(), "Sigmoid", "position 2"),
        (nn.Tanh(), "Tanh", "position 2"),
        (nn.Conv1d(1, 1, 1), "Conv1d", "position 2"),
    ],
)
def test_unsupported_modules_named_with_position(bad, kind, pos):
    model = nn.Sequential(nn.Linear(3, 3), nn.ReLU(), bad, nn.Linear(3, 1))
    with pytest.raises(UnsupportedLayerError) as err:
        read_network(model)
    assert kind in str(err.value) and pos in str(err.value)


def test_batchnorm_in_training_mode_rejected():
    model = nn.Sequential(nn.Linear(2, 2), nn.BatchNorm1d(2), nn.ReLU(), nn.Linear(2, 1))
    with pytest.raises(UnsupportedLayerError, match="training mode"):
        read_network(model)  # not .eval()


def test_residual_module_rejected():
    class Residual(nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = nn.Linear(3, 3)

        def forward(self, x):
            return x + self.lin(x)

    with pytest.raises(UnsupportedLayerError, match="Residual"):
        read_network(nn.Sequential(nn.Linear(3, 3), Residual(), nn.Linear(3, 1)))
