"""Ctrl-C (SIGINT) is a status: the solve stops, the best design so far is printed as usual with
``status: "interrupted"``, and the command exits with 130.

Each path runs as a real ``python -m nsmlib`` subprocess on a target that does not certify
quickly (an unreachable target of ``spectral-8ink`` with ``--mip-gap 0``), and gets one SIGINT
once its stderr shows that it is solving (``NSMLIB_PROGRESS=1`` writes a line per progress
event of the chosen search), never after a fixed sleep.  In-process, the same signal sent from
a progress callback stops a solve in the main thread and leaves the previous handler in place.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import nsmlib
from nsmlib.methods.interrupt import sigint_stops
from nsmlib.problem import InverseProblem

NET = "spectral-8ink"


@pytest.fixture(scope="module")
def hard_target(tmp_path_factory) -> str:
    """An unreachable target of ``spectral-8ink`` (its outputs at a design, plus 0.05): no
    method here certifies it within a minute (README, *Speed*)."""
    net = nsmlib.read_network(NET)
    t = net.forward(np.full(net.input_size, 0.3)) + 0.05
    path = tmp_path_factory.mktemp("interrupt") / "t.csv"
    path.write_text(",".join(map(str, t)))
    return str(path)


def _interrupt_when(args: list[str], ready, timeout: float = 120.0, twice: bool = False):
    """Run ``python -m nsmlib ARGS``, send SIGINT once a stderr line satisfies ``ready`` (a
    second one right after with ``twice``), and return ``(returncode, stdout, stderr)``."""
    env = dict(os.environ, NSMLIB_PROGRESS="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "nsmlib", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    lines: list[str] = []
    chunks: list[str] = []
    seen = threading.Event()

    def read_err() -> None:
        for line in proc.stderr:
            lines.append(line)
            if ready(line):
                seen.set()

    readers = [
        threading.Thread(target=read_err, daemon=True),
        threading.Thread(target=lambda: chunks.append(proc.stdout.read()), daemon=True),
    ]
    for r in readers:
        r.start()
    try:
        if not seen.wait(timeout):
            proc.kill()
            pytest.fail(f"never saw the solve start: {''.join(lines)[-2000:]}")
        assert proc.poll() is None, "the solve ended before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        if twice:
            proc.send_signal(signal.SIGINT)
        proc.wait(timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
    for r in readers:
        r.join(10)
    return proc.returncode, "".join(chunks), "".join(lines)


def _source(name: str):
    return lambda line: line.startswith("nsmlib: progress") and f"source={name}" in line


def _one_object(out: str) -> dict:
    objects = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert len(objects) == 1, out
    return objects[0]


def _check_design(doc: dict, key: str = "x") -> None:
    """A design of the right length, inside the box, whose prediction re-simulates."""
    net = nsmlib.read_network(NET)
    x = np.asarray(doc[key], dtype=float)
    assert x.shape == (net.input_size,)
    assert np.all(x >= -1e-9) and np.all(x <= 1 + 1e-9)
    np.testing.assert_allclose(doc["prediction"], net.forward(x), atol=1e-9)


@pytest.mark.slow
def test_sigint_during_highs_prints_the_incumbent(hard_target):
    """HiGHS on the MILP: the interrupt reaches HiGHS through its callbacks, whose model
    status ``Interrupted by user`` maps to ``interrupted`` (before: exit 0, ``"status":
    "error"``, ``"message": "Solve error"``)."""
    code, out, err = _interrupt_when(
        ["invert", NET, "--target", hard_target, "--method", "milp", "--mip-gap", "0",
         "--time-limit", "120", "--threads", "1", "--json"],
        _source("milp"),
    )  # fmt: skip
    assert code == 130, err
    doc = _one_object(out)
    assert doc["status"] == "interrupted", doc["message"]
    assert doc["method"] == "milp" and doc["bound"] is not None
    assert doc["gap"] is not None and doc["bound"] <= doc["objective"] + 1e-9
    _check_design(doc)
    assert "interrupted" in err


@pytest.mark.slow
def test_sigint_during_branch_and_bound_prints_the_incumbent(hard_target):
    """nsmlib's branch-and-bound (before: exit 130 with no design and no JSON)."""
    code, out, err = _interrupt_when(
        ["invert", NET, "--target", hard_target, "--method", "bab", "--mip-gap", "0",
         "--time-limit", "120", "--threads", "1", "--json"],
        _source("bab"),
    )  # fmt: skip
    assert code == 130, err
    doc = _one_object(out)
    assert doc["status"] == "interrupted" and doc["method"] == "bab", doc["message"]
    assert 0.0 <= doc["bound"] <= doc["objective"] + 1e-9
    _check_design(doc)


