"""Lean imports: ``import nsmlib`` and the command line load no heavy package they do not use.

Each check runs in a fresh interpreter, since this test process has imported everything.
"""

import json
import subprocess
import sys
from functools import cache

import pytest

HEAVY = [
    "torch", "pyomo", "distributed", "dask", "onnx", "onnxruntime", "plotly", "ipywidgets", "scipy",
]  # fmt: skip


def _run(code: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


@cache
def _modules_after(statement: str) -> frozenset[str]:
    code = f"import json, sys\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    return frozenset(json.loads(_run(code).splitlines()[-1]))


@pytest.mark.parametrize("heavy", HEAVY)
@pytest.mark.parametrize("statement", ["import nsmlib", "import nsmlib.cli"])
def test_import_leaves_heavy_packages_out(statement, heavy):
    assert heavy not in _modules_after(statement)


def test_lazy_public_names():
    import nsmlib
    from nsmlib import invert_many
    from nsmlib.scaleout.batch import invert_many as batch_invert_many

    assert invert_many is batch_invert_many
    assert "invert_many" in dir(nsmlib) and "invert_many" in nsmlib.__all__
    with pytest.raises(AttributeError):
        nsmlib.no_such_name  # noqa: B018


def test_reading_an_onnx_file_does_not_import_onnx():
    """The ONNX reader parses with onnx's own messages but without the onnx package; the
    network and the messages are the ones onnx gives once it is imported."""
    code = """
import sys
import numpy as np
from nsmlib import read_network, surrogates
from nsmlib.io import _onnx_proto
path = surrogates.load("demo-peaks-2").onnx_path
net = read_network(path)
model = _onnx_proto.load(path)
assert "onnx" not in sys.modules, "onnx was imported"
import onnx
from nsmlib.io.onnx_graph import read_onnx
assert type(model) is onnx.ModelProto and model == onnx.load(str(path))
ref = read_onnx(onnx.load(str(path)), name=net.name)
for a, b in zip(net.layers, ref.layers, strict=True):
    assert np.array_equal(a.weight, b.weight) and np.array_equal(a.bias, b.bias)
print("ok")
"""
    assert _run(code).strip().endswith("ok")


@pytest.mark.parametrize("model, outputs", [("toy.onnx", 5), ("demo-peaks-2", 16)])
def test_a_small_inversion_runs_without_torch(model, outputs, tmp_path):
    """The cold path of a small ``nsmlib invert`` (a user's .onnx file, a shipped surrogate's
    name): reading, the gradient start, CROWN and the branch-and-bound, all without torch."""
    path = model
    if model.endswith(".onnx"):
        from nsmlib.io.export import to_onnx
        from nsmlib.network import random_mlp

        path = str(tmp_path / model)
        to_onnx(random_mlp([3, 20, 20, 5], seed=0), path)
    code = f"""
import sys
from nsmlib.cli import main
target = ",".join(["0.4"] * {outputs})
code = main(["invert", {path!r}, "--target", target, "--json", "--time-limit", "20"])
heavy = sorted(m for m in {HEAVY!r} if m in sys.modules)
assert not heavy, heavy
print("exit", code)
"""
    out = _run(code)
    assert '"status": "optimal"' in out or '"status": "time_limit"' in out, out
    assert out.strip().endswith("exit 0"), out
