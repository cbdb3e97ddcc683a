r"""The branch-and-bound core (:mod:`nsmlib.bab.core`) on a toy search of known optimum.

The toy minimises (or maximises) :math:`f(x) = (x - 0.3)^2 + 0.1 \sin(20 x)` on
:math:`[0, 1]`, whose slope is at most :math:`|2 (x - 0.3)| + 2 \le 3.4 < L = 3.5`; a node is an
interval :math:`[a, b]`, its bound the Lipschitz bound :math:`f(m) \mp L (b - a) / 2` at the
midpoint :math:`m` (never worse than its parent's), its candidate :math:`m`, its children the
two halves::

            [0, 1]
           /      \
      [0, .5]    [.5, 1]
      /    \
    ...    ...

Brute force on a fine grid is the independent check.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from nsmlib.bab.core import (
    BranchAndBound,
    Frontier,
    Incumbent,
    Search,
    StopRule,
    Tolerance,
    Trace,
    stop_status,
)
from nsmlib.result import (
    CERTIFICATE_FIELDS,
    MAXIMISE,
    MINIMISE,
    Certificate,
    InversionResult,
    certificate,
)

L = 3.5
TOL = 1e-4


def f(x):
    return (x - 0.3) ** 2 + 0.1 * np.sin(20 * x)


GRID = np.linspace(0.0, 1.0, 400_001)
BRUTE_MIN, BRUTE_MAX = float(f(GRID).min()), float(f(GRID).max())


class Toy(Search):
    """Lipschitz branch-and-bound on intervals; ``bounded`` counts the hook's calls."""

    def __init__(self, sense: int) -> None:
        self.sense = sense
        self.bounded = 0

    def bound(self, core, nodes):
        self.bounded += len(nodes)
        for a, b, parent in nodes:
            m = 0.5 * (a + b)
            v = float(f(m))
            core.offer(m, v)
            own = v - self.sense * L * (b - a) / 2
            bound = max(own, parent) if self.sense == MINIMISE else min(own, parent)
            core.settle(bound, (a, b))

    def branch(self, core, parents):
        kids = []
        for bound, (a, b) in parents:
            m = 0.5 * (a + b)
            kids += [(a, m, bound), (m, b, bound)]
        return kids


def _run(sense: int, rule: StopRule | None = None, batch: int = 1):
    toy = Toy(sense)
    trace = Trace(sense=sense)
    core = BranchAndBound(
        toy, sense=sense, tol=Tolerance(rel_gap=0.0, abs_gap=TOL), batch=batch, trace=trace
    )
    core.bound_nodes([(0.0, 1.0, -sense * np.inf)])
    core.record()
    reason = core.run(rule)
    return core, toy, core.certificate(reason, seconds=0.0), reason


@pytest.mark.parametrize("batch", [1, 4])
def test_minimum_is_certified_with_gap_zero_and_matches_brute_force(batch):
    core, toy, cert, reason = _run(MINIMISE, batch=batch)
    assert reason == ""
    assert cert.status == "optimal" and cert.certified and cert.gap == 0.0
    assert cert.bound <= BRUTE_MIN + 1e-12  # a valid lower bound
    assert cert.objective == pytest.approx(BRUTE_MIN, abs=TOL)
    assert cert.objective == f(core.incumbent.x)
    assert cert.nodes == core.nodes == toy.bounded  # every node went through the bound hook


def test_maximum_takes_the_sign_and_matches_brute_force():
    core, _, cert, _ = _run(MAXIMISE, batch=2)
    assert cert.status == "optimal" and cert.gap == 0.0
    assert cert.bound >= BRUTE_MAX - 1e-12  # a valid upper bound
    assert cert.objective == pytest.approx(BRUTE_MAX, abs=TOL)
    assert cert.objective == f(core.incumbent.x)
    assert Certificate.gap_of(cert.objective, cert.bound, TOL, MAXIMISE) == 0.0


@pytest.mark.parametrize("sense", [MINIMISE, MAXIMISE])
def test_node_limit_stops_with_best_design_bound_and_gap(sense):
    core, toy, cert, reason = _run(sense, StopRule(max_nodes=15, step_nodes=2))
    assert reason == "node limit"
    assert cert.status == "time_limit" and not cert.certified
    assert cert.nodes <= 15 and cert.nodes == toy.bounded
    assert cert.objective == f(core.incumbent.x)
    brute = BRUTE_MIN if sense == MINIMISE else BRUTE_MAX
    assert sense * cert.bound <= sense * brute + 1e-12  # still a valid bound
    assert sense * cert.objective >= sense * brute - 1e-12
    assert cert.gap == Certificate.gap_of(cert.objective, cert.bound, TOL, sense) > 0.0


