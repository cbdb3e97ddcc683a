"""Convolutional and pooling layers: each read exactly (against torch and onnxruntime), each
formulated exactly (inputs pinned in the MILP), bounded soundly, and inverted to a certificate."""

import io
import warnings

import numpy as np
import pytest
import torch
from onnx import TensorProto, helper, numpy_helper
from torch import nn

from nsmlib import InverseProblem
from nsmlib.bounds import compute_bounds
from nsmlib.errors import UnsupportedLayerError
from nsmlib.formulation.matrix import build_milp
from nsmlib.io import read_network
from nsmlib.io.onnx_graph import read_onnx
from nsmlib.io.torch_module import read_torch_module
from nsmlib.solvers.highs import solve_highs


def _bn(module: nn.Module, seed: int) -> nn.Module:
    gen = torch.Generator().manual_seed(seed)
    for m in module.modules():
        if isinstance(m, (nn.BatchNorm1d, nn.BatchNorm2d)):
            n = m.num_features
            m.running_mean.copy_(torch.rand(n, generator=gen) * 2 - 1)
            m.running_var.copy_(torch.rand(n, generator=gen) * 1.5 + 0.5)
            m.weight.data.copy_(torch.rand(n, generator=gen) + 0.5)
            m.bias.data.copy_(torch.rand(n, generator=gen) - 0.5)
    return module.eval()


# (id, builder, input shape of one sample); each exercises one layer kind or attribute
CASES = [
    ("conv1d", lambda: nn.Sequential(nn.Conv1d(2, 3, 3, 2, 1, 2), nn.ReLU(), nn.Flatten(),
                                     nn.Linear(15, 4)), (2, 11)),
    ("conv1d-same-groups", lambda: nn.Sequential(nn.Conv1d(4, 2, 4, padding="same", groups=2),
                                                 nn.ReLU(), nn.Flatten()), (4, 6)),
    ("conv2d-bn", lambda: nn.Sequential(nn.Conv2d(2, 4, (3, 2), (2, 1), (1, 0), (1, 2), 2),
                                        nn.BatchNorm2d(4), nn.ReLU(), nn.Flatten(),
                                        nn.Linear(64, 3)), (2, 7, 6)),
    ("convtranspose1d", lambda: nn.Sequential(nn.ConvTranspose1d(3, 4, 4, 2, 1, 1, dilation=2),
                                              nn.ReLU(), nn.Conv1d(4, 1, 3, padding=1),
                                              nn.Flatten()), (3, 5)),
    ("convtranspose2d-groups", lambda: nn.Sequential(
        nn.ConvTranspose2d(4, 6, 3, (2, 3), (1, 0), (1, 2), groups=2), nn.ReLU(), nn.Flatten(),
        nn.Linear(288, 2)), (4, 3, 2)),
    ("maxpool2d", lambda: nn.Sequential(nn.Conv2d(1, 2, 3, padding=1), nn.ReLU(),
                                        nn.MaxPool2d(2), nn.Flatten(), nn.Linear(18, 2)),
     (1, 7, 7)),
    ("maxpool1d-signed", lambda: nn.Sequential(nn.Conv1d(1, 2, 3), nn.MaxPool1d(3, 1, 1, 2),
                                               nn.ReLU(), nn.Flatten(), nn.Linear(8, 1)),
     (1, 8)),
    ("maxpool1d-ceil", lambda: nn.Sequential(nn.Conv1d(2, 2, 2), nn.ReLU(),
                                             nn.MaxPool1d(3, 2, 1, ceil_mode=True),
                                             nn.Flatten()), (2, 8)),
    ("avgpool2d", lambda: nn.Sequential(nn.Conv2d(1, 2, 2), nn.ReLU(),
                                        nn.AvgPool2d(2, 1, 1, count_include_pad=False),
                                        nn.Flatten(), nn.Linear(60, 2)), (1, 6, 5)),
    ("avgpool1d-ceil", lambda: nn.Sequential(nn.Conv1d(1, 2, 3), nn.AvgPool1d(3, 2, 1, True),
                                             nn.ReLU(), nn.Flatten()), (1, 9)),
    ("leaky", lambda: nn.Sequential(nn.Linear(4, 6), nn.LeakyReLU(0.2), nn.Linear(6, 2),
                                    nn.LeakyReLU(0.3)), (4,)),
    ("unflatten-metasurface", lambda: nn.Sequential(
        nn.Linear(8, 12), nn.BatchNorm1d(12), nn.ReLU(), nn.Unflatten(1, (3, 4)),
        nn.ConvTranspose1d(3, 2, 4, 2, 1), nn.BatchNorm1d(2), nn.ReLU(),
        nn.Conv1d(2, 1, 3, padding=1), nn.Flatten()), (8,)),
]  # fmt: skip
IDS = [c[0] for c in CASES]


