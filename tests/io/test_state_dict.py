import numpy as np
import pytest
import torch
from torch import nn

from nsmlib.errors import InputError, UnsupportedLayerError
from nsmlib.io import read_network, read_state_dict


class AuthorsMLP(nn.Module):
    """The paper authors' module: ``layers`` of Linear, ReLU between them in forward()."""

    def __init__(self, sizes):
        super().__init__()
        self.layers = nn.Sequential(
            *[nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:], strict=True)]
        )

    def forward(self, x):
        for lin in self.layers[:-1]:
            x = torch.relu(lin(x))
        return self.layers[-1](x)


@pytest.mark.parametrize("sizes", [[4, 10, 10, 7], [2, 3, 1]])
def test_state_dict_file_matches_forward(tmp_path, sizes):
    torch.manual_seed(0)
    model = AuthorsMLP(sizes)
    path = tmp_path / "net.pt"
    torch.save(model.state_dict(), path)
    net = read_network(path)
    x = torch.rand(32, sizes[0])
    with torch.no_grad():
        ref = model(x).double().numpy()
    np.testing.assert_allclose(net.forward(x.double().numpy()), ref, atol=1e-6)
    assert net.hidden_sizes == sizes[1:-1]
    # the module itself reads the same way
    np.testing.assert_allclose(read_network(model).forward(x.double().numpy()), ref, atol=1e-6)


def test_layers_ordered_by_index_not_by_key_order():
    torch.manual_seed(0)
    model = AuthorsMLP([2, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 1])  # indices 0..10: "10" < "2" as text
    state = dict(reversed(list(model.state_dict().items())))
    net = read_state_dict(state)
    x = torch.rand(8, 2)
    with torch.no_grad():
        np.testing.assert_allclose(
            net.forward(x.double().numpy()), model(x).double().numpy(), atol=1e-6
        )


def test_bad_state_dicts(tmp_path):
    with pytest.raises(UnsupportedLayerError, match="running_mean"):
        read_state_dict(
            {"layers.0.weight": torch.ones(2, 2), "layers.1.running_mean": torch.ones(2)}
        )
    with pytest.raises(UnsupportedLayerError, match="only Linear"):
        read_state_dict({"conv.0.weight": torch.ones(1, 1, 3), "conv.0.bias": torch.ones(1)})
    with pytest.raises(InputError, match="not found"):
        read_network(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(InputError, match="not a readable torch state dict"):
        read_network(junk)
    with pytest.raises(InputError, match="expected one of"):
        read_network(tmp_path / "model.h5")
