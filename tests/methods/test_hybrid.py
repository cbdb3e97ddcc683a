"""The NA + MILP hybrid: adjoint designs handed to HiGHS during the solve, certificates kept."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib import InverseProblem
from nsmlib.methods.hybrid import AdjointStream
from nsmlib.network import random_mlp
from nsmlib.surrogates import load


@pytest.fixture(scope="module")
def peaks():
    s = load("demo-peaks-4")
    x = s.lower + np.array([0.3, 0.6, 0.2, 0.8]) * (s.upper - s.lower)
    return s, s.network.forward(x[None])[0]


@pytest.mark.slow
def test_injected_adjoint_design_becomes_the_incumbent_and_is_certified(peaks):
    """HiGHS alone finds no design within 1 % of this reachable target in 20 s (measured:
    4.5 at 20 s); the hybrid's polished adjoint design is exact, so the gap closes at once.

    ``wait`` makes the injection certain however loaded the machine is: HiGHS starts from the
    adjoint's first design (without it, a busy machine may start the adjoint process only after
    HiGHS has finished)."""
    s, t = peaks
    problem = InverseProblem(s.network, t, s.lower, s.upper, bounds="ibp")
    r = problem.solve(time_limit=60, threads=1, start=None, hybrid={"wait": True})
    assert r.certified and r.objective < 1e-9
    injected = [p for p in r.trace if p.source == "adjoint"]
    assert injected, "no adjoint design reached the solver"
    finite = [p for p in r.trace if np.isfinite(p.incumbent)]
    assert finite[0].source == "adjoint"  # by construction: HiGHS started from it
    first = injected[0]
    assert np.isfinite(first.incumbent)
    before = [p.incumbent for p in r.trace if p.seconds < first.seconds]
    assert all(b > first.incumbent for b in before)  # the curve drops at the injection
    after = [p.incumbent for p in r.trace if p.seconds >= first.seconds]
    assert max(after) <= first.incumbent + 1e-12
    assert r.objective == pytest.approx(
        float(np.abs(s.network.forward(r.x[None])[0] - t).sum()), abs=1e-12
    )


@pytest.mark.slow
def test_hybrid_certifies_the_same_optimum_as_the_milp_alone():
    net = random_mlp([3, 24, 24, 6], seed=4)
    t = net.forward(np.full((1, 3), 0.3))[0] + 0.3  # unreachable: optimum > 0
    alone = InverseProblem(net, t, 0, 1).solve(time_limit=30, threads=1)
    hybrid = InverseProblem(net, t, 0, 1).solve(time_limit=30, threads=1, hybrid=True)
    assert alone.certified and hybrid.certified
    assert hybrid.objective == pytest.approx(alone.objective, rel=2e-4, abs=1e-6)
    assert hybrid.bound <= alone.objective + 1e-6


@pytest.mark.slow
def test_hybrid_respects_grids(peaks):
    s, t = peaks
    problem = InverseProblem(s.network, t, s.lower, s.upper, grid=20, bounds="ibp")
    r = problem.solve(time_limit=20, threads=1, method="milp", start=None, hybrid=True)
    assert problem.space.contains(r.x)


def test_hybrid_refuses_the_pyomo_path(peaks):
    s, t = peaks
    problem = InverseProblem(s.network, t, s.lower, s.upper, bounds="ibp")
    with pytest.raises(Exception, match="path='matrix'"):
        problem.solve(time_limit=5, path="pyomo", hybrid=True)


@pytest.mark.slow
def test_adjoint_stream_sends_polished_designs_and_stops(peaks):
    s, t = peaks
    problem = InverseProblem(s.network, t, s.lower, s.upper)
    import time

    with AdjointStream(s.network, problem.targets, problem.space, {"starts": 20}) as stream:
        deadline = time.time() + 20
        while stream.best is None and time.time() < deadline:
            stream.poll()
            time.sleep(0.05)
    assert stream.best is not None, stream.error
    xs, obj = stream.best
    assert problem.space.contains(xs[0])
    assert obj == pytest.approx(problem.objective_of(xs), abs=1e-12)


@pytest.mark.parametrize("wait", ["soon", -1.0, 0.0, float("nan")])
def test_a_bad_wait_is_refused_before_the_solve(peaks, wait):
    from nsmlib.errors import InputError

    s, t = peaks
    problem = InverseProblem(s.network, t, s.lower, s.upper, bounds="ibp")
    with pytest.raises(InputError, match="hybrid wait"):
        problem.solve(time_limit=5, threads=1, hybrid={"wait": wait})
