"""The result of a selection search (:mod:`nsmlib.baselines.selection.search`): its summary and
the plots built from it."""

from __future__ import annotations

import numpy as np
from selection_problems import problem

from nsmlib import invert
from nsmlib.baselines import brute_force_selection, genetic_selection


def test_plots_build():
    from nsmlib.plots import selection as sp

    net, targets = problem([5, 8, 8, 4], 0)
    opts = dict(heuristic="grid", progress=False)
    bf = brute_force_selection(net, targets, 0.0, 1.0, 2, **opts)
    ga = genetic_selection(net, targets, 0.0, 1.0, 2, population=4, generations=3, **opts)
    milp = invert(net, targets, 0.0, 1.0, select=2, time_limit=5.0, threads=1)
    fig = sp.time_vs_objective({"brute force": bf, "genetic": ga}, milp=milp)
    assert len(fig.data) >= 4
    names = [f"in {i}" for i in range(5)]
    assert len(sp.pair_objectives(bf, names, truth=(1, 3)).data) >= 1
    rgb = np.random.default_rng(0).random((4, 5, 3))
    assert len(sp.image_comparison({"a": rgb, "b": rgb}, delta_e=rgb[..., 0]).data) == 3


def test_summary_objectives_and_certificate():
    from nsmlib.baselines import SelectionResult, SubsetEvaluation

    # positional fields, in the order they always had
    e = SubsetEvaluation((0, 2), 0.5, None, 0.1, "milp", 0.5, 0.0, "optimal")
    worse = SubsetEvaluation((1, 2), 0.75, None, 0.1, "gradient")
    r = SelectionResult("brute force", (0, 2), 0.5, None, 1.5, 2, 0.4, 0.2, "time_limit")
    r.evaluated = {(1, 2): worse, (0, 2): e}
    assert e.certified and not worse.certified and not r.certified
    assert SelectionResult("genetic", (0,), 1.0, None, 0.0, 0, status="optimal").certified
    assert [x.subset for x in r.table()] == [(0, 2), (1, 2)]
    assert r.objectives() == {(1, 2): 0.75, (0, 2): 0.5}
    assert r.summary(["a", "b", "c"]) == (
        "brute force: {a, c} objective 0.5, bound 0.4, gap 0.2 (time_limit), 2 evaluations, 1.5 s"
    )
    r.bound = -np.inf
    assert r.summary() == "brute force: {(0, 2)} objective 0.5, 2 evaluations, 1.5 s"
