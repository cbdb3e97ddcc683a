"""Certified worst cases under perturbation: sampling never exceeds them, and they are attained."""

import json
import subprocess
import sys

import numpy as np
import pytest

from nsmlib.errors import InputError
from nsmlib.network import random_mlp
from nsmlib.robustness import rank_designs, worst_case

TIME_SLACK_S = 5.0
"""Seconds a run may take past its time limit before the test says the limit was not honoured:
generous, so that a loaded 2-core CI machine does not fail it (timings are benchmarks' job)."""


@pytest.mark.parametrize("seed, eps", [(0, 0.05), (1, 0.1), (2, 0.2)])
def test_worst_case_dominates_dense_sampling_and_is_attained(seed, eps):
    net = random_mlp([3, 12, 12, 4], seed=seed)
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(0.2, 0.8, 3)
    t = net.forward(x0) + rng.normal(0, 0.05, 4)
    r = worst_case(net, x0, t, eps, time_limit=60, threads=1)
    assert r.status == "optimal"
    X = np.clip(x0 + rng.uniform(-eps, eps, (100000, 3)), 0, 1)
    corners = np.clip(x0 + eps * rng.choice([-1, 1], (64, 3)), 0, 1)
    sampled = np.abs(net.forward(np.vstack([X, corners])) - t).sum(axis=1).max()
    assert sampled <= r.bound + 1e-7
    assert r.objective >= sampled - 1e-7  # the MILP's worst design is at least as bad
    assert np.all(np.abs(r.worst_design - x0) <= eps + 1e-9)
    assert abs(np.abs(net.forward(r.worst_design) - t).sum() - r.objective) <= 1e-9
    assert r.objective >= r.nominal - 1e-12


def test_clipped_to_box_and_tiny_eps():
    net = random_mlp([2, 6, 2], seed=0)
    x0 = np.array([0.0, 1.0])
    t = net.forward(x0)
    r = worst_case(net, x0, t, 1e-9, time_limit=20, threads=1)
    assert r.objective <= 1e-6 and r.bound <= 1e-6
    with pytest.raises(InputError, match="eps must be a positive"):
        worst_case(net, x0, t, 0.0)  # no perturbation is no question
    r = worst_case(net, x0, t, 0.3, time_limit=20, threads=1)
    assert r.worst_design[0] >= 0 and r.worst_design[1] <= 1


def test_rank_designs_orders_by_certified_worst_case():
    net = random_mlp([2, 8, 8, 3], seed=4)
    t = net.forward([0.5, 0.5])
    designs = np.array([[0.5, 0.5], [0.1, 0.9], [0.48, 0.53]])
    rows = rank_designs(net, designs, t, 0.05, time_limit=20, threads=1)
    bounds = [r["bound"] for r in rows]
    assert bounds == sorted(bounds) and {r["index"] for r in rows} == {0, 1, 2}


def test_bad_input():
    net = random_mlp([2, 4, 1], seed=0)
    with pytest.raises(InputError, match="eps"):
        worst_case(net, [0.5, 0.5], [0.0], -1)
    with pytest.raises(InputError, match="outside the design box"):
        worst_case(net, [1.5, 0.5], [0.0], 0.1)


def test_cli_robustness_json(tmp_path):
    from nsmlib.io.export import to_onnx

    net = random_mlp([3, 8, 8, 2], seed=1)
    to_onnx(net, tmp_path / "n.onnx")
    x0 = [0.3, 0.4, 0.5]
    t = ",".join(map(str, net.forward(x0)))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "nsmlib",
            "robustness",
            tmp_path / "n.onnx",
            "--design",
            ",".join(map(str, x0)),
            "--target",
            t,
            "--eps",
            "0.05",
            "--json",
            "--time-limit",
            "30",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert {"status", "objective", "bound", "gap", "worst_design", "prediction", "seconds"} <= set(
        out
    )
    assert out["status"] == "optimal"


@pytest.mark.parametrize("seed, n, eps", [(0, 2, 0.1), (1, 3, 0.2), (2, 4, 0.05), (3, 6, 0.15)])
def test_methods_agree_and_name_themselves(seed, n, eps):
    net = random_mlp([n, 12, 12, 5], seed=seed)
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(0.2, 0.8, n)
    t = net.forward(x0) + rng.normal(0, 0.05, 5)
    res = {
        m: worst_case(net, x0, t, eps, time_limit=20, threads=1, method=m, mip_gap=1e-7)
        for m in ("auto", "bab", "milp")
    }
    assert {m: r.method for m, r in res.items()} == {"auto": "bab", "bab": "bab", "milp": "milp"}
    ref = res["milp"].objective
    for r in res.values():
        assert r.status == "optimal"
        assert abs(r.objective - ref) <= 1e-5 * max(1.0, ref)
        assert abs(np.abs(net.forward(r.worst_design) - t).sum() - r.objective) <= 1e-9
        assert r.to_dict()["method"] == r.method
    assert set(res["bab"].to_dict()) == set(res["milp"].to_dict())


