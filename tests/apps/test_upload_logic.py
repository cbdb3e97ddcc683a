"""Uploads of App 1 (:mod:`nsmlib.apps._upload`): safe readers, caps, clear refusals."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import torch

from nsmlib.apps._upload import PREFIX, parse_box, read_upload
from nsmlib.apps.inversion import InversionApp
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
