"""``nsmlib batch``'s results file cannot be corrupted (issue 26): it is checked and locked
before any cluster starts, a second batch on it is refused, unreadable lines are solved again,
and SIGINT keeps every line and exits ``130``.

Real parts only: ``nsmlib batch`` as real subprocesses on a real :class:`~distributed.LocalCluster`
of one worker on 127.0.0.1, real ``flock`` locks, a real SIGINT.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nsmlib.io.export import to_onnx
from nsmlib.network import random_mlp
from nsmlib.scaleout import run_batch
from nsmlib.scaleout.batch import BatchLockedError, done_indices, open_results

SLOW_ROWS = 12


@pytest.fixture(scope="module")
def nets(tmp_path_factory):
    """A fast net (6 targets, each certified in well under a second) and a slow one (12
    unreachable targets that keep the MILP busy up to its 1 s limit each)."""
    d = tmp_path_factory.mktemp("outputs")
    rng = np.random.default_rng(0)
    fast = random_mlp([2, 8, 8, 2], seed=4)
    to_onnx(fast, d / "fast.onnx")
    np.save(d / "fast.npy", fast.forward(rng.random((6, 2))) + 0.05)
    slow = random_mlp([6, 48, 48, 6], seed=5)
    to_onnx(slow, d / "slow.onnx")
    far = rng.normal(0, 0.3, (SLOW_ROWS, 6))
    np.save(d / "slow.npy", slow.forward(rng.random((SLOW_ROWS, 6))) + far)
    return d


def _cmd(d, which: str, out, *extra) -> list[str]:
    return [
        sys.executable, "-m", "nsmlib", "batch", str(d / f"{which}.onnx"), "--targets",
        str(d / f"{which}.npy"), "--out", str(out), "--workers", "1", "--threads", "1",
        "--method", "milp", "--time-limit", "1" if which == "slow" else "10", "--json", *extra,
    ]  # fmt: skip


def _run(cmd, timeout=300):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def _indices(path) -> list[int]:
    """The index of every readable line (read as bytes, as the batch does), sorted."""
    out = []
    for raw in path.read_bytes().split(b"\n"):
        try:
            row = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            continue
        if isinstance(row, dict) and type(row.get("index")) is int:
            out.append(row["index"])
    return sorted(out)


def _locked_by_another(path) -> bool:
    """Whether some other open file holds ``path``'s flock (this process takes none)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def _wait_for(predicate, proc, what: str, timeout: float = 240) -> None:
    deadline = time.time() + timeout
    while not predicate():
        if proc.poll() is not None:
            raise AssertionError(f"the batch ended before {what}: {proc.stderr.read()[-3000:]}")
        if time.time() > deadline:
            raise AssertionError(f"no {what} within {timeout} s")
        time.sleep(0.05)


