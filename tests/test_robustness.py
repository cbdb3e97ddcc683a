"""Certified worst cases under perturbation: sampling never exceeds them, and they are attained."""

import json
import subprocess
import sys

import numpy as np
import pytest

from nsmlib.errors import InputError
from nsmlib.network import random_mlp
from nsmlib.robustness import rank_designs, worst_case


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