def test_auto_takes_the_milp_beyond_eight_free_inputs_and_counts_only_free_ones():
    net = random_mlp([10, 8, 3], seed=0)
    x0 = np.full(10, 0.5)
    t = net.forward(x0)
    assert worst_case(net, x0, t, 0.05, time_limit=20, threads=1).method == "milp"
    lower, upper = x0.copy(), x0.copy()  # eight inputs fixed by the box: two free
    lower[:2], upper[:2] = 0.0, 1.0
    r = worst_case(net, x0, t, 0.05, lower, upper, time_limit=20, threads=1)
    assert r.method == "bab" and r.status == "optimal"


def test_auto_portfolio_hands_over_to_the_milp_and_keeps_the_better_bound():
    net = random_mlp([8, 64, 64, 32], seed=3)
    x0 = np.random.default_rng(0).uniform(0.2, 0.8, 8)
    t = net.forward(x0)
    r = worst_case(net, x0, t, 0.3, time_limit=2.0, threads=1)
    assert r.method == "bab+milp" and "then the MILP" in r.message
    assert r.bound >= r.objective >= r.nominal
    assert r.seconds < 2.0 + TIME_SLACK_S  # the time limit holds (HiGHS's last callback aside)
    alone = worst_case(net, x0, t, 0.3, time_limit=0.5, threads=1, method="bab")
    assert alone.status == "time_limit" and alone.bound >= alone.objective


def test_time_limit_is_honoured_by_each_method():
    net = random_mlp([8, 64, 64, 32], seed=3)
    x0 = np.full(8, 0.5)
    t = net.forward(x0)
    for method in ("bab", "milp", "auto"):
        r = worst_case(net, x0, t, 0.3, time_limit=0.3, threads=1, method=method)
        assert r.status == "time_limit" and r.seconds < 0.3 + TIME_SLACK_S, (method, r.seconds)
        assert r.bound >= r.objective and r.worst_design.shape == (8,)


def test_bad_method_and_grid():
    net = random_mlp([2, 4, 1], seed=0)
    with pytest.raises(InputError, match="method must be one of auto, bab, milp, got 'lp'"):
        worst_case(net, [0.5, 0.5], [0.0], 0.1, method="lp")
    with pytest.raises(InputError, match="no grid point of input 0"):
        worst_case(net, [0.55, 0.5], [0.0], 0.01, grid=[10, 0], method="bab")


def test_cli_robustness_method_flag(tmp_path):
    from nsmlib.cli import main
    from nsmlib.io.export import to_onnx

    net = random_mlp([3, 8, 8, 2], seed=1)
    to_onnx(net, tmp_path / "n.onnx")
    x0 = [0.3, 0.4, 0.5]
    args = [str(tmp_path / "n.onnx"), "--design", ",".join(map(str, x0))]
    args += ["--target", ",".join(map(str, net.forward(x0))), "--eps", "0.05", "--json"]
    for method in ("bab", "milp"):
        out = tmp_path / f"{method}.json"
        code = _main_to_file(main, ["robustness", *args, "--method", method], out)
        assert code == 0
        got = json.loads(out.read_text())
        assert got["method"] == method and got["status"] == "optimal"
    assert _main_to_file(main, ["robustness", *args, "--method", "lp"], tmp_path / "e") == 2


def _main_to_file(main, argv, path) -> int:
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    path.write_text(buf.getvalue())
    return code


@pytest.mark.parametrize("method", ["bab", "milp"])
def test_relative_eps_scales_with_each_inputs_range(method):
    net = random_mlp([3, 10, 10, 2], seed=6)
    lower, upper = np.array([0.0, -2.0, 10.0]), np.array([1.0, 2.0, 30.0])
    x0, t = np.array([0.4, 0.3, 21.0]), np.array([0.2, -0.1])
    r = worst_case(net, x0, t, 0.02, lower, upper, time_limit=30, threads=1, method=method,
                   relative=True)  # fmt: skip
    radius = 0.02 * (upper - lower)
    assert r.status == "optimal" and r.relative and r.to_dict()["eps_relative"]
    assert np.all(np.abs(r.worst_design - x0) <= radius + 1e-9)
    X = x0 + radius * np.random.default_rng(0).uniform(-1, 1, (4000, 3))
    assert np.abs(net.forward(X) - t).sum(axis=1).max() <= r.bound + 1e-7
    # with equal ranges, a relative eps is the absolute eps over the range
    x1 = np.array([0.8, 1.0, 1.2])
    kw = dict(time_limit=30, threads=1, method=method)
    rel = worst_case(net, x1, t, 0.01, 0.0, 2.0, relative=True, **kw)
    ab = worst_case(net, x1, t, 0.02, 0.0, 2.0, **kw)
    assert rel.objective == pytest.approx(ab.objective, abs=1e-7)
    assert rel.bound == pytest.approx(ab.bound, abs=1e-6)