def _model(case) -> tuple[nn.Module, tuple]:
    _, build, shape = case
    torch.manual_seed(3)
    return _bn(build().double(), 5), shape


def _onnx_bytes(model: nn.Module, shape: tuple) -> bytes:
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            model.float(), torch.zeros(1, *shape), buf, dynamo=False,
            input_names=["x"], output_names=["y"],
            dynamic_axes={"x": {0: "batch"}, "y": {0: "batch"}},
        )  # fmt: skip
    model.double()
    return buf.getvalue()


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_torch_reader_matches_torch(case):
    model, shape = _model(case)
    net = read_torch_module(model, input_shape=shape)
    x = torch.randn(32, *shape, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        ref = model(x).reshape(32, -1).numpy()
    np.testing.assert_allclose(net.forward(x.reshape(32, -1).numpy()), ref, atol=1e-10)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_onnx_reader_matches_onnxruntime(case, tmp_path):
    import onnxruntime as ort

    model, shape = _model(case)
    data = _onnx_bytes(model, shape)
    path = tmp_path / "m.onnx"
    path.write_bytes(data)
    net = read_onnx(path)
    x = np.random.default_rng(2).normal(size=(32, *shape)).astype(np.float32)
    ref = ort.InferenceSession(data).run(None, {"x": x})[0].reshape(32, -1)
    np.testing.assert_allclose(net.forward(x.reshape(32, -1).astype(np.float64)), ref, atol=2e-5)


def test_layers_keep_their_kind_and_shape():
    model, shape = _model(CASES[IDS.index("unflatten-metasurface")])
    net = read_torch_module(model, input_shape=shape)
    kinds = [layer.kind for layer in net.layers]
    assert kinds == ["dense+batchnorm", "convtranspose1d+batchnorm", "conv1d"]
    assert net.layers[1].shape == (2, 8) and net.layers[2].shape == (1, 8)
    rows = net.summary()
    assert rows[1]["nonzeros"] < net.layers[1].weight.size  # a convolution is mostly zeros


def _pinned_outputs_match(net, lo, up, xs) -> None:
    b = compute_bounds(net, lo, up, "lp")
    m = build_milp(net, b, target=np.zeros(net.output_size))
    assert m.A.nnz < sum(layer.weight.size for layer in net.layers) + 6 * m.num_cols
    for x in xs:
        cl, cu = m.col_lower.copy(), m.col_upper.copy()
        cl[m.x_cols] = cu[m.x_cols] = x
        for k in range(net.output_size):
            for sign in (1.0, -1.0):
                c = np.zeros(m.num_cols)
                c[m.y_cols[k]] = sign
                out = solve_highs(
                    c, m.A, m.row_lower, m.row_upper, cl, cu, m.integrality,
                    time_limit=20, threads=1, mip_gap=1e-9,
                )  # fmt: skip
                assert out.status == "optimal"
                assert abs(sign * out.objective - net.forward(x)[k]) < 1e-6


@pytest.mark.parametrize("kind", IDS)
def test_milp_with_inputs_pinned_gives_the_forward_pass(kind):
    model, shape = _model(CASES[IDS.index(kind)])
    net = read_torch_module(model, input_shape=shape)
    n = net.input_size
    xs = np.random.default_rng(4).uniform(-1, 1, size=(2, n))
    _pinned_outputs_match(net, -np.ones(n), np.ones(n), xs)


@pytest.mark.parametrize("method", ["ibp", "lp", "crown"])
@pytest.mark.parametrize("kind", ["maxpool2d", "convtranspose2d-groups", "avgpool1d-ceil"])
def test_bounds_hold_on_samples(kind, method):
    model, shape = _model(CASES[IDS.index(kind)])
    net = read_torch_module(model, input_shape=shape)
    n = net.input_size
    b = compute_bounds(net, -np.ones(n), np.ones(n), method)
    x = np.random.default_rng(5).uniform(-1, 1, size=(2000, n))
    for lo, up, a in zip(b.lower, b.upper, net.pre_activations(x), strict=True):
        assert np.all(a >= lo - 1e-7) and np.all(a <= up + 1e-7)


# small ONNX nets, one per new layer kind, inverted to a reachable target
class _Reshape(nn.Module):
    """``x.reshape(-1, n)``: exported as an ONNX ``Reshape`` with a constant shape."""

    def __init__(self, n: int):
        super().__init__()
        self.n = n

    def forward(self, x):
        return x.reshape(-1, self.n)


def _conv_net_onnx(kind: str) -> tuple[bytes, tuple]:
    torch.manual_seed(7)
    if kind == "conv2d-7x7":  # the shape of OMLT's keras_conv_7x7_relu test model
        model = nn.Sequential(nn.Conv2d(1, 2, 4, stride=2), nn.ReLU(), nn.Flatten(),
                              nn.Linear(8, 2))  # fmt: skip
        shape = (1, 7, 7)
    elif kind == "conv-reshape-gemm":  # the shape of OMLT's convx1_gemmx1
        model = nn.Sequential(nn.Conv2d(1, 2, 3, stride=2), nn.ReLU(), _Reshape(8),
                              nn.Linear(8, 3), nn.ReLU(), nn.Linear(3, 2))  # fmt: skip
        shape = (1, 5, 5)
    elif kind == "convtranspose1d-bn":
        model = nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Unflatten(1, (2, 2)),
                              nn.ConvTranspose1d(2, 2, 3, 2, 1, 1), nn.BatchNorm1d(2), nn.ReLU(),
                              nn.Conv1d(2, 1, 3, padding=1), nn.Flatten())  # fmt: skip
        shape = (3,)
    elif kind == "maxpool-leaky":
        model = nn.Sequential(nn.Conv1d(1, 2, 2), nn.LeakyReLU(0.1), nn.MaxPool1d(2),
                              nn.Flatten(), nn.Linear(4, 2))  # fmt: skip
        shape = (1, 5)
    elif kind == "convtranspose2d":
        model = nn.Sequential(nn.Linear(3, 4), nn.ReLU(), nn.Unflatten(1, (1, 2, 2)),
                              nn.ConvTranspose2d(1, 2, 2, stride=2), nn.ReLU(), nn.Flatten(),
                              nn.Linear(32, 2))  # fmt: skip
        shape = (3,)
    elif kind == "avgpool2d":
        model = nn.Sequential(nn.Conv2d(1, 2, 2), nn.ReLU(), nn.AvgPool2d(2), nn.Flatten(),
                              nn.Linear(2, 2))  # fmt: skip
        shape = (1, 3, 3)
    else:  # pragma: no cover
        raise KeyError(kind)
    model = _bn(model.double(), 9)
    return _onnx_bytes(model, shape), shape


