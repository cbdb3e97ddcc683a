"""Brute-force selection (:mod:`nsmlib.baselines.selection.brute_force`): it agrees with the
shared-selection MILP, pruning keeps the certificate, the cache is reused, the guards say what
is wrong."""

from __future__ import annotations

import numpy as np
import pytest
from selection_problems import EXACT, problem

from nsmlib import invert, random_mlp
from nsmlib.baselines import SubsetEvaluator, brute_force_selection, count_subsets, subset_objective
from nsmlib.errors import InputError


@pytest.mark.parametrize("seed", [0])
def test_certified_brute_force_equals_the_selection_milp(seed):
    net, targets = problem([5, 8, 8, 4], seed)
    milp = invert(net, targets, 0.0, 1.0, select=2, **EXACT)
    assert milp.certified
    bf = brute_force_selection(net, targets, 0.0, 1.0, 2, certify=True, progress=False, **EXACT)
    assert bf.certified and bf.gap <= 1e-6
    assert bf.objective == pytest.approx(milp.objective, abs=1e-6)
    assert bf.bound <= bf.objective + 1e-9
    assert len(bf.evaluated) == count_subsets(5, 2) == 10
    assert all(e.bound >= bf.objective - 1e-6 for e in bf.evaluated.values())
    # the MILP's own selection, re-solved on its subset, gives the MILP's objective
    again = subset_objective(net, targets, 0.0, 1.0, milp.selected, certify=True, **EXACT)
    assert again.certified
    assert again.objective == pytest.approx(milp.objective, abs=1e-6)
    assert again.designs.shape == (3, 5)
    off = np.setdiff1d(np.arange(5), milp.selected)
    assert np.all(again.designs[:, off] == 0.0)


def test_pruning_keeps_the_certificate():
    net, targets = problem([5, 8, 8, 4], 2, k=2)
    pruned = brute_force_selection(net, targets, 0.0, 1.0, 2, certify=True, progress=False, **EXACT)
    full = brute_force_selection(
        net, targets, 0.0, 1.0, 2, certify=True, prune=False, progress=False, **EXACT
    )
    assert pruned.certified and full.certified
    assert pruned.objective == pytest.approx(full.objective, abs=1e-6)
    assert any(e.status == "pruned" for e in pruned.evaluated.values())
    assert all(e.status == "optimal" for e in full.evaluated.values())
    # a pruned subset's bound is above the winner's objective (less the tolerance)
    for e in pruned.evaluated.values():
        assert e.bound >= pruned.objective - 1e-6
        assert full.evaluated[e.subset].objective >= pruned.objective - 1e-6


def test_boxes_without_zero_enumerate_smaller_subsets():
    # with lower > 0 an input is either off (0) or in [0.3, 1]: fewer than D inputs may be best
    net, targets = problem([4, 6, 6, 3], 4, used=(0,), k=2)
    milp = invert(net, targets, 0.3, 1.0, select=2, **EXACT)
    bf = brute_force_selection(net, targets, 0.3, 1.0, 2, certify=True, progress=False, **EXACT)
    assert set(bf.evaluated) == {(), (0,), (1,), (2,), (3,)} | {
        (a, b) for a in range(4) for b in range(a + 1, 4)
    }
    assert bf.certified and bf.objective == pytest.approx(milp.objective, abs=1e-6)
    with pytest.raises(InputError, match="11 subsets of sizes 0..2 of 4 candidates"):
        brute_force_selection(net, targets, 0.3, 1.0, 2, limit=5, progress=False)


def test_heuristic_brute_force_table_and_cache():
    net, targets = problem([5, 8, 8, 4], 0)
    cache: dict = {}
    ev = SubsetEvaluator(net, targets, 0.0, 1.0, heuristic="grid", cache=cache)
    bf = brute_force_selection(net, targets, 0.0, 1.0, 2, progress=False, evaluator=ev)
    assert bf.evaluations == 10 and len(cache) == 10 and not np.isfinite(bf.bound)
    table = bf.table()
    assert table[0].subset == bf.subset and table[0].objective == bf.objective
    assert [e.objective for e in table] == sorted(e.objective for e in table)
    assert [t[0] for t in bf.trace] == list(range(1, 11))
    # the designs are feasible for the subset and their objective is re-simulated
    assert np.all(bf.designs[:, np.setdiff1d(np.arange(5), bf.subset)] == 0.0)
    assert bf.objective == pytest.approx(np.abs(net.forward(bf.designs) - targets).sum())
    # a second search on the same evaluator runs no inversion
    again = brute_force_selection(net, targets, 0.0, 1.0, 2, progress=False, evaluator=ev)
    assert again.evaluations == 0 and again.subset == bf.subset
    # the gradient heuristic finds the same objective on the best subset (to polishing)
    grad = subset_objective(net, targets, 0.0, 1.0, bf.subset)
    assert grad.method == "gradient" and grad.objective <= bf.objective + 1e-3


def test_limit_names_the_number_of_subsets():
    net = random_mlp([44, 4, 3], seed=0)
    t = np.zeros(3)
    with pytest.raises(InputError, match=r"C\(44, 4\) = 135751 subsets exceeds the limit of 5000"):
        brute_force_selection(net, t, 0.0, 1.0, 4, progress=False)
    with pytest.raises(InputError, match="946 subsets"):
        brute_force_selection(net, t, 0.0, 1.0, 2, limit=100, progress=False)


def test_bad_select():
    net, targets = problem([5, 8, 8, 4], 0)
    with pytest.raises(InputError, match="select"):
        brute_force_selection(net, targets, 0.0, 1.0, 0, progress=False)
