"""The validation layer shared by the command line and the Python API."""

from __future__ import annotations

import numpy as np
import pytest

import nsmlib
from nsmlib import validate
from nsmlib.design import DesignSpace
from nsmlib.errors import InputError


@pytest.mark.parametrize(
    "check, value, words",
    [
        (validate.time_limit, float("nan"), "NaN"),
        (validate.time_limit, float("inf"), "positive, finite"),
        (validate.time_limit, 0, "positive, finite"),
        (validate.gap, 1.0, "[0, 1)"),
        (validate.gap, -0.1, "[0, 1)"),
        (lambda v: validate.threads(v), 0, "at least 1"),
        (lambda v: validate.threads(v), 2.5, "whole number"),
        (lambda v: validate.count(v, "jobs"), 0, "at least 1"),
        (lambda v: validate.positive(v, "eps"), 0.0, "positive"),
        (lambda v: validate.select(v, 3), 4, "between 1 and the 3 inputs"),
        (lambda v: validate.select(v, 3), 0, "between 1 and the 3 inputs"),
        (lambda v: validate.grid_steps([v]), 1e12, "over the limit"),
        (lambda v: validate.grid_steps([v]), -1, "non-negative whole"),
        (validate.time_limit, True, "a number"),
    ],
)
def test_each_check_names_the_rule(check, value, words):
    with pytest.raises(InputError, match=words.replace("[", r"\[").replace(")", r"\)")):
        check(value)


def test_threads_are_capped_at_the_cores():
    n = validate.cores()
    assert validate.threads(n) == (n, "")
    capped, note = validate.threads(n + 100)
    assert capped == n and f"capped at {n}" in note


def test_a_huge_grid_is_refused_before_anything_is_allocated():
    with pytest.raises(InputError, match="1e\\+12 steps"):
        DesignSpace.create(4, 0, 1, grid=1e12)


def test_the_api_takes_a_shipped_surrogates_name():
    from nsmlib import surrogates

    s = surrogates.load("demo-peaks-2")
    x = s.lower + 0.4 * (s.upper - s.lower)
    t = s.network.forward(x)
    r = nsmlib.invert("demo-peaks-2", t, s.lower, s.upper, time_limit=20, threads=1)
    assert r.certified and r.objective < 1e-6
    p = nsmlib.InverseProblem("demo-peaks-2", t, s.lower, s.upper)
    np.testing.assert_array_equal(p.network.layers[0].weight, s.network.layers[0].weight)
    with pytest.raises(InputError, match="neither a model file"):
        nsmlib.read_network("no-such-surrogate")
