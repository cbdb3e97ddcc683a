"""App 4 (``apps/04-branching-explorer.ipynb``) in headless Chromium: run, step, click a node.

Uses the fixtures of ``tests/apps/conftest.py``.  The default problem (``demo-peaks-2``, its
prediction perturbed out of reach) is a search of a few dozen nodes, certified in well under
a second.  The test steps back with *Prev* and forward with *Next*, then clicks the root's
marker in the tree with the mouse (plotly's own click event, relayed to the kernel by the
FigureWidget) and reads the root's box back from the info panel.  A screenshot goes to
``$NSM_APP4_SCREENSHOT`` (default ``/tmp/app4.png``).
"""

from __future__ import annotations

import re

NOTEBOOK = "04-branching-explorer.ipynb"
RUN_TIMEOUT_MS = 90_000

# JS (of the graph div): the page coordinates of point `i` of the trace named `name`.
_POINT_XY_JS = """(gd, [name, i]) => {
    const k = gd.data.findIndex(t => t.name === name);
    const t = gd.data[k];
    const xa = gd._fullLayout[(t.xaxis || 'x').replace('x', 'xaxis')];
    const ya = gd._fullLayout[(t.yaxis || 'y').replace('y', 'yaxis')];
    const r = gd.querySelector('.main-svg').getBoundingClientRect();
    return [r.left + xa._offset + xa.l2p(t.x[i]), r.top + ya._offset + ya.l2p(t.y[i])];
}"""

# JS (of the graph div): the tree's node markers.
_NODES_JS = """(gd) => {
    if (!gd || !gd.data) return null;
    const t = gd.data.find(t => t.name === 'nodes');
    return t ? {n: (t.x || []).length, ids: Array.from(t.customdata || []),
                y: Array.from(t.y || [])} : null;
}"""


def _drawn(n: int) -> str:
    """JS predicate (of the graph div): ``n`` nodes drawn."""
    return f"gd => {{ const d = ({_NODES_JS})(gd); return d && d.n === {n}; }}"


def _step(page) -> int:
    return int(page.locator(".nsm-step-label .nsm-step-now").first.get_attribute("data-step"))


def _wait_step(page, step: int, timeout_ms: int = 15_000) -> None:
    """Wait until the step label shows ``step``: the graph and the label are separate widget
    messages, and the label may land a moment after the graph (the asserts that follow read
    it)."""
    page.wait_for_function(
        "(s) => { const e = document.querySelector('.nsm-step-label .nsm-step-now');"
        " return e && Number(e.getAttribute('data-step')) === s; }",
        arg=step,
        timeout=timeout_ms,
    )


def _selected(page) -> int:
    return int(page.locator(".nsm-info .nsm-node-info").first.get_attribute("data-node"))


def test_run_step_and_click_a_node(open_app, page, page_errors, app_page):
    open_app(NOTEBOOK, ready=".nsm-run")
    preset = page.locator(".nsm-preset select").first.evaluate("s => s.selectedOptions[0].text")
    assert (
        "reachable)" in preset.replace("\xa0", " ") and "not" in preset
    )  # default of demo-peaks-2
    page.locator(".nsm-run").first.click()
    page.wait_for_selector(
        ".nsm-status .nsm-state[data-state='done']", state="attached", timeout=RUN_TIMEOUT_MS
    )
    status = page.locator(".nsm-status").first.inner_text()
    assert page.locator(".nsm-status .nsm-state").first.get_attribute("data-status") in (
        "optimal",
        "time_limit",
    ), status
    nodes = int(re.search(r"(\d+) nodes", status).group(1))
    assert nodes > 3, status
    # the whole tree is drawn at the last step
    app_page.wait_graph(_drawn(nodes))
    _wait_step(page, (nodes - 1) // 2)
    last = _step(page)
    assert last == (nodes - 1) // 2  # the root, then one pair of children per step

    # Prev: one step back, fewer nodes drawn, another node selected
    label = page.locator(".nsm-step-label").first.inner_text()
    page.locator(".nsm-prev").first.click()
    app_page.wait_graph(_drawn(nodes - 2), timeout_ms=15_000)
    page.wait_for_function(
        "(s) => document.querySelector('.nsm-step-label').innerText !== s", arg=label
    )
    _wait_step(page, last - 1)
    assert _step(page) == last - 1
    page.locator(".nsm-next").first.click()
    app_page.wait_graph(_drawn(nodes))
    _wait_step(page, last)
    assert _step(page) == last

    # click the root's marker (the top of the tree) with the mouse
    data = app_page.on_graph(_NODES_JS)
    root = data["ids"].index(0)
    assert _selected(page) != 0
    x, y = app_page.on_graph(_POINT_XY_JS, ["nodes", root])
    page.mouse.move(x, y)
    page.wait_for_timeout(300)
    page.mouse.click(x, y)
    page.wait_for_selector(".nsm-info .nsm-node-info[data-node='0']", timeout=15_000)
    info = page.locator(".nsm-info").first.inner_text()
    assert "node 0" in info and "bound" in info and "depth 0" in info
    assert info.count("[0, 1]") == 2, info  # the root box of demo-peaks-2 is [0, 1]^2

    app_page.screenshot("NSM_APP4_SCREENSHOT", 1500)
    # the search's result as CSV: the incumbent and bound over time
    page.locator(".nsm-export-csv").first.click()
    with page.expect_download(timeout=30_000) as info:
        page.locator(".nsm-export-links a[data-file$='-trace.csv']").first.click()
    lines = open(info.value.path(), encoding="utf-8").read().splitlines()
    assert lines[0].startswith("time") and len(lines) >= 2, lines[:3]
    assert not page_errors, page_errors
