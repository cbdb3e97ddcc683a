"""A background solve read as a stream of progress events, stopped from outside."""

from __future__ import annotations

import time

import numpy as np

from nsmlib import InverseProblem
from nsmlib.surrogates import load


def test_events_stream_and_stop_returns_the_best_design():
    s = load("demo-peaks-4")
    t = s.network.forward(s.lower[None] + 0.4 * (s.upper - s.lower))[0] + 0.05
    problem = InverseProblem(s.network, t, s.lower, s.upper, bounds="ibp")
    seen = []
    run = problem.start(time_limit=60, threads=1, on_progress=seen.append)
    events = []
    t0 = time.perf_counter()
    for event in run:
        events.append(event)
        if len(events) >= 2:
            run.stop()
    result = run.result(timeout=10)
    assert time.perf_counter() - t0 < 30
    assert len(events) >= 2 and seen[: len(events)] == events
    assert result.status in ("interrupted", "optimal")
    assert result.x is not None and np.isfinite(result.objective)
    assert all(e.seconds >= 0 and e.source for e in events)
    assert [e.seconds for e in events] == sorted(e.seconds for e in events)
    assert run.done and run.events() == []


def test_run_hands_errors_to_result():
    s = load("demo-peaks-4")
    problem = InverseProblem(s.network, np.zeros(s.network.output_size), s.lower, s.upper)
    run = problem.start(time_limit=-1)
    assert list(run) == []
    try:
        run.result(timeout=5)
    except Exception as exc:
        assert "time limit" in str(exc)
    else:
        raise AssertionError("a bad time limit must raise from result()")
