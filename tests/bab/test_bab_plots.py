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


def test_steps_replay_the_search(searched):
    """Each step adds one root or one sibling pair; the boxes of every step cover the box."""
    from nsmlib.plots.bab import (
        boxes_at,
        explorer_dashboard,
        statuses_at,
        tree_step_data,
        tree_steps,
    )

    _, _, res = searched
    tree = res.tree
    steps = tree_steps(tree)
    assert steps[0] == 0 and steps[-1] == len(tree) - 1
    assert all(b - a == 2 for a, b in zip(steps, steps[1:], strict=False))  # pairs of children
    assert tree_steps(tree, max_nodes=4) == steps[:2]  # a cut pair is dropped
    pos = tree_layout(tree, max_nodes=len(tree))
    for k in (0, 1, len(steps) // 2, len(steps) - 1):
        upto = steps[k]
        status = statuses_at(tree, upto)
        assert len(status) == upto + 1
        if k == len(steps) - 1:
            assert status == [n.status for n in tree.nodes]  # the last step: final statuses
        data = tree_step_data(tree, pos, upto)
        assert data["ids"] == list(range(upto + 1)) and len(data["x"]) == upto + 1
        assert data["edge_x"].count(None) == upto  # one edge per non-root node
        area = 0.0
        for xs, ys in boxes_at(tree, upto).values():
            for j in range(0, len(xs), 6):  # 5 corners and a None per box
                area += (xs[j + 1] - xs[j]) * (ys[j + 2] - ys[j + 1])
        assert area == pytest.approx(1.0)  # the leaves at every step partition [0, 1]^2
    assert statuses_at(tree, 0)[0] == ("open" if len(tree) > 1 else tree.nodes[0].status)
    names = {tr.name for tr in explorer_dashboard().data}
    assert {"nodes", "edges", "selected", "objective", "selected box", "now"} <= names
