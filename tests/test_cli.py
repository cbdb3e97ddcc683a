"""The ``nsmlib`` command line, run as a real subprocess."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch
from onnx import TensorProto, helper, numpy_helper, save

from nsmlib.io.export import to_onnx, to_state_dict
from nsmlib.network import random_mlp

KEYS = {
    "status",
    "x",
    "prediction",
    "objective",
    "bound",
    "gap",
    "seconds",
    "binaries",
    "unstable",
    "trace",
    "forward_error",
}


def run(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "nsmlib", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def model_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    net = random_mlp([3, 10, 10, 4], seed=2)
    to_onnx(net, d / "net.onnx")
    torch.save(to_state_dict(net), d / "net.pt")
    t = net.forward([0.2, 0.5, 0.9]) + 0.05
    np.save(d / "t.npy", t)
    (d / "t.json").write_text(json.dumps(t.tolist()))
    (d / "t.csv").write_text(",".join(map(str, t)))
    return d, net, t


@pytest.mark.parametrize(
    "model, target", [("net.onnx", "t.npy"), ("net.pt", "t.json"), ("net.pt", "t.csv")]
)
def test_invert_json(model_files, model, target):
    d, net, t = model_files
    p = run(
        "invert", d / model, "--target", d / target, "--time-limit", 30, "--threads", 1, "--json"
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)  # exactly one JSON object
    assert KEYS <= set(out)
    assert out["status"] == "optimal" and out["gap"] == 0.0
    x = np.array(out["x"])
    np.testing.assert_allclose(out["prediction"], net.forward(x), atol=1e-6)
    assert abs(out["objective"] - np.abs(net.forward(x) - t).sum()) < 1e-6
    assert 0.0 <= out["forward_error"] < 1e-6  # the method's own outputs match F(x)
    assert all({"seconds", "incumbent", "bound"} <= set(e) for e in out["trace"])
    assert len(out["unstable"]) == 2


def test_inline_target_and_box(model_files):
    d, net, t = model_files
    p = run(
        "invert",
        d / "net.onnx",
        "--target",
        ",".join(map(str, t)),
        "--lower",
        "0,0,0.5",
        "--upper",
        "1",
        "--bounds",
        "ibp",
        "--json",
        "--time-limit",
        30,
    )
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["x"][2] >= 0.5 - 1e-9


def _sigmoid_onnx(path):
    nodes = [
        helper.make_node("Gemm", ["x", "W", "b"], ["a"], transB=1),
        helper.make_node("Sigmoid", ["a"], ["y"]),
    ]
    g = helper.make_graph(
        nodes,
        "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 2])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", 2])],
        initializer=[
            numpy_helper.from_array(np.eye(2, dtype=np.float32), "W"),
            numpy_helper.from_array(np.zeros(2, dtype=np.float32), "b"),
        ],
    )
    save(helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)]), str(path))


@pytest.mark.parametrize(
    "case, expect",
    [
        ("short-target", "target has 2 entries but"),
        ("nan-target", "NaN"),
        ("lower-above-upper", "above upper bound"),
        ("missing-model", "not found"),
        ("sigmoid", "unsupported layer Sigmoid at node 1"),
        ("bad-number", "neither a .npy/.csv/.json file"),
        ("bad-limit", "--time-limit must be a positive"),
        ("html-no-folder", "cannot write the report"),
        ("html-a-folder", "it is a folder"),
        ("html-before-solve", "cannot write the report"),  # checked before the model is read
    ],
)
def test_bad_input_one_line_no_traceback(model_files, tmp_path, case, expect):
    d, net, t = model_files
    good = ",".join(map(str, t))
    args = {
        "short-target": ("invert", d / "net.onnx", "--target", "1,2"),
        "nan-target": ("invert", d / "net.onnx", "--target", "1,nan,2,3"),
        "lower-above-upper": (
            "invert",
            d / "net.onnx",
            "--target",
            good,
            "--lower",
            "0.8",
            "--upper",
            "0.2",
        ),
        "missing-model": ("invert", tmp_path / "nope.onnx", "--target", good),
        "sigmoid": ("invert", tmp_path / "sig.onnx", "--target", "0,0"),
        "bad-number": ("invert", d / "net.onnx", "--target", "one,two"),
        "bad-limit": ("invert", d / "net.onnx", "--target", good, "--time-limit", "-1"),
        "html-no-folder": ("invert", d / "net.onnx", "--target", good, "--html", tmp_path / "no/r"),
        "html-a-folder": ("invert", d / "net.onnx", "--target", good, "--html", tmp_path),
        "html-before-solve": (
            "invert", tmp_path / "nope.onnx", "--target", good, "--html", tmp_path / "no/r.html"
        ),
    }[case]  # fmt: skip
    if case == "sigmoid":
        _sigmoid_onnx(tmp_path / "sig.onnx")
    p = run(*args, "--json")
    assert p.returncode != 0
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], p.stderr
    assert json.loads(p.stdout)["status"] == "error"


def test_surrogates_listing():
    p = run("surrogates", "--json")
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    assert rows and all(
        {"name", "domain", "inputs", "outputs", "hidden", "onnx", "val_rmse"} <= set(r)
        for r in rows
    )


@pytest.mark.slow
def test_select_grid_sum_and_several_targets(model_files, tmp_path):
    d, net, t = model_files
    T = np.vstack([t, net.forward([0.9, 0.1, 0.4])])
    np.save(tmp_path / "T.npy", T)
    p = run(
        "invert",
        d / "net.onnx",
        "--target",
        tmp_path / "T.npy",
        "--select",
        2,
        "--json",
        "--time-limit",
        60,
        "--threads",
        1,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["status"] == "optimal" and len(out["selected"]) <= 2
    assert np.array(out["x"]).shape == (2, 3)
    p = run("invert", d / "net.onnx", "--target", ",".join(map(str, t)), "--grid", "4", "--json")
    out = json.loads(p.stdout)
    assert out["method"] == "enumeration" and out["gap"] == 0.0
    assert np.allclose(np.array(out["x"]) * 4, np.round(np.array(out["x"]) * 4))
    p = run(
        "invert",
        d / "net.onnx",
        "--target",
        ",".join(map(str, t)),
        "--sum",
        1.2,
        "--json",
        "--time-limit",
        60,
    )
    assert abs(sum(json.loads(p.stdout)["x"]) - 1.2) < 1e-6


def test_infeasible_sum_is_reported(model_files):
    d, net, t = model_files
    p = run("invert", d / "net.onnx", "--target", ",".join(map(str, t)), "--sum", 7, "--json")
    assert p.returncode == 1
    out = json.loads(p.stdout)
    assert out["status"] == "infeasible" and "sum 7 is out of reach" in out["message"]
    assert "Traceback" not in p.stderr and "out of reach" in p.stderr


@pytest.mark.slow
def test_invert_hybrid_traces_adjoint_incumbents():
    from nsmlib.surrogates import load

    s = load("demo-peaks-4")
    t = s.network.forward((s.lower + np.array([0.3, 0.6, 0.2, 0.8]) * (s.upper - s.lower))[None])
    target = ",".join(map(str, t[0]))
    p = run(
        "invert",
        "demo-peaks-4",
        "--target",
        target,
        "--bounds",
        "ibp",
        "--hybrid",
        "--start",
        "none",
        "--threads",
        "1",
        "--time-limit",
        "30",
        "--json",
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["status"] == "optimal"
    assert out["trace"] and all(
        {"seconds", "incumbent", "bound", "source"} <= set(e) for e in out["trace"]
    )
    assert "adjoint" in {e["source"] for e in out["trace"]}


@pytest.mark.parametrize("solver", ["milp", "bab"])
def test_invert_solver_flag_picks_the_solver(model_files, solver):
    d, net, t = model_files
    p = run("invert", d / "net.onnx", "--target", d / "t.npy", "--solver", solver, "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["method"] == solver and out["status"] == "optimal"
    assert abs(out["objective"] - np.abs(net.forward(np.array(out["x"])) - t).sum()) < 1e-6


@pytest.mark.parametrize("model, as_json", [("demo-peaks-2", True), ("net.onnx", False)])
def test_invert_html_report(model_files, tmp_path, model, as_json):
    d, net, t = model_files
    if model == "demo-peaks-2":
        from nsmlib.surrogates import load

        s = load(model)
        target, names = s.network.forward([0.25, 0.6]), s.input_names
    else:
        model, target, names = d / model, t, ["x0", "x1", "x2"]
    path = tmp_path / "report.html"
    flags = ["--json"] if as_json else []
    p = run(
        "invert", model, "--target", ",".join(map(str, target)), "--threads", 1,
        "--time-limit", 30, "--html", path, *flags,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    page = path.read_text(encoding="utf-8")
    assert page.count("* plotly.js v") == 1 and "Certificate" in page
    assert all(f"<td>{n}</td>" in page for n in names)
    if as_json:
        out = json.loads(p.stdout)  # still exactly one object, with the report's path
        assert out["report"] == str(path) and KEYS <= set(out)
    else:
        assert p.stdout.splitlines()[0].startswith("optimal:") and "report" not in p.stdout
