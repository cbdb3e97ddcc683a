"""``nsmlib batch`` and :func:`nsmlib.invert_many` against real Dask schedulers and workers."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from nsmlib import InverseProblem, invert_many, read_network
from nsmlib.io.export import to_onnx
from nsmlib.network import random_mlp

SOLVE = {"time_limit": 30.0, "threads": 1}


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    to_onnx(random_mlp([3, 16, 16, 4], seed=8), d / "net.onnx")
    net = read_network(d / "net.onnx")  # float32 weights, as the command line reads them
    rng = np.random.default_rng(0)
    xs = rng.random((6, 3))
    targets = net.forward(xs) + rng.normal(0, 0.05, size=(6, 4))  # mostly unreachable
    np.save(d / "targets.npy", targets)
    return d, net, targets


def _serial(net, targets, **kw):
    return [InverseProblem(net, t, 0, 1).solve(**SOLVE, **kw) for t in targets]


def _rows(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def _batch(d, out, *extra, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "nsmlib", "batch", str(d / "net.onnx"), "--targets",
         str(d / "targets.npy"), "--out", str(out), "--time-limit", "30", "--threads", "1",
         *map(str, extra)],
        capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


@pytest.mark.slow
def test_invert_many_on_a_client_equals_the_serial_solves(problem, client):
    _, net, targets = problem
    serial = _serial(net, targets, method="milp")
    remote = invert_many(net, targets, 0, 1, client=client, method="milp", **SOLVE)
    assert [r.status for r in remote] == ["optimal"] * len(targets)
    for a, b in zip(serial, remote, strict=True):
        assert b.objective == pytest.approx(a.objective, rel=1e-4, abs=1e-6)
        assert b.forward_error < 1e-6
    np.testing.assert_allclose([r.target for r in remote], targets)  # in order


@pytest.mark.slow
def test_batch_against_a_separately_started_scheduler(problem, dask_cluster, tmp_path):
    d, net, targets = problem
    out = tmp_path / "rows.jsonl"
    p = _batch(d, out, "--scheduler", dask_cluster.address, "--method", "milp", "--json")
    assert p.returncode == 0, p.stderr[-3000:]
    assert json.loads(p.stdout)["written"] == len(targets)
    rows = _rows(out)
    assert sorted(r["index"] for r in rows) == list(range(len(targets)))
    assert list(rows[0])[0] == "index"  # index first, then the keys of invert --json
    serial = _serial(net, targets, method="milp")
    for r in rows:
        assert r["status"] == "optimal"
        assert r["objective"] == pytest.approx(serial[r["index"]].objective, rel=1e-4, abs=1e-6)
        x = np.array(r["x"])
        assert r["objective"] == pytest.approx(
            np.abs(net.forward(x) - targets[r["index"]]).sum(), abs=1e-9
        )


@pytest.mark.slow
def test_a_resumed_batch_skips_the_done_rows(problem, dask_cluster, tmp_path):
    d, _, targets = problem
    out = tmp_path / "rows.jsonl"
    assert _batch(d, out, "--scheduler", dask_cluster.address).returncode == 0
    kept = out.read_text().splitlines()[:2]
    out.write_text("\n".join(kept) + "\n" + kept[0][:40])  # two rows and a line cut short
    p = _batch(d, out, "--scheduler", dask_cluster.address, "--json")
    assert p.returncode == 0, p.stderr[-3000:]
    summary = json.loads(p.stdout)
    assert summary["skipped"] == 2 and summary["written"] == len(targets) - 2
    rows = _rows(out)  # every line parses: the cut line was dropped
    assert sorted(r["index"] for r in rows) == list(range(len(targets)))
    assert out.read_text().splitlines()[:2] == kept


@pytest.mark.slow
def test_a_worker_killed_mid_batch_costs_no_row(fresh_cluster, tmp_path):
    """Eight targets of a few seconds each on two workers; one worker is SIGKILLed after the
    first row lands, and Dask runs its task again on the other."""
    from nsmlib.physics.halftone import gray_ramp
    from nsmlib.surrogates import load

    s = load("spectral-4ink")
    np.save(tmp_path / "ramp.npy", gray_ramp(s.simulator, count=8))
    out = tmp_path / "rows.jsonl"
    cmd = [sys.executable, "-m", "nsmlib", "batch", "spectral-4ink", "--targets",
           str(tmp_path / "ramp.npy"), "--out", str(out), "--lower", ",".join(map(str, s.lower)),
           "--upper", ",".join(map(str, s.upper)), "--time-limit", "20", "--threads", "1",
           "--scheduler", fresh_cluster.address, "--json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and (not out.exists() or not out.read_text().strip()):
        time.sleep(0.2)
    assert out.exists(), "no row arrived"
    fresh_cluster.kill(fresh_cluster.workers[0])
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr[-3000:]
    rows = _rows(out)
    assert sorted(r["index"] for r in rows) == list(range(8))
    assert all(r["status"] in ("optimal", "time_limit") for r in rows)


@pytest.mark.parametrize(
    "content, words",
    [
        ("1,2,3,4\n5,6\n", "ragged rows"),
        ("1,2,3,4\n5,nan,7,8\n", "NaN"),
        ("1,2,3\n4,5,6\n", "3 entries per row but"),
    ],
    ids=["ragged", "nan", "wrong-width"],
)
def test_a_bad_targets_file_fails_before_any_work(problem, tmp_path, content, words):
    d, _, _ = problem
    (tmp_path / "bad.csv").write_text(content)
    out = tmp_path / "rows.jsonl"
    p = subprocess.run(
        [sys.executable, "-m", "nsmlib", "batch", str(d / "net.onnx"), "--targets",
         str(tmp_path / "bad.csv"), "--out", str(out), "--workers", "1", "--json"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], p.stderr
    assert json.loads(p.stdout)["status"] == "error"
    assert not out.exists()  # nothing ran, nothing was written
