"""Uploads of App 1 (:mod:`nsmlib.apps.upload`): safe readers, caps, clear refusals."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import torch

from nsmlib.apps.inversion import InversionApp
from nsmlib.apps.upload import PREFIX, parse_box, read_upload
from nsmlib.io.export import to_onnx, to_state_dict
from nsmlib.network import random_mlp

NET = random_mlp([3, 16, 16, 5], seed=1, name="tiny")


def _onnx_bytes(net=NET) -> bytes:
    return to_onnx(net).SerializeToString()


def _pt_bytes(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


class _Payload:
    """Pickles to a call that would create ``path``: a state dict must never run it."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.touch, (self.path,))


@pytest.mark.parametrize("kind", ["onnx", "pt"])
def test_an_upload_reads_the_same_network(kind):
    content = _onnx_bytes() if kind == "onnx" else _pt_bytes(to_state_dict(NET))
    s = read_upload(f"my model.{kind}", content, (-1.0, 2.0))
    assert s.name == PREFIX + "my_model"
    xs = np.random.default_rng(0).uniform(-1, 2, size=(50, 3))
    assert np.allclose(s.network.forward(xs), NET.forward(xs), atol=1e-5)
    assert np.all(s.lower == -1.0) and np.all(s.upper == 2.0)
    assert s.input_names == ["x0", "x1", "x2"] and s.output_axis.size == 5
    assert s.design_constraints() == {}


def test_a_pickled_payload_never_runs(tmp_path):
    marker = tmp_path / "ran"
    content = _pt_bytes({"layers.0.weight": _Payload(marker)})
    with pytest.raises(Exception, match="not a readable torch state dict"):
        read_upload("evil.pt", content)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("name", "content", "words"),
    [
        ("model.txt", b"1,2", "upload an .onnx"),
        ("model.onnx", b"", "is empty"),
        ("model.onnx", b"\xff\xfe garbage \x00" * 20, "ONNX"),
        ("model.pt", b"not a zip file", "not a readable torch state dict"),
        ("model.pt", _pt_bytes([1, 2, 3]), "not a state dict"),
    ],
)
def test_malformed_uploads_are_refused_by_name(name, content, words):
    with pytest.raises(Exception, match=words) as info:
        read_upload(name, content)
    assert type(info.value).__name__ == "InputError"
    assert name in str(info.value) or "model" in str(info.value)


def test_the_caps_hold(monkeypatch):
    big = random_mlp([3, 400, 400, 5], seed=2)
    monkeypatch.setenv("NSM_UPLOAD_PARAMETERS", "100000")
    with pytest.raises(Exception, match="parameters; the cap is 100,000"):
        read_upload("big.onnx", _onnx_bytes(big))
    monkeypatch.setenv("NSM_UPLOAD_MB", "0.01")
    with pytest.raises(Exception, match="MB; the cap is 0.01 MB"):
        read_upload("big.onnx", _onnx_bytes(big))


def test_external_data_is_refused(tmp_path):
    import onnx

    model = to_onnx(NET)
    path = tmp_path / "ext.onnx"
    onnx.save_model(model, str(path), save_as_external_data=True, size_threshold=0,
                    all_tensors_to_one_file=True, location="weights.bin")  # fmt: skip
    with pytest.raises(Exception, match="external files"):
        read_upload("ext.onnx", path.read_bytes())


BOXES = [("0, 1", True), ("-2 3", True), ("1, 0", False), ("a, b", False), ("0", False),
         ("0, inf", False)]  # fmt: skip


@pytest.mark.parametrize(("text", "ok"), BOXES)
def test_parse_box(text, ok):
    if ok:
        lo, hi = parse_box(text)
        assert lo < hi
    else:
        with pytest.raises(Exception, match="box"):
            parse_box(text)


