"""Figures of linear regions (:mod:`nsmlib.plots.regions`): every figure builds and draws the
pieces, regions, bounds and matrix that :mod:`nsmlib.analysis.regions` computes."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from nsmlib.analysis import regions as ar
from nsmlib.bounds import compute_bounds
from nsmlib.formulation.matrix import build_milp
from nsmlib.network import mlp, random_mlp
from nsmlib.plots import regions as rg


def abs_net():
    """1 -> [2, 1] -> 1: ``F = relu(|x| - 0.5)``, four pieces on [-1, 1] (as in
    ``tests/analysis/test_regions.py``)."""
    return mlp(
        [np.array([[1.0], [-1.0]]), np.array([[1.0, 1.0]]), np.array([[1.0]])],
        [np.zeros(2), np.array([-0.5]), np.zeros(1)],
        name="abs",
    )


# -- 1-D -------------------------------------------------------------------------------------
def test_plot_network_1d_draws_one_trace_per_piece():
    fig = rg.plot_network_1d(abs_net(), -1.0, 1.0)
    assert isinstance(fig, go.Figure)
    pieces = [t for t in fig.data if (t.name or "").startswith("piece ")]
    assert len(pieces) == 4
    assert "4 linear pieces" in fig.layout.title.text
    (marks,) = [t for t in fig.data if t.name == "breakpoints"]
    assert np.allclose(marks.x, [-0.5, 0.0, 0.5])
    bare = rg.plot_network_1d(abs_net(), -1.0, 1.0, preactivations=False)
    assert not any((t.name or "").startswith("a[") for t in bare.data)


# -- 2-D -------------------------------------------------------------------------------------
def test_two_d_figures_build():
    net = random_mlp([2, 6, 6, 3], seed=0)
    grid = ar.region_grid(net, -1.0, 1.0, resolution=40)
    fig = rg.plot_regions_2d(grid)
    assert isinstance(fig, go.Figure) and len(fig.data) == 2
    assert str(grid.num_regions) in fig.layout.title.text
    assert np.asarray(fig.data[0].z).shape == (40, 40)
    assert len(rg.plot_regions_2d(grid, boundaries=False).data) == 1
    t = net.forward([0.2, -0.3]) + 0.1
    obj_fig = rg.plot_objective_2d(grid, t)
    assert [d.type for d in obj_fig.data] == ["heatmap", "heatmap", "contour"]
    n = len(obj_fig.data)
    rg.add_designs(obj_fig, {"a": [0.2, -0.3], "b": np.array([0.0, 0.0])})
    assert [d.name for d in obj_fig.data[n:]] == ["a", "b"]
    assert len(rg.plot_objective_2d(grid, t, cap_quantile=None).data) == 3


# -- bounds and the MILP ---------------------------------------------------------------------
def test_stability_bars_count_every_neuron():
    net = random_mlp([2, 8, 8, 3], seed=0)
    bounds = {m: compute_bounds(net, -1.0, 1.0, method=m) for m in ("ibp", "lp")}
    fig = rg.plot_stability(bounds)
    assert [d.name for d in fig.data] == ["active", "inactive", "unstable"]
    totals = np.sum([np.asarray(d.y) for d in fig.data], axis=0)
    assert totals.tolist() == [8, 8, 8, 8]
    unstable = np.asarray(fig.data[2].y)
    assert (
        unstable.tolist() == bounds["ibp"].unstable_per_layer() + bounds["lp"].unstable_per_layer()
    )
    assert len(rg.plot_stability(bounds["lp"]).data) == 3


def test_neuron_bounds_contain_the_sampled_range():
    net = random_mlp([2, 5, 4, 2], seed=1)
    bounds = {m: compute_bounds(net, -1.0, 1.0, method=m) for m in ("ibp", "lp")}
    X = np.random.default_rng(0).uniform(-1, 1, size=(2000, 2))
    fig = rg.plot_neuron_bounds(bounds, net, X)
    assert len(fig.data) == 3 and len(fig.data[0].x) == 9
    sampled = fig.data[2]
    s_lo, s_up = np.asarray(sampled.base), np.asarray(sampled.base) + np.asarray(sampled.y)
    for bar in fig.data[:2]:
        lo, up = np.asarray(bar.base), np.asarray(bar.base) + np.asarray(bar.y)
        assert np.all(lo <= s_lo + 1e-9) and np.all(up >= s_up - 1e-9)
    assert len(rg.plot_neuron_bounds(bounds["ibp"]).data) == 1


def test_milp_matrix():
    net = abs_net()
    bounds = compute_bounds(net, -1.0, 1.0, method="ibp")
    milp = build_milp(net, bounds, target=np.array([0.2]))
    fig = rg.plot_milp_matrix(milp)
    z = np.asarray(fig.data[0].z, dtype=float)
    assert z.shape == (milp.num_rows, milp.num_cols)
    assert np.count_nonzero(np.isfinite(z)) == milp.A.nnz
    assert all("∈{0,1}" in c for c, b in zip(fig.data[0].x, milp.integrality, strict=True) if b)
