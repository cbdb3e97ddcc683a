"""The subset evaluator (:mod:`nsmlib.baselines.selection.evaluator`): the guards say what is
wrong, and a subset without free inputs is certified at once."""

from __future__ import annotations

import numpy as np
import pytest
from selection_problems import problem

from nsmlib.baselines import subset_objective
from nsmlib.errors import InputError


@pytest.mark.parametrize(
    ("subset", "options", "message"),
    [([1, 1], {}, "repeats"), ([7], {}, "outside"), ([1], {"heuristic": "anneal"}, "heuristic")],
)
def test_bad_inputs(subset, options, message):
    net, targets = problem([5, 8, 8, 4], 0)
    with pytest.raises(InputError, match=message):
        subset_objective(net, targets, 0.0, 1.0, subset, **options)


def test_empty_subset_is_certified():
    net, targets = problem([5, 8, 8, 4], 0)
    empty = subset_objective(net, targets, 0.0, 1.0, [], certify=True)
    assert empty.certified and np.all(empty.designs == 0.0)
