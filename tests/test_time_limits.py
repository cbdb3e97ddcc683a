"""Time limits hold on every path: every phase (bounds, the gradient start, the model build,
the solve, polishing, re-simulation) shares one deadline.

Real solves, real HiGHS, no mocks.  The ceilings are generous (a 2-core CI machine loaded by
other jobs must pass them) but each fails on the behaviour before the shared deadline, measured
in ``tests``' issue: 2,000 targets on ``demo-peaks-2`` at 5 s ran 48-62 s, the convolutional
``metasurface-8cyl`` at 2 s ran 5.2-10.6 s, and App 1 on it, served under a 6 s cap, kept its
kernel busy 25.6 s.  A stopped solve still returns its best design, bound and gap.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

import nsmlib
from nsmlib.problem import InverseProblem


def _ceiling(limit: float) -> float:
    """The generous ceiling on a solve's wall time: the limit plus ``max(5 s, limit)``."""
    return limit + max(5.0, limit)


@pytest.fixture(scope="module")
def many_targets() -> np.ndarray:
    """2,000 unreachable targets of ``demo-peaks-2``: its outputs at seeded designs, plus
    noise."""
    net = nsmlib.read_network("demo-peaks-2")
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (2000, net.input_size))
    return net.forward(x) + rng.normal(0, 0.05, (2000, net.output_size))


def _check_answer(res, net, targets: np.ndarray) -> None:
    """A time-limited answer: designs for every target in the box, re-simulated, with a valid
    bound and its gap."""
    assert res.status in ("time_limit", "optimal"), res.summary()
    assert res.x is not None
    xs = np.atleast_2d(res.x)
    assert xs.shape == (len(targets), net.input_size)
    assert np.all(xs >= -1e-9) and np.all(xs <= 1 + 1e-9)
    np.testing.assert_allclose(np.atleast_2d(res.prediction), net.forward(xs), atol=1e-9)
    assert res.objective == pytest.approx(float(np.abs(net.forward(xs) - targets).sum()))
    assert 0.0 <= res.bound <= res.objective + 1e-9
    assert np.isfinite(res.gap)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["auto", "milp"])
def test_two_thousand_targets_share_the_limit(many_targets, method):
    """Before: each target got its own gradient start (at least 0.05 s each, 100 s in all) and
    its own branch-and-bound start before any search: 48-62 s at a 5 s limit."""
    net = nsmlib.read_network("demo-peaks-2")
    t0 = time.perf_counter()
    res = InverseProblem(net, many_targets, 0, 1).solve(time_limit=5.0, method=method, threads=1)
    wall = time.perf_counter() - t0
    assert wall <= _ceiling(5.0), (wall, res.timings, res.message)
    _check_answer(res, net, many_targets)


@pytest.mark.slow
def test_two_thousand_targets_from_the_command_line(many_targets, tmp_path):
    """The whole ``nsmlib invert`` process (imports, reading, solve, printing) at 5 s."""
    path = tmp_path / "targets.npy"
    np.save(path, many_targets)
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "nsmlib", "invert", "demo-peaks-2", "--target", str(path),
         "--time-limit", "5", "--threads", "1", "--json"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    assert out.returncode == 0, out.stderr
    assert wall <= _ceiling(5.0) + 2.0, wall  # + the process's own start
    doc = json.loads(out.stdout)
    assert doc["status"] == "time_limit" and len(doc["x"]) == 2000
    assert doc["bound"] is not None and doc["bound"] <= doc["objective"]


@pytest.mark.slow
@pytest.mark.parametrize("method", ["auto", "milp"])
def test_metasurface_bounds_start_and_solve_fit_two_seconds(method):
    """The convolutional net: CROWN, LP tightening, the gradient start and HiGHS's presolve
    all share the 2 s (before: 5.2-10.6 s; its CROWN arrays, a gradient step and one polishing
    LP each take about half a second, and HiGHS's presolve 2 s)."""
    net = nsmlib.read_network("metasurface-8cyl")
    target = net.forward(np.full(net.input_size, 0.4)) + 0.05  # unreachable
    t0 = time.perf_counter()
    res = nsmlib.invert(net, target, 0, 1, time_limit=2.0, method=method, threads=1)
    wall = time.perf_counter() - t0
    assert wall <= 2.0 + 3.0, (wall, res.timings, res.message)
    _check_answer(res, net, target[None])


@pytest.mark.slow
def test_metasurface_targets_share_the_limit():
    """A matrix of targets on the convolutional net: starts and searches within one deadline
    (before: a gradient start and a polish of several seconds per target)."""
    net = nsmlib.read_network("metasurface-8cyl")
    rng = np.random.default_rng(3)
    targets = net.forward(rng.uniform(0, 1, (10, net.input_size))) + 0.05
    t0 = time.perf_counter()
    res = nsmlib.invert(net, targets, 0, 1, time_limit=2.0, threads=1)
    wall = time.perf_counter() - t0
    assert wall <= _ceiling(2.0), (wall, res.timings, res.message)
    _check_answer(res, net, targets)


@pytest.mark.slow
def test_served_app_1_kernel_keeps_its_clamped_limit(monkeypatch, tmp_path):
    """App 1 served under ``MAX_SOLVE=6`` on ``metasurface-8cyl``: the whole solve, the bounds
    its chart shows included, within the cap (before: 25.6 s, the chart's bounds alone up to
    5 s past the solve)."""
    pytest.importorskip("ipywidgets")
    monkeypatch.setenv("NSM_SERVED", "1")
    monkeypatch.setenv("NSM_MAX_SOLVE", "6")
    monkeypatch.setenv("NSM_SOLVE_SLOTS", "1")
    monkeypatch.setenv("NSM_QUEUE_DIR", str(tmp_path / "queue"))
    from nsmlib.apps.inversion import InversionApp

    app = InversionApp(time_limit=60)
    app.surrogate_picker.value = "metasurface-8cyl"
    assert app.time_limit == 6.0
    t0 = time.perf_counter()
    res = app.solve(blocking=True)
    wall = time.perf_counter() - t0
    assert res is not None, app.error
    assert wall <= _ceiling(6.0), (wall, res.timings, res.message)
    assert res.x is not None and res.status in ("time_limit", "optimal")


def test_a_stopped_clock_still_returns_the_start():
    """No time left for the MILP of many targets: the starting designs come back with bound 0
    and status ``time_limit``, and the message says why."""
    net = nsmlib.read_network("demo-peaks-2")
    rng = np.random.default_rng(1)
    targets = net.forward(rng.uniform(0, 1, (400, 2))) + 0.05
    t0 = time.perf_counter()
    res = InverseProblem(net, targets, 0, 1).solve(time_limit=0.3, method="milp", threads=1)
    assert time.perf_counter() - t0 <= 0.3 + 3.0  # before: 5.7 s (400 gradient starts)
    assert res.status == "time_limit" and res.x.shape == (400, 2), res.message
    assert res.bound == 0.0 and res.gap == 1.0
    np.testing.assert_allclose(res.prediction, net.forward(res.x), atol=1e-12)
