"""The genetic algorithm (:mod:`nsmlib.baselines.selection.genetic`): it finds the brute-force
optimum deterministically, within the candidates, and refuses bad settings."""

from __future__ import annotations

import numpy as np
import pytest
from selection_problems import problem

from nsmlib.baselines import brute_force_selection, count_subsets, genetic_selection
from nsmlib.errors import InputError


def test_genetic_algorithm_finds_the_optimum_and_is_deterministic():
    net, targets = problem([9, 8, 8, 4], 3, used=(2, 6))
    opts = dict(heuristic="grid", grid_steps=20, progress=False)
    bf = brute_force_selection(net, targets, 0.0, 1.0, 2, **opts)
    runs = [
        genetic_selection(net, targets, 0.0, 1.0, 2, population=6, generations=15, seed=7, **opts)
        for _ in range(2)
    ]
    ga = runs[0]
    assert ga.subset == bf.subset
    assert ga.objective == pytest.approx(bf.objective, abs=1e-9)
    assert ga.evaluations <= count_subsets(9, 2)
    assert len(ga.history) >= 2 and np.all(np.diff(ga.history) <= 0)
    assert ga.history[-1] == ga.objective
    assert all(len(s) == 2 == len(set(s)) for s in ga.evaluated)
    assert runs[1].history == ga.history and runs[1].trace[-1][0] == ga.trace[-1][0]
    assert list(runs[1].evaluated) == list(ga.evaluated)
    other = genetic_selection(
        net, targets, 0.0, 1.0, 2, population=6, generations=1, seed=8, **opts
    )
    assert list(other.evaluated) != list(ga.evaluated)[: len(other.evaluated)]


def test_candidates_restrict_the_search():
    net, targets = problem([5, 8, 8, 4], 0)
    bf = brute_force_selection(
        net, targets, 0.0, 1.0, 2, candidates=[0, 2, 4], heuristic="grid", progress=False
    )
    assert set(bf.evaluated) == {(0, 2), (0, 4), (2, 4)}
    ga = genetic_selection(
        net, targets, 0.0, 1.0, 2, candidates=[0, 2, 4], heuristic="grid", progress=False
    )
    assert set(ga.evaluated) <= {(0, 2), (0, 4), (2, 4)} and ga.subset == bf.subset


def test_bad_population():
    net, targets = problem([5, 8, 8, 4], 0)
    with pytest.raises(InputError, match="population"):
        genetic_selection(net, targets, 0.0, 1.0, 2, population=1, progress=False)
