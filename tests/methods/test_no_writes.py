"""Solve methods do not write into the problem: after a solve, ``vars(problem)`` holds the same
keys and the same objects, except the problem's own lazy pieces, built on first use."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib import InverseProblem
from nsmlib.methods import METHODS, SolveClock, SolveOptions
from nsmlib.methods.options import TreeEvent, live_tree
from nsmlib.methods.worst import WorstCaseProblem

LAZY = ("_bounds", "_milp", "_model")
"""What :class:`~nsmlib.InverseProblem` builds itself on first use (``None`` before)."""


def _changes(before: dict, after: dict) -> list[str]:
    """Keys added, removed or rebound, other than lazy pieces built from ``None``."""
    out = sorted(set(before) ^ set(after))
    for key in set(before) & set(after):
        if after[key] is before[key]:
            continue
        if key in LAZY and before[key] is None:
            continue
        out.append(key)
    return out


CASES = {
    "milp": {},
    "bab": {},
    "auto": {},
    "enumeration": {"grid": 6},
    "decomposition": {"select": 1},
}


@pytest.mark.parametrize("method", list(CASES))
def test_a_method_leaves_the_problem_as_it_was(tiny_net, method, solve_options):
    problem = InverseProblem(tiny_net, [0.4], 0, 1, **CASES[method])
    before = dict(vars(problem))
    res = problem.solve(method=method, **solve_options)
    assert res.x is not None
    assert _changes(before, dict(vars(problem))) == []


def test_the_bab_tree_comes_through_the_progress_stream(tiny_net, solve_options):
    """The search's tree reaches ``on_progress`` as one event (not in the result's trace), and
    it is the tree the result carries."""
    events: list = []
    problem = InverseProblem(tiny_net, [0.9], 0, 1)
    res = problem.solve(method="bab", on_progress=events.append, **solve_options)
    trees = [e for e in events if isinstance(e, TreeEvent)]
    assert len(trees) == 1 and trees[0].source == "tree"
    assert live_tree(events) is trees[0].tree is res.tree
    assert not any(isinstance(p, TreeEvent) for p in res.trace)
    assert not hasattr(problem, "live_tree")


@pytest.mark.parametrize("method", ["auto", "bab", "milp"])
def test_a_worst_case_leaves_its_problem_as_it_was(tiny_net, method):
    problem = WorstCaseProblem(tiny_net, np.array([0.5, 0.2]), [0.1], 0.1)
    before = dict(vars(problem))
    options = SolveOptions(time_limit=20.0, threads=1, method=method)
    found = METHODS[method](problem, options, SolveClock(options))
    assert found.status == "optimal" and found.bound >= found.objective - 1e-6
    assert _changes(before, dict(vars(problem))) == []
