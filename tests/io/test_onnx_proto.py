"""nsmlib.io._onnx_proto (ONNX files read without importing onnx) against the onnx package."""

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from nsmlib import surrogates
from nsmlib.errors import InputError, UnsupportedLayerError
from nsmlib.io import _onnx_proto, read_network
from nsmlib.io.onnx_graph import read_onnx

rng = np.random.default_rng(3)


def _same_network(a, b):
    assert a.name == b.name and len(a.layers) == len(b.layers)
    for la, lb in zip(a.layers, b.layers, strict=True):
        assert la.activation == lb.activation
        assert np.array_equal(la.weight, lb.weight) and np.array_equal(la.bias, lb.bias)


def _model(nodes, inits, n_in=3, n_out=2):
    graph = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n_in])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", n_out])],
        initializer=inits,
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])


def test_messages_are_onnx_classes():
    assert _onnx_proto.proto_module() is not None
    assert _onnx_proto.proto_module().ModelProto is onnx.ModelProto


@pytest.mark.parametrize("name", surrogates.names())
def test_shipped_surrogates_load_as_onnx_load(name):
    path = surrogates.load(name).onnx_path
    assert _onnx_proto.load(path) == onnx.load(str(path))
    _same_network(read_network(path), read_onnx(onnx.load(str(path)), name=name))


@pytest.mark.parametrize(
    "dtype",
    [
        TensorProto.FLOAT, TensorProto.DOUBLE, TensorProto.FLOAT16, TensorProto.INT8,
        TensorProto.UINT8, TensorProto.INT16, TensorProto.UINT16, TensorProto.INT32,
        TensorProto.INT64, TensorProto.UINT32, TensorProto.UINT64, TensorProto.BOOL,
        TensorProto.BFLOAT16,
    ],
)  # fmt: skip
@pytest.mark.parametrize("raw", [True, False])
@pytest.mark.parametrize("shape", [(2, 3), (4,), (), (0, 2)])
def test_to_array_as_numpy_helper(dtype, raw, shape):
    np_dtype = helper.tensor_dtype_to_np_dtype(dtype)
    if np.issubdtype(np_dtype, np.integer):
        info = np.iinfo(np_dtype)
        v = rng.integers(info.min, info.max, size=shape, dtype=np_dtype, endpoint=True)
    elif np_dtype == np.bool_:
        v = rng.random(size=shape) > 0.5
    else:  # floats, bfloat16
        v = rng.normal(size=shape) * 10
    v = np.asarray(v).astype(np_dtype)
    vals = v.tobytes() if raw else v.ravel().tolist()
    tensor = helper.make_tensor("t", dtype, shape, vals, raw=raw)
    want, got = numpy_helper.to_array(tensor), _onnx_proto.to_array(tensor)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()


def test_attribute_value_as_helper():
    t = numpy_helper.from_array(np.arange(6, dtype=np.float32).reshape(2, 3), "t")
    node = helper.make_node(
        "Foo", ["a"], ["b"], f=0.1, i=-(2**40), s="text", floats=[0.5, -1e30], ints=[1, -2],
        strings=["x", "yz"], tensor=t, g=helper.make_graph([], "sub", [], []),
    )  # fmt: skip
    for a in node.attribute:
        assert _onnx_proto.attribute_value(a) == helper.get_attribute_value(a)


def test_storage_forms_read_alike(tmp_path):
    W1, b1 = rng.normal(size=(5, 3)), rng.normal(size=5)
    W2, b2 = rng.normal(size=(2, 5)), rng.normal(size=2)
    for raw, dtype in [(True, TensorProto.DOUBLE), (False, TensorProto.FLOAT)]:
        np_dtype = helper.tensor_dtype_to_np_dtype(dtype)

        def t(name, v, raw=raw, dtype=dtype, np_dtype=np_dtype):
            v = v.astype(np_dtype)
            vals = v.tobytes() if raw else v.ravel().tolist()
            return helper.make_tensor(name, dtype, v.shape, vals, raw=raw)

        nodes = [
            helper.make_node("Gemm", ["x", "W1", "b1"], ["a"], transB=1, alpha=0.75, beta=-1.5),
            helper.make_node("Relu", ["a"], ["h"]),
            helper.make_node("Constant", [], ["c"], value=t("cv", b2)),
            helper.make_node("MatMul", ["h", "W2t"], ["m"]),
            helper.make_node("Sub", ["m", "c"], ["y"]),
        ]
        model = _model(nodes, [t("W1", W1), t("b1", b1), t("W2t", W2.T.copy())])
        path = tmp_path / "m.onnx"
        onnx.save(model, str(path))
        assert _onnx_proto.load(path) == model
        _same_network(read_network(path), read_onnx(model, name="m"))


def test_external_data_goes_through_onnx(tmp_path):
    W = rng.normal(size=(4, 3)).astype(np.float32)
    model = _model([helper.make_node("Gemm", ["x", "W"], ["y"], transB=1)], [
        numpy_helper.from_array(W, "W")
    ], n_out=4)  # fmt: skip
    path = tmp_path / "ext.onnx"
    onnx.save(model, str(path), save_as_external_data=True, size_threshold=0, location="w.bin")
    assert _onnx_proto.load(path) == onnx.load(str(path))
    np.testing.assert_array_equal(read_network(path).layers[0].weight, W.astype(np.float64))


def test_errors_as_before(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\xff\xff\xff not a protobuf")
    with pytest.raises(InputError, match=r"not a readable ONNX file \(DecodeError\)"):
        read_network(bad)
    branch = helper.make_graph([], "b", [], [])
    nodes = [helper.make_node("If", ["x"], ["y"], then_branch=branch, else_branch=branch)]
    path = tmp_path / "if.onnx"
    onnx.save(_model(nodes, [], n_out=3), str(path))
    with pytest.raises(UnsupportedLayerError, match="If at node 0"):
        read_network(path)
