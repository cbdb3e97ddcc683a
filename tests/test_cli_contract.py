"""The command line's failure contract, for every option: bad input exits with status 2, one
line on stderr and, with ``--json``, exactly one ``{"status": "error"}`` object on stdout.

A seeded table of bad values per option (and seeded combinations of them) runs through
:func:`nsmlib.cli.main` in this process; a few rows run as real subprocesses too.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from onnx import TensorProto, helper, numpy_helper, save

from nsmlib.cli import main
from nsmlib.io.export import to_onnx
from nsmlib.network import random_mlp

BAD = {
    "--time-limit": ["nan", "inf", "-inf", "0", "-1", "abc", ""],
    "--threads": ["0", "-1", "1.5", "abc"],
    "--mip-gap": ["-1", "nan", "1", "2", "abc"],
    "--select": ["0", "5", "-1", "abc"],
    "--grid": ["1e12", "0", "-2", "0.5", "nan", "1,2,3", "abc"],
    "--lower": ["nan", "abc", "1,2,3,4,5"],
    "--upper": ["-inf", "abc"],
    "--target": ["1,2", "1,nan,2", "abc", ""],
    "--sum": ["nan", "inf", "abc"],
    "--seed": ["abc", "1.5"],
    "--solver": ["gurobi"],
    "--method": ["simplex"],
    "--bounds": ["exact"],
    "--start": ["random"],
}
BAD_BOUNDS = {
    "--t-max": ["-1", "0", "nan", "inf"],
    "--jobs": ["0", "-1", "abc"],
    "--method": ["crown-ish"],
    "--select": ["0", "9"],
    "--grid": ["1e12", "abc"],
}
BAD_ROBUSTNESS = {
    "--eps": ["0", "-0.1", "nan", "inf", "abc"],
    "--time-limit": ["-1", "nan", "0"],
    "--threads": ["0", "-3"],
    "--design": ["0.1", "nan,0.2", "abc"],
    "--target": ["1", "abc"],
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("contract")
    net = random_mlp([2, 6, 6, 3], seed=3)
    to_onnx(net, d / "net.onnx")
    t = net.forward([0.3, 0.6])
    return d, net, ",".join(f"{v:.6f}" for v in t)


def _base(files, command: str) -> dict[str, str]:
    d, net, target = files
    if command == "invert":
        return {"--target": target, "--time-limit": "5", "--threads": "1"}
    if command == "bounds":
        return {"--method": "lp"}
    return {"--design": "0.3,0.6", "--target": target, "--eps": "0.05", "--time-limit": "5"}


def _argv(files, command, options: dict[str, str]) -> list[str]:
    d = files[0]
    out = [command, str(d / "net.onnx")]
    for k, v in options.items():
        out += [f"{k}={v}"] if v.startswith("-") or v == "" else [k, v]
    return [*out, "--json"]


def _assert_contract(capsys, argv, code=2):
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == code, (argv, rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nsmlib: error:"), (argv, err)
    assert "Traceback" not in err
    obj = json.loads(out)  # exactly one JSON object, nothing else
    assert obj["status"] == "error" and obj["message"], (argv, out)


def _cases():
    rows = []
    for command, table in (("invert", BAD), ("bounds", BAD_BOUNDS), ("robustness", BAD_ROBUSTNESS)):
        for option, values in table.items():
            for value in values:
                rows.append((command, {option: value}))
    rng = np.random.default_rng(2026)  # seeded pairs of bad values, a bounded count
    options = list(BAD)
    for _ in range(12):
        a, b = rng.choice(len(options), size=2, replace=False)
        va = BAD[options[a]][rng.integers(len(BAD[options[a]]))]
        vb = BAD[options[b]][rng.integers(len(BAD[options[b]]))]
        rows.append(("invert", {options[a]: va, options[b]: vb}))
    return rows


CASES = _cases()


@pytest.mark.parametrize(
    "command, bad",
    CASES,
    ids=[f"{c}-{'-'.join(f'{k}={v}' for k, v in b.items())}" for c, b in CASES],
)
def test_every_bad_value_gets_the_clean_answer(files, capsys, command, bad):
    options = {**_base(files, command), **bad}
    _assert_contract(capsys, _argv(files, command, options))


def test_argument_errors_keep_the_json_promise(files, capsys):
    d, _, target = files
    _assert_contract(capsys, ["invert", str(d / "net.onnx"), "--json"])  # --target missing
    _assert_contract(
        capsys, ["invert", str(d / "net.onnx"), "--target", target, "--nope", "--json"]
    )
    _assert_contract(capsys, ["frobnicate", "--json"])


def test_negative_numbers_follow_options_directly(files, capsys):
    d, net, _ = files
    t = net.forward([0.25, 0.5]) - 5.0  # every entry negative
    argv = ["invert", str(d / "net.onnx"), "--target", ",".join(map(str, t)), "--lower", "-1,-1"]
    assert main([*argv, "--upper", "1", "--time-limit", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal"
    assert all(-1 - 1e-9 <= v <= 1 + 1e-9 for v in out["x"])


def test_threads_beyond_the_cores_are_capped_and_said(files, capsys):
    d, _, target = files
    argv = ["invert", str(d / "net.onnx"), "--target", target, "--threads", "1000", "--json"]
    assert main([*argv, "--time-limit", "10"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and "threads capped at" in out["message"]


def test_eps_beyond_the_box_is_accepted_with_a_note(files, capsys):
    d, _, target = files
    argv = ["robustness", str(d / "net.onnx"), "--design", "0.3,0.6", "--target", target]
    assert main([*argv, "--eps", "1e9", "--time-limit", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "whole box" in out["message"] and out["status"] == "optimal"


@pytest.mark.parametrize("command", ["invert", "bounds"])
def test_infeasible_constraints_exit_1_with_json_in_every_command(files, capsys, command):
    d, _, target = files
    argv = [command, str(d / "net.onnx"), "--sum", "100", "--json"]
    if command == "invert":
        argv += ["--target", target, "--time-limit", "10"]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    obj = json.loads(out)
    assert obj["status"] == "infeasible" and "sum 100 is out of reach" in obj["message"]
    assert len(err.strip().splitlines()) == 1


def _linear_onnx(path):
    """Two MatMul+Add pairs and no ReLU (the shape of OMLT's ``keras_linear_131.onnx``)."""
    rng = np.random.default_rng(0)
    w1, b1 = rng.normal(size=(3, 4)).astype(np.float32), rng.normal(size=4).astype(np.float32)
    w2, b2 = rng.normal(size=(4, 2)).astype(np.float32), rng.normal(size=2).astype(np.float32)
    nodes = [
        helper.make_node("MatMul", ["x", "W1"], ["a"]),
        helper.make_node("Add", ["a", "b1"], ["h"]),
        helper.make_node("MatMul", ["h", "W2"], ["c"]),
        helper.make_node("Add", ["c", "b2"], ["y"]),
    ]
    g = helper.make_graph(
        nodes,
        "linear",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 3])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N", 2])],
        initializer=[
            numpy_helper.from_array(w1, "W1"),
            numpy_helper.from_array(b1, "b1"),
            numpy_helper.from_array(w2, "W2"),
            numpy_helper.from_array(b2, "b2"),
        ],
    )
    save(helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)]), str(path))
    return (w1.astype(float), b1.astype(float), w2.astype(float), b2.astype(float))