def test_app_solves_an_uploaded_model_and_says_why_it_refuses_one():
    app = InversionApp(threads=1, time_limit=20)
    s = app.load_model("tiny.onnx", _onnx_bytes())
    assert s is not None and app.surrogate_name == PREFIX + "tiny"
    assert PREFIX + "tiny" in app.surrogate_picker.options
    assert "data-ok='1'" in app.upload.message.value
    assert len(app.sliders) == NET.output_size
    app.set_preset("reachable", seed=4)
    res = app.solve(blocking=True)
    assert res.status == "optimal" and res.objective == pytest.approx(0.0, abs=1e-6)
    assert np.allclose(res.prediction, NET.forward(res.x), atol=1e-5)
    assert np.all((res.x >= 0) & (res.x <= 1))
    # a refused file leaves the selection alone and says why
    assert app.load_model("broken.onnx", b"\x00\x01") is None
    assert "data-ok='0'" in app.upload.message.value and "broken.onnx" in app.upload.message.value
    assert app.surrogate_name == PREFIX + "tiny"
    # the shipped ones are still there
    app.select_surrogate("demo-peaks-2")
    assert app.surrogate_name == "demo-peaks-2"


def _add_bomb(n: int) -> bytes:
    """A graph input of ``n`` values and an Add of one constant: some 120 bytes whose dense
    affine map would be ``n x n``."""
    from onnx import TensorProto, helper, numpy_helper

    graph = helper.make_graph(
        [helper.make_node("Add", ["x", "c"], ["y"], name="add")],
        "bomb",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", n])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, None)],
        initializer=[numpy_helper.from_array(np.ones(1, dtype=np.float32), "c")],
    )
    return helper.make_model(graph).SerializeToString()


def test_a_memory_bomb_upload_is_refused_before_it_is_built():
    """The parameter cap is the readers' pre-check: the 12,000 x 12,000 map of a 120-byte file
    is refused by its declared shape, with its node named."""
    content = _add_bomb(12000)
    assert len(content) < 200
    with pytest.raises(Exception, match=r"parameters; the cap is 2,000,000") as info:
        read_upload("bomb.onnx", content)
    msg = str(info.value)
    assert type(info.value).__name__ == "InputError"
    assert "'bomb.onnx'" in msg and "node 0 (add, Add)" in msg and "144,000,000" in msg


def test_a_memory_bomb_upload_keeps_memory_flat():
    """In a fresh process: reading the bomb raises the resident high-water mark by a few MB
    (the dense map alone would be 1.1 GB)."""
    import json
    import subprocess
    import sys

    code = f"""
import json
from nsmlib.apps.upload import read_upload

def hwm():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmHWM:"))

content = {_add_bomb(12000)!r}
try:
    read_upload("tiny.onnx", {_onnx_bytes()!r})  # the readers' own imports, once
except Exception:
    pass
before = hwm()
try:
    read_upload("bomb.onnx", content)
    result = "read"
except Exception as exc:
    result = type(exc).__name__
print(json.dumps({{"result": result, "before": before, "after": hwm()}}))
"""
    if not Path("/proc/self/status").exists():
        pytest.skip("needs /proc/self/status (Linux)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert report["result"] == "InputError", report
    assert report["after"] - report["before"] < 50, report


def test_an_elementwise_constant_before_a_layer_fits_the_upload_cap(monkeypatch):
    """A scaling on 1,000 inputs before a Gemm is read as a scaling, not a 1,000 x 1,000
    matrix: it passes a cap of 10,000 parameters."""
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(3)
    inits = {"c": rng.uniform(1, 2, 1000), "W": rng.normal(size=(5, 1000)), "b": np.zeros(5)}
    graph = helper.make_graph(
        [
            helper.make_node("Mul", ["x", "c"], ["s"], name="scale"),
            helper.make_node("Gemm", ["s", "W", "b"], ["y"], name="fc", transB=1),
        ],
        "scaled",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 1000])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, None)],
        initializer=[numpy_helper.from_array(v.astype(np.float32), k) for k, v in inits.items()],
    )
    monkeypatch.setenv("NSM_UPLOAD_PARAMETERS", "10000")
    s = read_upload("scaled.onnx", helper.make_model(graph).SerializeToString())
    assert [layer.weight.shape for layer in s.network.layers] == [(5, 1000)]
