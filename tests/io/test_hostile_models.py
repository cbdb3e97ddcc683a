"""Hostile model files (issue 26): every one is refused by the readers with one clear
:mod:`nsmlib.errors` error naming the node or key, before any large array exists.

The corpus is built here: ONNX graphs from ``onnx.helper`` and hand-made ``TensorProto``
messages (short data, strings), ``.pt`` files of complex and sparse tensors, and the memory
bombs (a few hundred bytes that declare a huge tensor).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch
from onnx import TensorProto, helper, numpy_helper

from nsmlib.cli import main
from nsmlib.errors import DimensionError, InputError, NsmlibError
from nsmlib.io import limits, read_network
from nsmlib.io.limits import LimitError, ReadLimits
from nsmlib.io.torch_module import read_torch_module

ort = pytest.importorskip("onnxruntime")
rng = np.random.default_rng(26)


def _init(name: str, value) -> TensorProto:
    return numpy_helper.from_array(np.asarray(value, dtype=np.float32), name)


def _model(nodes, inits, in_dims, out="y", extra=()) -> onnx.ModelProto:
    """A graph on input ``x`` of shape ``[N, *in_dims]`` with output ``out``."""
    tensors = [t if isinstance(t, TensorProto) else _init(k, t) for k, t in inits.items()]
    graph = helper.make_graph(
        nodes,
        "hostile",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", *in_dims])],
        [helper.make_tensor_value_info(out, TensorProto.FLOAT, None)],
        initializer=[*tensors, *extra],
    )
    return helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])


def _gemm(w="W", b="b", out="y", inp="x", **attrs):
    return helper.make_node("Gemm", [inp, w, b], [out], name="fc", transB=1, **attrs)


W53, B5 = rng.normal(size=(5, 3)), rng.normal(size=5)


def _short_float_data():
    t = TensorProto(name="W", data_type=TensorProto.FLOAT, dims=[5, 3])
    t.float_data.extend([0.5] * 14)  # the shape asks for 15
    return _model([_gemm()], {"W": t, "b": B5}, [3])


def _string_weights():
    t = TensorProto(name="W", data_type=TensorProto.STRING, dims=[5, 3])
    t.string_data.extend([b"w"] * 15)
    return _model([_gemm()], {"W": t, "b": B5}, [3])


def _conv(in_dims, w_shape, **attrs):
    w = rng.normal(size=w_shape)
    node = helper.make_node("Conv", ["x", "W"], ["c"], name="conv", **attrs)
    flat = helper.make_node("Flatten", ["c"], ["y"], name="flat")
    return _model([node, flat], {"W": w}, in_dims)


def _pool(**attrs):
    node = helper.make_node("MaxPool", ["x"], ["c"], name="pool", **attrs)
    flat = helper.make_node("Flatten", ["c"], ["y"], name="flat")
    return _model([node, flat], {}, [1, 8])


def _scalar_op(op, value, in_dims):
    node = helper.make_node(op, ["x", "c"], ["y"], name="elementwise")
    return _model([node], {"c": np.asarray(value, dtype=np.float32)}, in_dims)


def _batchnorm(var):
    node = helper.make_node("BatchNormalization", ["x", "g", "be", "m", "v"], ["y"], name="bn")
    inits = {"g": np.ones(3), "be": np.zeros(3), "m": np.zeros(3), "v": np.asarray(var)}
    return _model([node], inits, [3])


def _constant_of_shape_bomb():
    shape = numpy_helper.from_array(np.array([1_000_000_000], dtype=np.int64), "s")
    cos = helper.make_node("ConstantOfShape", ["s"], ["c"], name="fill")
    add = helper.make_node("Add", ["x", "c"], ["y"], name="add")
    return _model([cos, add], {}, [4], extra=[shape])


def _range_bomb():
    vals = [numpy_helper.from_array(np.array(v, dtype=np.int64), k)
            for k, v in (("r0", 0), ("r1", 10**12), ("r2", 1))]  # fmt: skip
    rng_node = helper.make_node("Range", ["r0", "r1", "r2"], ["c"], name="range")
    add = helper.make_node("Add", ["x", "c"], ["y"], name="add")
    return _model([rng_node, add], {}, [4], extra=vals)


def _computed_matmul_operand():
    relu = helper.make_node("Relu", ["a"], ["h"], name="relu")
    mm = helper.make_node("MatMul", ["h", "h"], ["y"], name="square")
    return _model([_gemm(out="a"), relu, mm], {"W": W53, "b": B5}, [3])


def _transpose(perm):
    tr = helper.make_node("Transpose", ["x"], ["t"], name="swap", perm=perm)
    flat = helper.make_node("Flatten", ["t"], ["y"], name="flat")
    return _model([tr, flat], {}, [2, 3])


#: name -> (the model, words its error must hold)
ONNX_CORPUS = {
    "short-float-data": (_short_float_data, ["node 0", "Gemm", "'W'", "15", "14"]),
    "gemm-bias-4-for-5": (
        lambda: _model([_gemm()], {"W": W53, "b": B5[:4]}, [3]),
        ["node 0", "Gemm", "bias", "4", "5"],
    ),
    "gemm-weight-1d": (
        lambda: _model([_gemm()], {"W": W53[0], "b": B5}, [3]),
        ["node 0", "Gemm", "weight", "(3,)"],
    ),
    "gemm-without-weight": (
        lambda: _model([helper.make_node("Gemm", ["x"], ["y"], name="fc")], {}, [3]),
        ["node 0", "Gemm", "weight"],
    ),
    "gemm-weight-mismatch": (
        lambda: _model([_gemm()], {"W": rng.normal(size=(5, 4)), "b": B5}, [3]),
        ["node 0", "Gemm", "4", "3"],
    ),
    "string-weights": (_string_weights, ["node 0", "Gemm", "'W'", "string"]),
    "computed-matmul-operand": (_computed_matmul_operand, ["node 2", "MatMul"]),
    "bad-transpose-perm": (lambda: _transpose([0, 2, 2]), ["node 0", "Transpose", "perm"]),
    "short-transpose-perm": (lambda: _transpose([0, 1]), ["node 0", "Transpose", "perm"]),
    "conv-stride-0": (lambda: _conv([1, 8], (2, 1, 3), strides=[0]), ["node 0", "Conv", "stride"]),
    "pool-stride-0": (
        lambda: _pool(kernel_shape=[2], strides=[0]),
        ["node 0", "MaxPool", "stride"],
    ),
    "conv-negative-dilation": (
        lambda: _conv([1, 8], (2, 1, 3), dilations=[-1]),
        ["node 0", "Conv", "dilation"],
    ),
    "conv-negative-pads": (
        lambda: _conv([1, 8], (2, 1, 3), pads=[-1, -1]),
        ["node 0", "Conv", "pads"],
    ),
    "avgpool-window-in-padding": (
        lambda: _model(
            [
                helper.make_node(
                    "AveragePool", ["x"], ["c"], name="avg", kernel_shape=[2], pads=[3, 3]
                ),
                helper.make_node("Flatten", ["c"], ["y"]),
            ],
            {},
            [1, 8],
        ),  # fmt: skip
        ["node 0", "AveragePool", "padding"],
    ),
    "maxpool-window-in-padding": (
        lambda: _pool(kernel_shape=[2], pads=[3, 3]),
        ["node 0", "MaxPool", "padding"],
    ),
    "conv-group-0": (lambda: _conv([1, 8], (2, 1, 3), group=0), ["node 0", "Conv", "group"]),
    "bomb-add-60000": (lambda: _scalar_op("Add", [1.0], [60000]), ["node 0", "Add", "cap"]),
    "bomb-input-1e9": (lambda: _scalar_op("Add", [1.0], [10**9]), ["'x'", "cap"]),
    "bomb-conv-300x300": (lambda: _conv([1, 300, 300], (1, 1, 3, 3)), ["node 0", "Conv", "cap"]),
    "bomb-huge-pads": (
        lambda: _conv([1, 8], (1, 1, 3), pads=[10**9, 10**9]),
        ["node 0", "Conv", "cap"],
    ),
    "bomb-constant-of-shape": (
        _constant_of_shape_bomb,
        ["node 0", "ConstantOfShape", "cap"],
    ),
    "bomb-range": (_range_bomb, ["node 0", "Range", "cap"]),
    "weight-3e38": (
        lambda: _model([_gemm()], {"W": np.full((5, 3), 3e38), "b": B5}, [3]),
        ["node 0", "Gemm", "1e+30"],
    ),
    "batchnorm-negative-variance": (
        lambda: _batchnorm([1.0, -2.0, 1.0]),
        ["node 0", "BatchNormalization", "variance"],
    ),
    "div-by-zero": (lambda: _scalar_op("Div", [1.0, 0.0, 2.0], [3]), ["node 0", "Div", "zero"]),
    "nan-bias": (
        lambda: _model([_gemm()], {"W": W53, "b": np.full(5, np.nan)}, [3]),
        ["node 0", "Gemm", "NaN"],
    ),
}


def _pt(path: Path, state: dict) -> Path:
    torch.save(state, path)
    return path


PT_CORPUS = {
    "complex-weight": (
        {"0.weight": torch.randn(4, 3, dtype=torch.complex64), "0.bias": torch.zeros(4)},
        ["0.weight", "complex"],
    ),
    "sparse-weight": (
        {"0.weight": torch.eye(3).to_sparse(), "0.bias": torch.zeros(3)},
        ["0.weight", "sparse"],
    ),
    "bias-mismatch": (
        {"0.weight": torch.randn(4, 3), "0.bias": torch.zeros(5)},
        ["0.bias", "5", "4"],
    ),
    "infinite-weight": (
        {"0.weight": torch.full((4, 3), float("inf")), "0.bias": torch.zeros(4)},
        ["0.weight", "infinite"],
    ),
    "huge-weight": (
        {"0.weight": torch.full((4, 3), 3e38), "0.bias": torch.zeros(4)},
        ["0.weight", "1e+30"],
    ),
    "string-value": ({"0.weight": "not a tensor"}, ["0.weight"]),
}


def _write(kind: str, name: str, tmp_path: Path) -> tuple[Path, list[str]]:
    if kind == "onnx":
        make, words = ONNX_CORPUS[name]
        path = tmp_path / f"{name}.onnx"
        path.write_bytes(make().SerializeToString())
        return path, words
    state, words = PT_CORPUS[name]
    return _pt(tmp_path / f"{name}.pt", state), words


CASES = [("onnx", n) for n in ONNX_CORPUS] + [("pt", n) for n in PT_CORPUS]


@pytest.mark.parametrize(("kind", "name"), CASES, ids=[n for _, n in CASES])
def test_the_cli_refuses_a_hostile_model_in_one_line(kind, name, tmp_path, capfd):
    path, words = _write(kind, name, tmp_path)
    code = main(["invert", str(path), "--target", "0", "--json"])
    out, err = capfd.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "RuntimeWarning" not in err and "internal error" not in err, err
    for word in words:
        assert word in lines[0], (word, lines[0])
    objects = [json.loads(line) for line in out.strip().splitlines()]
    assert len(objects) == 1 and objects[0]["status"] == "error", out
    assert objects[0]["message"] in lines[0]


@pytest.mark.parametrize(("kind", "name"), CASES, ids=[n for _, n in CASES])
def test_read_network_raises_an_nsmlib_error(kind, name, tmp_path, recwarn):
    path, _ = _write(kind, name, tmp_path)
    with pytest.raises(NsmlibError):
        read_network(path)
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


BOMBS = ["bomb-add-60000", "bomb-input-1e9", "bomb-conv-300x300", "bomb-huge-pads",
         "bomb-constant-of-shape", "bomb-range"]  # fmt: skip


#: the peak resident set of this process in MiB: VmHWM (the high-water mark of this process's
#: own memory; ru_maxrss would also carry the parent's peak across fork and exec), else
#: ru_maxrss
PEAK_MIB = """
def peak_mib():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
"""


def _run_measured(body: str) -> dict:
    """``body`` in a fresh interpreter; its last line printed is a JSON object."""
    code = PEAK_MIB + textwrap.dedent(body)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "RuntimeWarning" not in run.stderr, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_the_bombs_are_refused_with_flat_memory(tmp_path):
    """Each bomb in a fresh process: a clean refusal and a peak resident set far below 1.5 GB
    (the interpreter with numpy and protobuf is about 40 MB; the dense matrices these files ask
    for would be 27 GiB to 7 EiB)."""
    paths = [str(_write("onnx", name, tmp_path)[0]) for name in BOMBS]
    report = _run_measured(
        f"""
        import json
        from nsmlib.errors import NsmlibError
        from nsmlib.io import read_network
        out = []
        for path in {paths!r}:
            try:
                read_network(path)
                out.append("read")
            except NsmlibError as exc:
                out.append(type(exc).__name__)
        print(json.dumps({{"errors": out, "peak_mib": peak_mib()}}))
        """
    )
    assert report["errors"] == ["LimitError"] * len(BOMBS), report
    assert report["peak_mib"] < 300, report


def test_a_cap_can_be_tightened_and_loosened():
    model = _scalar_op("Add", [1.0], [300])
    assert read_network(model).layers[0].weight.shape == (300, 300)
    with pytest.raises(NsmlibError, match="cap"):
        read_network(model, limits=ReadLimits(matrix_entries=300 * 299))
    net = read_network(model, limits=ReadLimits(matrix_entries=300 * 300))
    assert net.input_size == 300


@pytest.mark.parametrize("op", ["Add", "Sub", "Mul", "Div"])
def test_an_elementwise_constant_on_a_wide_input_is_a_diagonal(op):
    """``Gemm(op(x, c))`` on 5,000 inputs: the constant becomes a scaling (or bias) folded into
    the Gemm, the same forward pass as onnxruntime, and no 5,000 x 5,000 matrix: a cap of
    100,000 entries per matrix lets it through."""
    n = 5000
    c = rng.uniform(0.5, 2.0, size=n).astype(np.float32)
    w = rng.normal(size=(4, n)).astype(np.float32)
    nodes = [
        helper.make_node(op, ["x", "c"], ["s"], name="scale"),
        helper.make_node("Gemm", ["s", "W", "b"], ["y"], name="fc", transB=1),
    ]
    model = _model(nodes, {"c": c, "W": w, "b": np.zeros(4)}, [n])
    net = read_network(model, limits=ReadLimits(matrix_entries=100_000))
    assert [layer.weight.shape for layer in net.layers] == [(4, n)]
    x = rng.uniform(-1, 1, size=(7, n))
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    ref = sess.run(None, {"x": x.astype(np.float32)})[0]
    np.testing.assert_allclose(net.forward(x.astype(np.float32)), ref, rtol=1e-4, atol=1e-3)


def test_an_elementwise_constant_after_a_layer_stays_exact():
    """A Mul, Add and Div after a Gemm compose into it exactly as the dense maps did."""
    nodes = [
        helper.make_node("Gemm", ["x", "W", "b"], ["a"], name="fc", transB=1),
        helper.make_node("Mul", ["a", "m"], ["s"], name="mul"),
        helper.make_node("Add", ["d", "s"], ["t"], name="add"),
        helper.make_node("Div", ["t", "q"], ["y"], name="div"),
    ]
    inits = {"W": W53, "b": B5, "m": rng.normal(size=5), "d": rng.normal(size=5),
             "q": rng.uniform(1, 2, size=5)}  # fmt: skip
    model = _model(nodes, inits, [3])
    net = read_network(model)
    f = {k: np.asarray(v, dtype=np.float32).astype(np.float64) for k, v in inits.items()}
    w = (f["W"] * f["m"][:, None]) * (1.0 / f["q"])[:, None]
    b = ((f["b"] * f["m"]) + f["d"]) * (1.0 / f["q"])
    assert np.array_equal(net.layers[0].weight, w) and np.array_equal(net.layers[0].bias, b)


def test_the_caps_are_module_constants_and_environment_settings(monkeypatch):
    model = _scalar_op("Mul", [2.0], [300])
    monkeypatch.setattr(limits, "MAX_MATRIX_ENTRIES", 1000)
    with pytest.raises(LimitError, match=r"MAX_MATRIX_ENTRIES") as info:
        read_network(model)
    assert info.value.count == 300 * 300 and info.value.cap == 1000
    monkeypatch.setenv("NSM_READ_MATRIX_ENTRIES", "90000")
    assert read_network(model).layers[0].weight.shape == (300, 300)
    monkeypatch.setenv("NSM_READ_TOTAL_ENTRIES", "1000")
    with pytest.raises(LimitError, match="NSM_READ_TOTAL_ENTRIES"):
        read_network(model)


def test_the_default_caps_bound_peak_memory():
    """The documented budget: the network and three matrices at the caps, in float64."""
    peak = 8 * (limits.MAX_TOTAL_ENTRIES + 3 * limits.MAX_MATRIX_ENTRIES)
    assert peak < 1.0e9 and limits.MAX_ABS_WEIGHT**2 * 1e6 < np.finfo(np.float64).max


def test_torch_modules_are_checked_too():
    conv = torch.nn.Sequential(torch.nn.Conv2d(1, 4, 3), torch.nn.Flatten())
    with pytest.raises(LimitError, match=r"Conv2d at position 0 .*cap"):
        read_torch_module(conv, input_shape=(1, 300, 300))
    bn = torch.nn.Sequential(torch.nn.Linear(3, 3), torch.nn.BatchNorm1d(3)).eval()
    bn[1].running_var.copy_(torch.tensor([1.0, -1.0, 1.0]))
    with pytest.raises(InputError, match=r"BatchNorm1d at position 1 .*variance"):
        read_torch_module(bn)
    lin = torch.nn.Sequential(torch.nn.Linear(3, 2))
    with torch.no_grad():
        lin[0].weight[0, 0] = float("nan")
    with pytest.raises(InputError, match=r"Linear at position 0 .*weight holds NaN"):
        read_torch_module(lin)


def test_a_bad_state_dict_chain_is_named_by_key():
    state = {"0.weight": torch.randn(4, 3), "1.weight": torch.randn(2, 5)}
    with pytest.raises(DimensionError, match=r"'1.weight' takes 5 inputs .* gives 4"):
        read_network(state)


def test_a_reshape_that_loses_values_is_named():
    nodes = [
        helper.make_node("Squeeze", ["x", "ax"], ["s"], name="squeeze"),
        helper.make_node("Gemm", ["s", "W", "b"], ["y"], name="fc", transB=1),
    ]
    ax = numpy_helper.from_array(np.array([1], dtype=np.int64), "ax")
    model = _model(nodes, {"W": W53, "b": B5}, [3], extra=[ax])
    with pytest.raises(InputError, match=r"Squeeze at node 0 \(squeeze\).*longer than 1"):
        read_network(model)


def test_transpose_and_batchnorm_read_as_sparse_maps_match_onnxruntime():
    """A Transpose and a BatchNormalization first: permutation and scaling, exact, and the
    same forward pass as onnxruntime."""
    nodes = [
        helper.make_node("BatchNormalization", ["x", "g", "be", "m", "v"], ["n"], name="bn"),
        helper.make_node("Transpose", ["n"], ["t"], name="swap", perm=[0, 2, 1]),
        helper.make_node("Flatten", ["t"], ["f"], name="flat"),
        helper.make_node("Gemm", ["f", "W", "b"], ["y"], name="fc", transB=1),
    ]
    inits = {"g": rng.uniform(0.5, 2, 2), "be": rng.normal(size=2), "m": rng.normal(size=2),
             "v": rng.uniform(0.5, 2, 2), "W": rng.normal(size=(4, 6)),
             "b": rng.normal(size=4)}  # fmt: skip
    model = _model(nodes, inits, [2, 3])
    net = read_network(model)
    assert net.input_size == 6 and [layer.weight.shape for layer in net.layers] == [(4, 6)]
    x = rng.uniform(-1, 1, size=(9, 6))
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    ref = sess.run(None, {"x": x.reshape(9, 2, 3).astype(np.float32)})[0]
    np.testing.assert_allclose(net.forward(x), ref, rtol=1e-4, atol=1e-4)