@pytest.mark.parametrize("solver", ["auto", "milp", "bab"])
def test_a_net_without_relu_solves_from_the_command_line(tmp_path, solver):
    w1, b1, w2, b2 = _linear_onnx(tmp_path / "lin.onnx")
    x = np.array([0.2, 0.4, 0.6])
    t = (x @ w1 + b1) @ w2 + b2 + 0.3
    p = subprocess.run(
        [sys.executable, "-m", "nsmlib", "invert", str(tmp_path / "lin.onnx"), "--target",
         ",".join(map(str, t)), "--solver", solver, "--time-limit", "10", "--json"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["status"] == "optimal" and out["forward_error"] < 1e-6
    xs = np.array(out["x"])
    assert out["objective"] == pytest.approx(np.abs((xs @ w1 + b1) @ w2 + b2 - t).sum(), abs=1e-9)


@pytest.mark.parametrize(
    "args",
    [
        ["invert", "demo-peaks-2", "--target", "0,0", "--grid", "1e12", "--json"],
        ["invert", "demo-peaks-2", "--target", "0,0", "--time-limit", "abc", "--json"],
    ],
    ids=["huge-grid", "argparse-error"],
)
def test_subprocess_failures_print_one_json_object(args):
    p = subprocess.run(
        [sys.executable, "-m", "nsmlib", *args], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert json.loads(p.stdout)["status"] == "error"


def test_an_internal_error_is_one_line_json_and_exit_3(monkeypatch, capsys):
    """The last-resort handler (a bug in nsmlib, not the user's input): a command that raises
    an unexpected exception still answers with the contract, under its own exit status."""
    import nsmlib.cli as cli

    def broken(args):
        raise RuntimeError("something nsmlib did not expect")

    parser = cli.build_parser
    monkeypatch.setattr(
        cli, "build_parser", lambda: _with(parser(), "surrogates", broken), raising=True
    )
    assert cli.main(["surrogates", "--json"]) == cli.EXIT_INTERNAL
    out, err = capsys.readouterr()
    assert err.startswith("nsmlib: internal error: RuntimeError") and len(err.splitlines()) == 1
    assert json.loads(out)["status"] == "error"


def _with(parser, command, func):
    sub = next(a for a in parser._actions if a.dest == "command")
    sub.choices[command].set_defaults(func=func)
    return parser
