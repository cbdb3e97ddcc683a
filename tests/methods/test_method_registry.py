"""The solve-method registry: every method checks itself, ``auto``'s rule, overrides."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib import InverseProblem
from nsmlib.errors import InputError
from nsmlib.methods import METHODS, SolveOptions, choose
from nsmlib.methods.answer import answer, forward_error
from nsmlib.network import random_mlp
from nsmlib.result import ABS_GAP


@pytest.fixture(scope="module")
def net():
    return random_mlp([2, 6, 5, 3], seed=5)


def _reachable(net, x=(0.3, 0.7)):
    return net.forward(np.array([x]))[0]


@pytest.mark.parametrize("method", ["milp", "bab", "enumeration", "auto"])
@pytest.mark.parametrize("reachable", [True, False])
def test_exact_methods_report_a_tiny_forward_error(net, method, reachable, solve_options):
    t = _reachable(net) + (0.0 if reachable else 0.4)
    grid = 8 if method == "enumeration" else None
    r = InverseProblem(net, t, 0, 1, grid=grid).solve(method=method, **solve_options)
    assert r.certified and r.method.startswith(method if method != "auto" else "")
    assert r.forward_error is not None and 0.0 <= r.forward_error < 1e-6
    assert r.to_dict()["forward_error"] == pytest.approx(r.forward_error)


def test_forward_error_sees_outputs_that_are_not_the_networks(net):
    x = np.array([[0.2, 0.9]])
    assert forward_error(net, x) < 1e-12  # the linear piece agrees with the forward pass
    wrong = net.forward(x) + np.array([[0.0, 0.25, 0.0]])
    assert forward_error(net, x, wrong) == pytest.approx(0.25)


def test_milp_forward_error_is_the_milps_own_outputs(net, solve_options):
    """With polishing and the start off, the answer is the MILP's own design, and the error is
    that of its y columns: round-off of the order of HiGHS's feasibility tolerance."""
    t = _reachable(net) + 0.3
    r = InverseProblem(net, t, 0, 1).solve(
        method="milp", start=None, do_polish=False, **solve_options
    )
    assert r.certified and r.forward_error < 1e-6


@pytest.mark.parametrize(
    "constraints, expected",
    [
        ({}, "bab"),
        ({"grid": 4}, "enumeration"),
        ({"select": 1}, "decomposition"),
        ({"total": 1.0}, "bab"),
        ({"A_ub": [[1.0, 1.0]], "b_ub": [1.5]}, "bab"),
    ],
)
def test_auto_rule(net, constraints, expected):
    p = InverseProblem(net, _reachable(net), 0, 1, **constraints)
    assert choose(p, SolveOptions()) == expected


@pytest.mark.parametrize(
    "n_inputs, constraints, expected",
    [
        (30, {"select": 5}, "milp"),  # C(30, 5) = 142 506 subsets > DECOMPOSITION_MAX_SUBSETS
        (10, {"select": 9}, "milp"),  # a subset's problem has 9 > BAB_MAX_INPUTS free inputs
        (10, {"select": 2}, "decomposition"),  # 45 subsets of 2 free inputs
        (9, {"total": 1.0}, "bab"),  # the total eliminates one: 8 free inputs
        (10, {"total": 1.0}, "milp"),  # 9 continuous free inputs > BAB_MAX_INPUTS
        (10, {"total": 1.0, "grid": 4}, "bab"),  # 9 grid inputs <= BAB_MAX_GRID_INPUTS
        (14, {"total": 1.0, "grid": 4}, "milp"),  # 13 grid inputs > BAB_MAX_GRID_INPUTS
    ],
)
def test_auto_rule_limits_on_wide_nets(n_inputs, constraints, expected):
    wide = random_mlp([n_inputs, 6, 2], seed=1)
    p = InverseProblem(wide, np.zeros(2), 0, 1, **constraints)
    assert choose(p, SolveOptions()) == expected


def test_auto_takes_the_milp_beyond_eight_inputs_with_a_model_or_the_hybrid():
    wide = random_mlp([9, 6, 2], seed=1)
    t = np.zeros(2)
    assert choose(InverseProblem(wide, t, 0, 1), SolveOptions()) == "milp"
    small = random_mlp([2, 6, 2], seed=1)
    assert choose(InverseProblem(small, t, 0, 1), SolveOptions(hybrid=True)) == "milp"
    touched = InverseProblem(small, t, 0, 1)
    touched.model  # noqa: B018
    assert choose(touched, SolveOptions()) == "milp"


def test_registry_entries_can_be_added_per_problem(net, solve_options):
    calls = []

    def centre(problem, options, clock):
        calls.append(options.time_limit)
        xs = np.full((1, problem.space.n), 0.5)
        return answer(problem, clock, "heuristic", xs, 0.0, "centre", binaries=0, unstable=[])

    t = _reachable(net)
    r = InverseProblem(net, t, 0, 1, methods={"centre": centre}).solve(
        method="centre", **solve_options
    )
    assert calls == [solve_options["time_limit"]] and r.method == "centre"
    np.testing.assert_allclose(r.prediction, net.forward(np.full(2, 0.5)))
    assert "centre" not in METHODS  # the shared registry is untouched


@pytest.mark.parametrize("limit", [0, -1, float("nan"), float("inf"), "abc"])
def test_options_refuse_bad_time_limits(limit):
    with pytest.raises(InputError, match="time limit"):
        SolveOptions(time_limit=limit)


def test_unknown_method_names_the_choices(net, solve_options):
    with pytest.raises(InputError, match="milp"):
        InverseProblem(net, _reachable(net), 0, 1).solve(method="simplex", **solve_options)


def test_abs_gap_default_is_shared():
    assert SolveOptions().abs_gap == ABS_GAP
