"""App 4's logic (:class:`nsmlib.apps.explorer.BranchingExplorerApp`), no browser.

The searches run on ``demo-peaks-2`` (2 inputs, 16 outputs: a perturbed prediction certifies in
well under a second with a few dozen nodes) and, for stopping, on ``spectral-8ink`` (8 inputs:
a gray target takes the search far longer than the test waits).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from nsmlib.apps.explorer import BranchingExplorerApp, explorable
from nsmlib.plots.bab import STATUS_COLOURS

DEMO = "demo-peaks-2"


@pytest.fixture(scope="module")
def solved() -> tuple[BranchingExplorerApp, object]:
    app = BranchingExplorerApp(DEMO, time_limit=20)
    app.set_target_preset("unreachable", seed=0)
    return app, app.run(blocking=True)


def _fig(app: BranchingExplorerApp) -> dict:
    return {tr.name: tr for tr in app.figure.data}


def test_surrogates_and_presets():
    assert DEMO in explorable() and "spectral-4ink" in explorable()
    assert "spectral-44ink" not in explorable()  # too many inputs for the search
    app = BranchingExplorerApp()
    assert app.surrogate.name == DEMO and list(app.picker.presets()) == ["reachable", "unreachable"]
    t = app.set_target_preset("reachable", seed=3)
    assert np.allclose(app.surrogate.network.forward(app.preset_design), t)
    assert len(_fig(app)["objective"].z) == 120  # the objective under a two-input search
    app.select_surrogate("spectral-4ink")
    assert app.preset_picker.value == "gray-0.45" and np.all(app.target == 0.45)
    assert len(_fig(app)["objective"].x) == 0  # four inputs: the box panel is per input
    assert len(_fig(app)["design box"].x) == 3 * 4


def test_run_completes_and_fills_the_tree(solved):
    app, res = solved
    assert res is not None and res.method == "bab", app.status.value
    assert res.status == "optimal" and res.x is not None
    tree = app.tree
    assert tree is res.tree and len(tree) == res.nodes > 3
    assert "data-state='done'" in app.status.value and f"{res.nodes} nodes" in app.status.value
    fig = _fig(app)
    nodes = fig["nodes"]
    assert len(nodes.x) == len(tree)  # the last step: every node drawn
    assert list(nodes.customdata) == list(range(len(tree)))
    assert list(nodes.marker.color) == [STATUS_COLOURS[n.status] for n in tree.nodes]
    assert len(fig["incumbent"].x) >= 1 and len(fig["bound"].x) >= 1
    assert list(fig["best design"].x) == [res.x[0]]
    assert app.step == app.n_steps - 1 and not app.step_slider.disabled
    assert not app.running and not app.run_button.disabled and app.stop_button.disabled


def test_stepping_changes_what_is_shown(solved):
    app, _ = solved
    fig = _fig(app)
    app.set_step(0)
    assert len(fig["nodes"].x) == 1 and "step 0 of" in app.step_label.value
    assert len(fig["open boxes"].x) == 6  # the root box, waiting to be split
    app.set_step(2)
    assert app.step_slider.value == 2 and len(fig["nodes"].x) == 5
    label = app.step_label.value
    app.next_button.click()
    assert app.step == 3 and len(fig["nodes"].x) == 7 and app.step_label.value != label
    new = app.step_nodes()
    parent = app.tree.nodes[new[0]].parent
    assert f"node {parent} split" in app.step_label.value and app.selected == parent
    assert len(fig["step"].x) == 3  # the box split and its two children highlighted
    app.prev_button.click()
    assert app.step == 2
    app.step_slider.value = 1  # the slider drives the same redraw
    assert app.step == 1 and len(fig["nodes"].x) == 3
    app.set_step(10**6)
    assert app.step == app.n_steps - 1
    # a step typed out of range is said, and the box shows the step reached
    last = app.n_steps - 1
    assert app.step_entry.type("1e9") == f"1e9 is above the upper limit {last}; set to {last}"
    assert app.step == last and app.step_entry.text.value == str(last)
    assert "step: 1e9 is above" in app.step_entry.message.value
    assert app.step_entry.type("1") == "" and app.step == 1 and app.step_entry.text.value == "1"


def test_select_node_fills_the_panel(solved):
    app, _ = solved
    node = app.tree.nodes[3]
    app.select_node(3)
    info = app.info.value
    assert "data-node='3'" in info and "bound" in info and f"{node.bound:.6g}" in info
    assert f"{node.best_value:.6g}" in info and node.status in info
    for d in range(2):
        assert f"[{node.lower[d]:.6g}, {node.upper[d]:.6g}]" in info
    total = app.surrogate.network.num_relus
    assert f"<b>{node.unstable}</b> unstable, <b>{total - node.unstable}</b> stable" in info
    if node.split_dim >= 0:
        assert f"at {node.split_value:.6g}" in info
    fig = _fig(app)
    xs = [v for v in fig["selected box"].x if v is not None]
    assert min(xs) == node.lower[0] and max(xs) == node.upper[0]
    assert app.node_box.value == 3
    app.node_box.value = 1  # typing an id selects too
    assert app.selected == 1 and "data-node='1'" in app.info.value
    with pytest.raises(ValueError):
        app.select_node(len(app.tree))


def test_clicking_a_node_selects_it(solved):
    app, _ = solved
    app.set_step(app.n_steps - 1)

    class Points:  # what plotly hands a trace's click callbacks
        point_inds = [4]

    nodes = _fig(app)["nodes"]
    app._on_node_click(nodes, Points(), None)
    assert app.selected == app._shown_ids[4] == 4
    assert list(_fig(app)["selected"].x) == [nodes.x[4]]


def test_stop_interrupts_and_keeps_a_design():
    app = BranchingExplorerApp("spectral-8ink", time_limit=100)
    app.set_target_preset("gray-0.45")
    t0 = time.perf_counter()
    app.run(blocking=False)
    try:
        assert app.running and not app.stop_button.disabled
        deadline = time.perf_counter() + 60
        while time.perf_counter() < deadline and not any(
            np.isfinite(p.incumbent) for p in app.trace
        ):
            time.sleep(0.1)
            app.runner.redraw()
        assert "data-state='running'" in app.status.value
    finally:
        app.stop()
    res = app.wait(timeout=60)
    assert res is not None and res.status == "interrupted", app.status.value
    assert res.x is not None and time.perf_counter() - t0 < 90
    assert app.tree is not None and app.tree.counts()["open"] >= 1
    assert len(_fig(app)["nodes"].x) == min(len(app.tree), len(app._pos))
    app.select_node(0)
    assert "data-node='0'" in app.info.value and not app.running


@pytest.mark.slow
def test_the_tree_grows_while_the_search_runs():
    app = BranchingExplorerApp("spectral-4ink", time_limit=30)
    app.set_target_preset("gray-0.2")
    app.run(blocking=False)
    seen_live = 0
    deadline = time.time() + 30
    while app.running and time.time() < deadline:
        seen_live = max(seen_live, len(_fig(app)["nodes"].x or []))
        time.sleep(0.1)
    res = app.wait(60)
    assert res is not None and res.tree is not None
    assert seen_live > 1, "no tree drawn before the search ended"
    assert seen_live <= len(res.tree)


def test_heatmap_has_a_colour_bar_and_the_legend_is_off_the_tree():
    app = BranchingExplorerApp()  # the default: a two-input surrogate, objective drawn
    fig = app.figure
    hm = _fig(app)["objective"]
    assert len(hm.z) > 0 and hm.showscale is True
    assert hm.colorbar.title.text.startswith("‖F(x) − t‖₁")
    # the colour bar and the legend sit right of every plot domain, so on no node or box
    right = max(fig.layout[a].domain[1] for a in ("xaxis", "xaxis2", "xaxis3"))
    assert hm.colorbar.x > right and hm.colorbar.xanchor == "left"
    legend = fig.layout.legend
    assert legend.x > right and legend.xanchor == "left"
    # stacked: the legend top right, the colour bar bottom right
    assert legend.yanchor == "top" and hm.colorbar.yanchor == "bottom"
    assert hm.colorbar.y + hm.colorbar.len <= legend.y - 0.3
    assert fig.layout.margin.r >= 120  # room for them inside the figure
    app.select_surrogate("spectral-4ink")  # four inputs: no heatmap, no colour bar
    assert _fig(app)["objective"].showscale is False
