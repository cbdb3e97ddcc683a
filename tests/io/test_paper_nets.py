"""The paper authors' real checkpoints (skipped where ../shared/paper-nets is absent)."""

import numpy as np
import pytest
import torch

from nsmlib.io import read_network

NETS = {
    "photonic_net_smallertst": [100, 100],
    "photonic_net_smaller": [150, 150],
    "photonic_net": [200, 200, 200],
}


def _authors_forward(state, x):
    """The authors' MultiLayerPerceptron_forward: ReLU after every Linear but the last."""
    n = len([k for k in state if k.endswith(".weight")])
    for i in range(n):
        x = x @ state[f"layers.{i}.weight"].T.double() + state[f"layers.{i}.bias"].double()
        if i < n - 1:
            x = torch.relu(x)
    return x


@pytest.mark.parametrize("name", sorted(NETS))
def test_checkpoint_and_onnx_match_the_authors_forward(paper_nets_dir, name):
    ort = pytest.importorskip("onnxruntime")
    ckpt = paper_nets_dir / f"{name}.ckpt"
    net = read_network(ckpt)
    assert net.hidden_sizes == NETS[name] and net.output_size == 201
    state = torch.load(ckpt, weights_only=True, map_location="cpu")
    x = np.random.default_rng(0).random((64, net.input_size))
    ref = _authors_forward(state, torch.as_tensor(x)).numpy()
    np.testing.assert_allclose(net.forward(x), ref, atol=1e-9)
    onnx_net = read_network(paper_nets_dir / f"{name}.onnx")
    np.testing.assert_allclose(onnx_net.forward(x), ref, atol=1e-4)
    sess = ort.InferenceSession(
        str(paper_nets_dir / f"{name}.onnx"), providers=["CPUExecutionProvider"]
    )
    np.testing.assert_allclose(sess.run(None, {"x": x.astype(np.float32)})[0], ref, atol=1e-4)