def test_stop_event_returns_the_root_design_and_bound():
    stop = threading.Event()
    stop.set()
    core, _, cert, reason = _run(MINIMISE, StopRule(stop=stop))
    assert reason == "stopped"
    assert stop_status(False, reason) == ("interrupted", "stopped from outside")
    assert cert.status == "interrupted" and cert.nodes == 1
    assert core.incumbent.x == 0.5 and cert.objective == f(0.5)
    assert cert.bound == pytest.approx(f(0.5) - L / 2)
    assert cert.gap > 0.0


def test_deadline_in_the_past_stops_at_once():
    _, _, cert, reason = _run(MINIMISE, StopRule(deadline=0.0))
    assert reason == "time limit" and cert.status == "time_limit" and cert.nodes == 1


@pytest.mark.parametrize("sense", [MINIMISE, MAXIMISE])
def test_trace_records_only_improvements(sense):
    core, _, _, _ = _run(sense)
    inc = np.array([p.incumbent for p in core.trace.points])
    bnd = np.array([p.bound for p in core.trace.points])
    assert len(inc) >= 2
    assert np.all(sense * np.diff(inc) <= 0.0) and np.all(sense * np.diff(bnd) >= 0.0)
    assert all(p.source == "bab" for p in core.trace.points)


def test_frontier_serves_the_most_promising_first_by_sense():
    lo, hi = Frontier(MINIMISE), Frontier(MAXIMISE)
    for b, name in [(2.0, "b"), (1.0, "a"), (3.0, "c"), (1.0, "a2")]:
        lo.push(b, name)
        hi.push(b, name)
    assert lo.best() == 1.0 and hi.best() == 3.0
    assert [lo.pop()[1] for _ in range(4)] == ["a", "a2", "b", "c"]  # ties: first pushed
    assert [hi.pop()[1] for _ in range(4)] == ["c", "b", "a", "a2"]
    assert lo.best() == np.inf and hi.best() == -np.inf and not lo


def test_tolerance_and_incumbent():
    tol = Tolerance(rel_gap=1e-2, abs_gap=1e-6)
    assert tol(np.inf) == 1e-6 and tol(10.0) == pytest.approx(0.1) and tol(0.0) == 1e-6
    inc = Incumbent(MAXIMISE)
    assert inc.value == -np.inf and not inc.found
    assert inc.improves(-5.0) and not Incumbent(MINIMISE).improves(np.inf)
    inc.take("x", 2.0, "toy")
    assert inc.found and not inc.improves(2.0) and inc.improves(2.5) and not inc.improves(2.5, 1)
    with pytest.raises(ValueError):
        Incumbent(0)


def test_certificate_base_keeps_the_positional_order_of_its_subclasses():
    res = InversionResult("error", None, None, np.inf, -np.inf, np.inf, 0.0, 0, [])
    assert isinstance(res, Certificate) and res.binaries == 0 and res.nodes == 0
    assert res.x is None and res.seconds == 0.0 and not res.certified
    names = [fl.name for fl in dataclasses.fields(InversionResult)]
    assert names[:9] == [
        "status", "x", "prediction", "objective", "bound", "gap", "seconds", "binaries",
        "unstable",
    ]  # fmt: skip
    assert set(CERTIFICATE_FIELDS) <= set(names)
    assert res.certificate_dict()["objective"] is None

    with pytest.raises(TypeError, match="restate"):

        @certificate
        class Missing(Certificate):
            status: str


def test_branch_and_bound_takes_its_settings_as_one_object():
    from nsmlib.bab import BabSettings, branch_and_bound
    from nsmlib.design import DesignSpace
    from nsmlib.errors import InputError
    from nsmlib.network import random_mlp

    net = random_mlp([3, 8, 2], seed=0)
    t = net.forward(np.full(3, 0.4)) + 0.05
    space = DesignSpace.create(3, 0.0, 1.0)
    kw = dict(time_limit=1e4, max_nodes=30, batch=4, samples=16)
    by_keywords = branch_and_bound(net, t, space, **kw)
    by_settings = branch_and_bound(net, t, space, settings=BabSettings(**kw))
    for name in CERTIFICATE_FIELDS[1:4] + ("nodes",):
        assert getattr(by_settings, name) == getattr(by_keywords, name)
    assert by_settings.status == by_keywords.status
    with pytest.raises(InputError, match="not both"):
        branch_and_bound(net, t, space, batch=8, settings=BabSettings())
    with pytest.raises(InputError, match="split"):
        branch_and_bound(net, t, space, settings=BabSettings(split="sideways"))