INVERT = [
    "conv2d-7x7", "conv-reshape-gemm", "convtranspose1d-bn", "convtranspose2d", "maxpool-leaky",
    "avgpool2d",
]  # fmt: skip


@pytest.mark.parametrize("kind", INVERT)
def test_reachable_target_on_onnx_conv_net_is_certified(kind, tmp_path):
    import onnxruntime as ort

    data, shape = _conv_net_onnx(kind)
    (tmp_path / "m.onnx").write_bytes(data)
    net = read_network(tmp_path / "m.onnx")
    x_star = np.random.default_rng(11).uniform(0.2, 0.8, size=net.input_size)
    t = net.forward(x_star)
    res = InverseProblem(net, t, 0.0, 1.0).solve(time_limit=60, threads=1)
    assert res.status == "optimal"
    assert res.objective < 1e-5
    # re-simulated by onnxruntime, independently of nsmlib's forward pass
    y = ort.InferenceSession(data).run(None, {"x": res.x.reshape(1, *shape).astype(np.float32)})
    assert np.abs(y[0].reshape(-1) - t).sum() < 1e-3


def test_search_paths_agree_on_a_conv_net(tmp_path):
    data, _ = _conv_net_onnx("maxpool-leaky")
    (tmp_path / "m.onnx").write_bytes(data)
    net = read_network(tmp_path / "m.onnx")
    t = net.forward(np.full(net.input_size, 0.5)) + np.array([0.3, -0.2])  # not reachable
    samples = np.random.default_rng(0).random((20000, net.input_size))
    sampled = np.abs(net.forward(samples) - t).sum(axis=1).min()
    objectives = {}
    for method in ("bab", "milp"):
        res = InverseProblem(net, t, 0.0, 1.0).solve(method=method, time_limit=60, threads=1)
        assert res.status == "optimal"
        assert abs(res.objective - np.abs(net.forward(res.x) - t).sum()) < 1e-6
        assert res.objective <= sampled + 1e-9
        objectives[method] = res.objective
    assert objectives["bab"] == pytest.approx(objectives["milp"], abs=1e-5)


def test_gradient_search_runs_on_a_conv_net(tmp_path):
    from nsmlib.heuristics.gradient import gradient_search

    data, _ = _conv_net_onnx("convtranspose1d-bn")
    (tmp_path / "m.onnx").write_bytes(data)
    net = read_network(tmp_path / "m.onnx")
    t = net.forward(np.array([0.3, 0.6, 0.2]))
    out = gradient_search(net, t, np.zeros(3), np.ones(3), starts=8, iterations=300, seed=0)
    assert np.abs(net.forward(out.x) - t).sum() == pytest.approx(out.objective, abs=1e-9)


