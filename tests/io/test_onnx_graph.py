import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from nsmlib.errors import UnsupportedLayerError
from nsmlib.io import read_network
from nsmlib.io.export import to_onnx
from nsmlib.network import random_mlp

ort = pytest.importorskip("onnxruntime")


def _model(nodes, inits, n_in, n_out):
    graph = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n_in])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", n_out])],
        initializer=[numpy_helper.from_array(v.astype(np.float32), k) for k, v in inits.items()],
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])


def _ort(model, x):
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return sess.run(None, {"x": x.astype(np.float32)})[0]


rng = np.random.default_rng(0)
W1, b1 = rng.normal(size=(5, 3)), rng.normal(size=5)
W2, b2 = rng.normal(size=(2, 5)), rng.normal(size=2)

GRAPHS = {
    "gemm-transB": (
        [
            helper.make_node("Gemm", ["x", "W1", "b1"], ["a"], transB=1),
            helper.make_node("Relu", ["a"], ["h"]),
            helper.make_node("Gemm", ["h", "W2", "b2"], ["y"], transB=1),
        ],
        {"W1": W1, "b1": b1, "W2": W2, "b2": b2},
    ),
    "gemm-alpha-beta": (
        [
            helper.make_node("Gemm", ["x", "W1t", "b1"], ["a"], alpha=0.5, beta=2.0),
            helper.make_node("Relu", ["a"], ["h"]),
            helper.make_node("Identity", ["h"], ["h2"]),
            helper.make_node("Gemm", ["h2", "W2", "b2"], ["y"], transB=1),
        ],
        {"W1t": W1.T.copy(), "b1": b1, "W2": W2, "b2": b2},
    ),
    "matmul-add-flatten": (
        [
            helper.make_node("Flatten", ["x"], ["xf"]),
            helper.make_node("MatMul", ["xf", "W1t"], ["m"]),
            helper.make_node("Add", ["m", "b1"], ["a"]),
            helper.make_node("Relu", ["a"], ["h"]),
            helper.make_node("MatMul", ["h", "W2t"], ["m2"]),
            helper.make_node("Add", ["b2", "m2"], ["y"]),
        ],
        {"W1t": W1.T.copy(), "b1": b1, "W2t": W2.T.copy(), "b2": b2},
    ),
}


@pytest.mark.parametrize("name", sorted(GRAPHS))
def test_onnx_graphs_match_onnxruntime(name):
    nodes, inits = GRAPHS[name]
    model = _model(nodes, inits, 3, 2)
    onnx.checker.check_model(model)
    x = rng.random((40, 3))
    net = read_network(model)
    np.testing.assert_allclose(net.forward(x), _ort(model, x), atol=1e-4)
    assert net.hidden_sizes == [5]


@pytest.mark.parametrize(
    "nodes, op, where",
    [
        (
            [
                helper.make_node("Gemm", ["x", "W1", "b1"], ["a"], transB=1),
                helper.make_node("Sigmoid", ["a"], ["h"]),
                helper.make_node("Gemm", ["h", "W2", "b2"], ["y"], transB=1),
            ],
            "Sigmoid",
            "node 1",
        ),
        (
            [
                helper.make_node("Gemm", ["x", "W1", "b1"], ["a"], transB=1),
                helper.make_node("Tanh", ["a"], ["h"]),
                helper.make_node("Gemm", ["h", "W2", "b2"], ["y"], transB=1),
            ],
            "Tanh",
            "node 1",
        ),
        ([helper.make_node("Conv", ["x", "W1"], ["y"])], "Conv", "node 0"),
    ],
)
def test_unsupported_operators_named(nodes, op, where):
    model = _model(nodes, {"W1": W1, "b1": b1, "W2": W2, "b2": b2}, 3, 2)
    with pytest.raises(UnsupportedLayerError) as err:
        read_network(model)
    assert op in str(err.value) and where in str(err.value)


def test_residual_branch_rejected():
    sq = rng.normal(size=(3, 3))
    nodes = [
        helper.make_node("Gemm", ["x", "S", "c"], ["a"], transB=1),
        helper.make_node("Relu", ["a"], ["h"]),
        helper.make_node("Add", ["h", "x"], ["r"]),
        helper.make_node("Gemm", ["r", "W2"], ["y"], transB=1),
    ]
    model = _model(nodes, {"S": sq, "c": np.zeros(3), "W2": rng.normal(size=(2, 3))}, 3, 2)
    with pytest.raises(UnsupportedLayerError, match=r"Add at node 2.*(residual|branch)"):
        read_network(model)


def test_export_roundtrip(tmp_path):
    net = random_mlp([4, 6, 6, 3], seed=5)
    path = tmp_path / "net.onnx"
    model = to_onnx(net, path)
    x = rng.random((20, 4))
    back = read_network(path)
    np.testing.assert_allclose(back.forward(x), net.forward(x), atol=1e-5)
    np.testing.assert_allclose(_ort(model, x), net.forward(x), atol=1e-5)
