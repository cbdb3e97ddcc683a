"""The method ``decomposition`` (:mod:`nsmlib.methods.decomposition`) against independent answers.

Its certified optimum is compared with the certified brute force over every subset
(:func:`nsmlib.baselines.selection.brute_force_selection`, one MILP per subset), with the
shared-selection MILP, and on a fully gridded space with the enumeration of every grid point;
every design is checked against the space and re-simulated.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from nsmlib import InverseProblem, invert, random_mlp
from nsmlib.baselines.selection import brute_force_selection
from nsmlib.design import DesignSpace
from nsmlib.errors import InputError
from nsmlib.methods import METHODS, SolveOptions, choose
from nsmlib.methods.decomposition import DECOMPOSITION_MAX_SUBSETS
from nsmlib.methods.subsets import candidate_subsets, count_subsets

EXACT = {"mip_gap": 1e-9, "time_limit": 30.0, "threads": 1}
"""Exact solves: a tiny gap, a limit that covers a loaded machine."""


def _problem(sizes, seed, k, used=(1, 3), noise=0.05):
    """A seeded net and ``k`` targets near designs that use only the inputs ``used``."""
    net = random_mlp(sizes, seed=seed)
    rng = np.random.default_rng(seed)
    x = np.zeros((k, sizes[0]))
    x[:, list(used)] = rng.random((k, len(used)))
    return net, net.forward(x) + noise * rng.standard_normal((k, sizes[-1]))


def _check_designs(res, net, targets, space):
    """At most D non-zeros per row and together, inside the space, objective re-simulated."""
    xs = np.atleast_2d(res.x)
    assert xs.shape == (len(targets), net.input_size)
    assert np.count_nonzero((np.abs(xs) > 1e-9).any(axis=0)) <= space.select
    assert all(space.contains(x) for x in xs)
    again = float(np.abs(net.forward(xs) - targets).sum())
    assert res.objective == pytest.approx(again, rel=1e-12, abs=1e-12)
    assert res.bound <= res.objective + 1e-9
    assert res.forward_error is not None and res.forward_error < 1e-9


@pytest.mark.parametrize(
    ("sizes", "seed", "k"),
    [([5, 12, 8, 4], 0, 1), ([5, 12, 8, 4], 1, 2), ([6, 8, 8, 3], 2, 3)],
)
def test_certified_optimum_equals_brute_force_and_the_milp(sizes, seed, k):
    net, T = _problem(sizes, seed, k)
    res = invert(net, T, 0, 1, select=2, method="decomposition", **EXACT)
    assert res.status == "optimal" and res.method == "decomposition", res.message
    brute = brute_force_selection(net, T, 0, 1, 2, certify=True, progress=False, mip_gap=1e-9)
    milp = invert(net, T, 0, 1, select=2, method="milp", **EXACT)
    assert brute.certified and milp.certified
    assert res.objective == pytest.approx(brute.objective, rel=1e-6, abs=1e-8)
    assert res.objective == pytest.approx(milp.objective, rel=1e-6, abs=1e-8)
    _check_designs(res, net, T, DesignSpace.create(sizes[0], 0, 1, select=2))
    assert f"{count_subsets(DesignSpace.create(sizes[0], 0, 1, select=2))} subsets" in res.message


@pytest.mark.parametrize(
    "design",
    [
        {"lower": [0.2, 0, 0, 0, 0], "upper": 1.0},  # 0 outside input 0's box: sizes 0..2
        {"lower": 0.0, "upper": 1.0, "fixed": {3: 0.4}},  # input 3 in every subset
        {"lower": 0.0, "upper": 1.0, "fixed": {1: 0.0}},  # input 1 in none
    ],
    ids=["zero-outside-box", "fixed-non-zero", "fixed-zero"],
)
def test_boxes_without_zero_and_fixed_inputs_equal_the_milp(design):
    net, T = _problem([5, 12, 8, 4], 3, 2, used=(0, 3))
    design = dict(design)
    lo, up = design.pop("lower"), design.pop("upper")
    res = invert(net, T, lo, up, select=2, method="decomposition", **design, **EXACT)
    milp = invert(net, T, lo, up, select=2, method="milp", **design, **EXACT)
    assert res.status == "optimal" and milp.certified, res.message
    assert res.objective == pytest.approx(milp.objective, rel=1e-6, abs=1e-8)
    _check_designs(res, net, T, DesignSpace.create(5, lo, up, select=2, **design))


def test_subsets_follow_the_space():
    both = DesignSpace.create(5, 0, 1, select=2)
    assert count_subsets(both) == 10 and all(len(s) == 2 for s in candidate_subsets(both))
    no_zero = DesignSpace.create(5, [0.2, 0, 0, 0, 0], 1, select=2)
    assert count_subsets(no_zero) == 1 + 5 + 10  # every size 0..2
    fixed = DesignSpace.create(5, 0, 1, select=2, fixed={3: 0.4, 1: 0.0})
    subsets = candidate_subsets(fixed)
    assert len(subsets) == 3 and all(3 in s and 1 not in s for s in subsets)
    off_grid = DesignSpace.create(4, -0.25, 1, select=1, grid=2)  # 0 is not a grid point
    assert count_subsets(off_grid) == 1 + 4


def test_grid_equals_enumeration():
    net, T = _problem([4, 10, 8, 3], 5, 2)
    res = invert(net, T, 0, 1, select=2, grid=6, method="decomposition", **EXACT)
    exact = invert(net, T, 0, 1, select=2, grid=6, method="enumeration", **EXACT)
    assert res.status == "optimal", res.message
    assert res.objective == pytest.approx(exact.objective, rel=1e-9, abs=1e-12)
    _check_designs(res, net, T, DesignSpace.create(4, 0, 1, select=2, grid=6))


def test_a_fixed_total_is_passed_on_or_answered_by_the_milp():
    net, T = _problem([5, 10, 8, 3], 6, 1)
    res = invert(net, T, 0, 1, select=2, total=0.8, method="decomposition", **EXACT)
    milp = invert(net, T, 0, 1, select=2, total=0.8, method="milp", **EXACT)
    assert res.certified and milp.certified, res.message
    assert res.objective == pytest.approx(milp.objective, rel=1e-6, abs=1e-8)
    if res.method == "milp":  # the branch-and-bound refused the total
        assert "the MILP answered" in res.message
    _check_designs(res, net, T, DesignSpace.create(5, 0, 1, select=2, total=0.8))


@pytest.fixture(scope="module")
def hard():
    """Three of twelve inputs: the root bounds prune nothing, the time limit stops it."""
    net, T = _problem([12, 32, 32, 8], 4, 2, used=(2, 5, 7), noise=0.1)
    return net, T


def test_a_tiny_time_limit_returns_a_design_a_bound_and_a_gap(hard):
    net, T = hard
    points = []
    res = invert(
        net, T, 0, 1, select=3, method="decomposition", time_limit=0.5, threads=1,
        on_progress=points.append,
    )  # fmt: skip
    assert res.status in ("time_limit", "optimal")
    assert res.x is not None and np.isfinite(res.bound) and np.isfinite(res.gap)
    assert 0.0 <= res.bound <= res.objective
    assert res.seconds < 5.0
    _check_designs(res, net, T, DesignSpace.create(12, 0, 1, select=3))
    assert points and min(p.incumbent for p in points) == pytest.approx(res.objective)
    if res.status == "time_limit":
        assert res.gap > 0 and "left open" in res.message


def test_stop_keeps_the_best_design(hard):
    net, T = hard
    stop = threading.Event()
    stop.set()
    res = invert(net, T, 0, 1, select=3, method="decomposition", stop=stop, **EXACT)
    assert res.status in ("interrupted", "optimal") and res.x is not None
    assert res.bound <= res.objective


def test_errors():
    net, T = _problem([5, 12, 8, 4], 0, 1)
    with pytest.raises(InputError, match="between 1 and the 5 inputs"):
        invert(net, T, 0, 1, select=6, method="decomposition", **EXACT)
    with pytest.raises(InputError, match="needs a selection limit"):
        invert(net, T, 0, 1, method="decomposition", **EXACT)


def test_registered():
    assert "decomposition" in METHODS


@pytest.mark.parametrize(
    ("n", "constraints", "options", "expected"),
    [
        (5, {"select": 2}, {}, "decomposition"),
        (44, {"select": 2}, {}, "decomposition"),  # 946 subsets of 2 free inputs
        (12, {"select": 8}, {}, "decomposition"),  # 495 subsets of 8 free inputs
        (12, {"select": 9}, {}, "milp"),  # 9 free inputs per subset
        (30, {"select": 5}, {}, "milp"),  # C(30, 5) = 142506 subsets
        (5, {"select": 2}, {"hybrid": True}, "milp"),
        (3, {"select": 2, "grid": 4}, {}, "enumeration"),  # rule 1 comes first
        (3, {}, {}, "bab"),  # no selection: unchanged
    ],
)
def test_auto_rule(n, constraints, options, expected):
    net = random_mlp([n, 4, 2], seed=0)
    p = InverseProblem(net, np.zeros(2), 0, 1, **constraints)
    assert choose(p, SolveOptions(**options)) == expected
    if expected == "milp" and "select" in constraints and not options:
        assert count_subsets(p.space) > DECOMPOSITION_MAX_SUBSETS or constraints["select"] > 8


def test_auto_skips_a_touched_model():
    net = random_mlp([5, 4, 2], seed=0)
    p = InverseProblem(net, np.zeros(2), 0, 1, select=2)
    p.model  # noqa: B018
    assert choose(p, SolveOptions()) == "milp"


def test_auto_runs_the_decomposition():
    net, T = _problem([5, 12, 8, 4], 1, 2)
    res = invert(net, T, 0, 1, select=2, **EXACT)
    assert res.method == "decomposition" and res.certified
