"""The package :mod:`nsmlib.baselines.selection` re-exports its modules' public names, and
:mod:`nsmlib.baselines` keeps its names."""

from __future__ import annotations

import pytest

import nsmlib.baselines as baselines
from nsmlib.baselines import selection
from nsmlib.baselines.selection import brute_force, evaluator, genetic, search

MODULES = {
    evaluator: [
        "GRID_POINT_LIMIT",
        "HEURISTICS",
        "Subset",
        "SubsetEvaluation",
        "SubsetEvaluator",
        "subset_objective",
    ],
    search: ["SelectionResult"],
    brute_force: ["SUBSET_LIMIT", "brute_force_selection", "count_subsets"],
    genetic: ["genetic_selection"],
}

BASELINES = [
    "HEURISTICS",
    "SUBSET_LIMIT",
    "SelectionResult",
    "SubsetEvaluation",
    "SubsetEvaluator",
    "brute_force_selection",
    "count_subsets",
    "genetic_selection",
    "subset_objective",
]
"""What :mod:`nsmlib.baselines` exported from the selection module before it was a package."""


@pytest.mark.parametrize("module", list(MODULES), ids=lambda m: m.__name__)
def test_every_public_name_is_reexported(module) -> None:
    for name in MODULES[module]:
        assert getattr(selection, name) is getattr(module, name), name


def test_all_and_the_baselines_api() -> None:
    assert sorted(selection.__all__) == sorted(n for names in MODULES.values() for n in names)
    assert set(BASELINES) <= set(baselines.__all__)
    for name in BASELINES:
        assert getattr(baselines, name) is getattr(selection, name), name