@pytest.mark.slow
def test_sigint_without_json_prints_the_summary(hard_target):
    code, out, err = _interrupt_when(
        ["invert", NET, "--target", hard_target, "--method", "bab", "--mip-gap", "0",
         "--time-limit", "120", "--threads", "1"],
        _source("bab"),
    )  # fmt: skip
    assert code == 130, err
    assert out.startswith("interrupted"), out
    assert "x = [" in out


@pytest.mark.slow
@pytest.mark.parametrize("method", ["bab", "milp"])
def test_sigint_during_robustness_prints_the_worst_design(method):
    """The worst case within a wide eps-box: the search's worst design so far, its bound."""
    net = nsmlib.read_network(NET)
    design = ",".join(["0.5"] * net.input_size)
    target = ",".join(map(str, net.forward(np.full(net.input_size, 0.5))))
    code, out, err = _interrupt_when(
        ["robustness", NET, "--design", design, "--target", target, "--eps", "0.4",
         "--method", method, "--time-limit", "120", "--threads", "1", "--json"],
        _source("milp" if method == "milp" else "bab"),
    )  # fmt: skip
    assert code == 130, err
    doc = _one_object(out)
    assert doc["status"] == "interrupted" and doc["method"] == method, doc["message"]
    assert doc["bound"] >= doc["objective"] - 1e-9
    _check_design(doc, "worst_design")


@pytest.mark.slow
def test_a_second_sigint_still_gives_one_object(hard_target):
    """Two Ctrl-C in a row: the first stops the search, the second may leave at once; either
    way one JSON object with status ``interrupted`` and exit 130."""
    code, out, err = _interrupt_when(
        ["invert", NET, "--target", hard_target, "--method", "bab", "--mip-gap", "0",
         "--time-limit", "120", "--threads", "1", "--json"],
        _source("bab"),
        twice=True,
    )  # fmt: skip
    assert code == 130, err
    doc = _one_object(out)
    assert doc["status"] == "interrupted"
    assert "Traceback" not in err


def _kill_on_first(source: str):
    """A progress callback that sends this process SIGINT at the first event of ``source``."""
    sent = []

    def on_progress(pt) -> None:
        if pt.source == source and not sent:
            sent.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)

    return on_progress, sent


@pytest.mark.parametrize("method, source", [("milp", "milp"), ("bab", "bab")])
def test_sigint_in_process_stops_the_solve(method, source):
    """In the main thread the signal stops the solve (no ``KeyboardInterrupt``) and the
    previous handler is back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    net = nsmlib.read_network(NET)
    target = net.forward(np.full(net.input_size, 0.3)) + 0.05
    before = signal.getsignal(signal.SIGINT)
    on_progress, sent = _kill_on_first(source)
    res = InverseProblem(net, target, 0, 1).solve(
        time_limit=60, mip_gap=0.0, method=method, threads=1, on_progress=on_progress
    )
    assert sent, "the solve never reported progress"
    assert res.status == "interrupted", res.summary()
    assert "stopped" in res.summary() and res.to_dict()["status"] == "interrupted"
    assert res.x is not None and res.x.shape == (net.input_size,)
    np.testing.assert_allclose(res.prediction, net.forward(res.x), atol=1e-9)
    assert signal.getsignal(signal.SIGINT) is before


def test_sigint_stops_nests_and_restores():
    """Nested blocks share the handler: one SIGINT sets every active event; the outermost
    block restores Python's handler, and outside any block SIGINT is a KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signals reach the main thread only")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with sigint_stops() as outer:
        with sigint_stops() as inner:
            os.kill(os.getpid(), signal.SIGINT)
            deadline = time.monotonic() + 5
            while not inner.is_set() and time.monotonic() < deadline:
                time.sleep(0.01)
        assert outer.is_set() and inner.is_set()
        with pytest.raises(KeyboardInterrupt):  # the second one leaves at once
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)


def test_sigint_stops_in_a_thread_installs_nothing():
    """Off the main thread nothing is installed (a solve of an app's background run)."""
    seen = []

    def work() -> None:
        with sigint_stops() as event:
            seen.append((signal.getsignal(signal.SIGINT), event.is_set()))

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert seen == [(signal.default_int_handler, False)]