def _lines(path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def test_a_results_file_held_by_another_batch_is_refused_before_any_cluster(nets, tmp_path):
    out = tmp_path / "rows.jsonl"
    out.write_text('{"index": 0, "status": "optimal"}\n')
    fd = os.open(out, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as a running batch holds it
    try:
        p = _run(_cmd(nets, "fast", out))
    finally:
        os.close(fd)
    assert p.returncode == 2, p.stderr[-3000:]
    lines = p.stderr.strip().splitlines()
    assert lines == ["nsmlib: error: --out: another batch is writing rows.jsonl; let it finish "
                     "(or stop it), then run again to resume"]  # fmt: skip
    assert "dashboard" not in p.stderr  # refused before a cluster started
    assert json.loads(p.stdout)["status"] == "error"
    assert out.read_text() == '{"index": 0, "status": "optimal"}\n'  # nothing truncated


@pytest.mark.slow
def test_two_batches_on_one_file_write_every_index_once(nets, tmp_path):
    out = tmp_path / "rows.jsonl"
    first = subprocess.Popen(
        _cmd(nets, "slow", out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_for(lambda: _locked_by_another(out), first, "lock on the results file")
        second = _run(_cmd(nets, "slow", out))
        stdout, stderr = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second.returncode == 2, second.stderr[-3000:]
    assert "another batch is writing rows.jsonl" in second.stderr
    assert len(second.stderr.strip().splitlines()) == 1
    assert first.returncode == 0, stderr[-3000:]
    assert json.loads(stdout)["written"] == SLOW_ROWS
    assert _indices(out) == list(range(SLOW_ROWS))  # each index exactly once
    assert _lines(out) == SLOW_ROWS


@pytest.mark.slow
def test_resume_solves_unreadable_lines_again(nets, tmp_path):
    out = tmp_path / "rows.jsonl"
    p = _run(_cmd(nets, "fast", out))
    assert p.returncode == 0, p.stderr[-3000:]
    lines = out.read_bytes().splitlines()
    by_index = {json.loads(line)["index"]: line for line in lines}
    assert sorted(by_index) == list(range(6))
    torn = [
        by_index[0],
        b"\xff\xfe\x00 binary junk \x80\x81",  # invalid UTF-8
        by_index[2][: len(by_index[2]) // 2],  # a line cut short, in the middle of the file
        b'[1, 2, {"index": 3}]',  # JSON, but not an object
        b'{"index": "4", "status": "optimal"}',  # an index that is no whole number
        by_index[5][:25],  # and the last line cut short, without its newline
    ]
    out.write_bytes(b"\n".join(torn))
    p = _run(_cmd(nets, "fast", out))
    assert p.returncode == 0, p.stderr[-3000:]
    summary = json.loads(p.stdout)
    assert summary["status"] == "done"
    assert (summary["skipped"], summary["written"]) == (1, 5)
    assert "4 unreadable lines" in p.stderr  # the cut last line is cut away, not counted
    assert _indices(out) == list(range(6))  # every index exactly once
    data = out.read_bytes()
    assert data.startswith(by_index[0] + b"\n") and data.endswith(b"\n")
    assert b"binary junk" in data  # the unreadable lines are skipped, never destroyed
    again = _run(_cmd(nets, "fast", out))
    assert again.returncode == 0
    assert json.loads(again.stdout)["written"] == 0  # nothing left to do: no cluster
    assert "dashboard" not in again.stderr


@pytest.mark.slow
def test_sigint_keeps_every_line_and_the_batch_resumes(nets, tmp_path):
    out = tmp_path / "rows.jsonl"
    proc = subprocess.Popen(
        _cmd(nets, "slow", out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_for(lambda: _lines(out) >= 1, proc, "first result line")
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr[-3000:]
    summary = json.loads(stdout)  # one object: the summary
    assert summary["status"] == "interrupted" and summary["rows"] == SLOW_ROWS
    kept = _indices(out)
    assert len(kept) == summary["written"] >= 1 and len(set(kept)) == len(kept)
    assert out.read_bytes().endswith(b"\n") and _lines(out) == len(kept)  # whole lines only
    assert "Traceback" not in stderr
    p = _run(_cmd(nets, "slow", out))
    assert p.returncode == 0, p.stderr[-3000:]
    resumed = json.loads(p.stdout)
    assert resumed["skipped"] == len(kept) and resumed["written"] == SLOW_ROWS - len(kept)
    assert _indices(out) == list(range(SLOW_ROWS))


def test_results_file_in_process(tmp_path):
    """The lock is per open file: a second open here is refused as another process is; a file
    created and left empty is removed again; a partial last line is cut away."""
    path = tmp_path / "r.jsonl"
    with open_results(path, "--out") as results:
        assert path.exists()
        with pytest.raises(BatchLockedError, match="--out: another batch is writing r.jsonl"):
            open_results(path, "--out")
        with pytest.raises(BatchLockedError):
            run_batch(random_mlp([2, 4, 1], seed=0), [[0.1]], path, progress=False)
    assert not path.exists()  # created, nothing written: removed
    path.write_bytes(b'{"index": 1, "status": "optimal"}\n{"index": 0, "stat')
    with open_results(path) as results:
        assert results.done(2) == {1} and results.ignored == 0
        results.append({"index": 0, "status": "optimal"})
        assert results.written == 1 and results.done(2) == {0, 1}
    assert path.read_bytes().splitlines() == [
        b'{"index": 1, "status": "optimal"}',
        b'{"index": 0, "status": "optimal"}',
    ]
    path.write_bytes(b'{"index": 1, "status": "x"}\n\xff\n{"index": 0, "sta')  # the course's
    assert done_indices(path) == {1}  # reader (notebook 11): the same rules, without a lock
    assert path.read_bytes() == b'{"index": 1, "status": "x"}\n\xff\n'
