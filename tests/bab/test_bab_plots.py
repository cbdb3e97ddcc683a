"""The tree record (:mod:`nsmlib.bab.tree`) and its figures (:mod:`nsmlib.plots.bab`)."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib.bab import solve_box
from nsmlib.network import random_mlp
from nsmlib.plots.bab import (
    plot_bab_progress,
    plot_boxes_2d,
    plot_tree,
    plot_unstable_by_depth,
    tree_layout,
)


@pytest.fixture(scope="module")
def searched():
    net = random_mlp([2, 12, 12, 2], seed=6)
    t = net.forward(np.array([0.3, 0.6])) + 0.2
    return net, t, solve_box(net, t, 0.0, 1.0, mip_gap=1e-9, abs_gap=1e-9)


def test_tree_structure(searched):
    _, _, res = searched
    tree = res.tree
    assert len(tree) == res.nodes
    for node in tree.nodes:
        kids = tree.children(node.id)
        if node.status == "branched":
            assert len(kids) == 2
            d = node.split_dim
            assert kids[0].upper[d] == node.split_value == kids[1].lower[d]
            assert all(k.bound >= node.bound for k in kids)
        else:
            assert not kids
        path = tree.path(node.id)
        assert path[0].parent == -1 and path[-1] is node
        assert [p.depth for p in path] == list(range(node.depth + 1))
    frame = tree.to_frame()  # a DataFrame with pandas, else a list of dicts
    rows = frame.to_dict("records") if hasattr(frame, "to_dict") else frame
    assert len(rows) == len(tree)
    assert {"bound", "status", "split_dim", "unstable", "seconds"} <= set(rows[0])


def test_figures(searched):
    net, t, res = searched
    pos = tree_layout(res.tree, max_nodes=25)
    assert len(pos) == min(25, len(res.tree))
    for fig in (
        plot_tree(res.tree, max_nodes=25),
        plot_boxes_2d(res.tree, net, t, 0.0, 1.0, resolution=40),
        plot_boxes_2d(res.tree, net, t, 0.0, 1.0, background="regions", resolution=40),
        plot_unstable_by_depth(res.tree),
        plot_bab_progress(res.trace),
    ):
        assert isinstance(fig, go.Figure) and len(fig.data) >= 1