def _graph(nodes, inits, in_shape, out_shape):
    graph = helper.make_graph(
        nodes, "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["b", *in_shape])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["b", *out_shape])],
        initializer=[numpy_helper.from_array(np.asarray(v), k) for k, v in inits.items()],
    )  # fmt: skip
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])


def _shape_operators_model():
    rng = np.random.default_rng(3)
    inits = {
        "W": rng.normal(size=(3, 2, 2)).astype(np.float32),
        "s": rng.normal(size=(1, 3, 1)).astype(np.float32),
        "shape": np.array([0, 3, 2, 2], dtype=np.int64),
        "ax": np.array([1], dtype=np.int64),
        "G": rng.normal(size=(3, 2)).astype(np.float32),
    }
    nodes = [
        helper.make_node("Transpose", ["x"], ["t"], perm=[0, 2, 1]),  # (4, 2) -> (2, 4)
        helper.make_node("Conv", ["t", "W"], ["c"], pads=[1, 0], strides=[1]),  # (3, 4)
        helper.make_node("Mul", ["c", "s"], ["m"]),
        helper.make_node("Div", ["m", "s"], ["m2"]),
        helper.make_node("Mul", ["m2", "s"], ["m3"]),
        helper.make_node("LeakyRelu", ["m3"], ["l"], alpha=0.05),
        helper.make_node("Reshape", ["l", "shape"], ["r"]),  # (3, 2, 2)
        helper.make_node("GlobalMaxPool", ["r"], ["g"]),  # (3, 1, 1)
        helper.make_node("Flatten", ["g"], ["f"]),  # (3,)
        helper.make_node("Unsqueeze", ["f", "ax"], ["u"]),  # (1, 3)
        helper.make_node("Squeeze", ["u", "ax"], ["v"]),  # (3,)
        helper.make_node("MatMul", ["v", "G"], ["y"]),
    ]  # fmt: skip
    return _graph(nodes, inits, [4, 2], [2])


def test_shape_operators_and_global_pooling_match_onnxruntime():
    import onnxruntime as ort

    model = _shape_operators_model()
    net = read_onnx(model)
    x = np.random.default_rng(4).normal(size=(16, 4, 2)).astype(np.float32)
    sess = ort.InferenceSession(model.SerializeToString())
    ref = sess.run(None, {"x": x})[0]
    np.testing.assert_allclose(net.forward(x.reshape(16, -1).astype(np.float64)), ref, atol=1e-5)


def test_reachable_target_through_shape_operators_is_certified():
    import onnxruntime as ort

    model = _shape_operators_model()
    net = read_onnx(model)
    t = net.forward(np.random.default_rng(5).uniform(0.2, 0.8, size=8))
    res = InverseProblem(net, t, 0.0, 1.0).solve(time_limit=60, threads=1)
    assert res.status == "optimal" and res.objective < 1e-5
    sess = ort.InferenceSession(model.SerializeToString())
    y = sess.run(None, {"x": res.x.reshape(1, 4, 2).astype(np.float32)})[0]
    assert np.abs(y[0] - t).sum() < 1e-3


@pytest.mark.parametrize(
    "module, match",
    [
        (nn.Conv3d(1, 1, 1), "Conv3d at position 2.*3-D"),
        (nn.Conv1d(2, 1, 3, padding=1, padding_mode="reflect"), "Conv1d at position 2.*reflect"),
        (nn.MaxPool1d(2, return_indices=True), "MaxPool1d at position 2.*return_indices"),
        (nn.Conv2d(2, 1, 3), "Conv2d at position 2.*channels, height, width"),
    ],
)
def test_unsupported_attributes_named_with_position(module, match):
    model = nn.Sequential(nn.Linear(8, 8), nn.Unflatten(1, (2, 4)), module, nn.Flatten())
    with pytest.raises(UnsupportedLayerError, match=match):
        read_torch_module(model.eval())


def test_conv_first_needs_the_input_shape():
    with pytest.raises(UnsupportedLayerError, match="input_shape"):
        read_torch_module(nn.Sequential(nn.Conv1d(1, 1, 2), nn.Flatten()))


@pytest.mark.parametrize(
    "node, match",
    [
        (helper.make_node("ConvTranspose", ["x", "W"], ["y"], output_shape=[5]), "output_shape"),
        (helper.make_node("Conv", ["x", "W"], ["y"], auto_pad="WEIRD"), "auto_pad"),
        (helper.make_node("MaxPool", ["x"], ["y", "i"], kernel_shape=[2]), "Indices"),
    ],
)
def test_unsupported_onnx_attributes_named(node, match):
    model = _graph([node], {"W": np.ones((2, 2, 2), np.float32)}, [2, 4], [2, 3])
    with pytest.raises(UnsupportedLayerError, match=f"node 0.*{match}"):
        read_onnx(model)
