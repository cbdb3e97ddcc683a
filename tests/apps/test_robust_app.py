"""App 5 (``apps/05-robust-designs.ipynb``) in headless Chromium: search, watch, click a bubble.

Uses the fixtures of ``tests/apps/conftest.py``.  The test picks ``photonics-4shell`` (the
default unless the metasurface surrogate is shipped), three candidates and the MILP for the
worst cases (seconds each, so they visibly arrive one by one), presses *Search*, records the
bubble plot as the browser draws it while the search runs, then clicks a bubble other than the
selected one and reads its design back from the table and the spectra panel.  A screenshot goes
to ``$NSM_APP5_SCREENSHOT`` (default ``/tmp/app5.png``).
"""

from __future__ import annotations

import json
import math

from nsmlib import surrogates

NOTEBOOK = "05-robust-designs.ipynb"
NET = "photonics-4shell"
COUNT = 3

# JS (of the graph div): the page coordinates of point `i` of the trace named `name`.
_POINT_XY_JS = """(gd, [name, i]) => {
    const t = gd.data.find(t => t.name === name);
    const xa = gd._fullLayout[(t.xaxis || 'x').replace('x', 'xaxis')];
    const ya = gd._fullLayout[(t.yaxis || 'y').replace('y', 'yaxis')];
    const r = gd.querySelector('.main-svg').getBoundingClientRect();
    return [r.left + xa._offset + xa.l2p(t.x[i]), r.top + ya._offset + ya.l2p(t.y[i])];
}"""

# JS: every 50 ms, what the page shows (state, hollow markers, bubbles) into window.__nsmLog
_RECORD_JS = """() => {
    window.__nsmLog = [];
    window.__nsmTimer = setInterval(() => {
        const gd = document.querySelector('.nsm-bubbles .js-plotly-plot');
        const s = document.querySelector('.nsm-status .nsm-state');
        if (!gd || !gd.data || !s) return;
        const n = name => { const t = gd.data.find(t => t.name === name);
                            return t ? (t.x || []).length : 0; };
        window.__nsmLog.push({state: s.dataset.state, waiting: n('waiting'),
                              bubbles: n('certified') + n('not certified')});
    }, 50);
}"""

# JS: the spectra panel's traces ({name: length}) and title
_SPECTRA_JS = """() => {
    const gd = document.querySelector('.nsm-spectra .js-plotly-plot');
    if (!gd || !gd.data) return null;
    return {title: (gd.layout.title || {}).text || '',
            n: Object.fromEntries(gd.data.map(t => [t.name, (t.y || []).length])),
            y: Array.from((gd.data.find(t => t.name === 'worst case F(x′)') || {}).y || [])};
}"""


def test_search_fills_the_bubbles_live_and_a_click_selects(open_app, page, page_errors, app_page):
    open_app(NOTEBOOK, ready=".nsm-search")
    picker = page.locator(".nsm-surrogate select").first
    if picker.input_value() != NET:
        picker.select_option(NET)
        page.wait_for_function(
            "(n) => document.querySelector('.nsm-description').innerText.includes(n)", arg=NET
        )
    app_page.wait_state("s => s.state === 'idle'", 30_000)
    assert "1 % of [0, 70]" in page.locator(".nsm-robust-app").first.inner_text()
    page.locator(".nsm-method button", has_text="MILP").first.click()
    count = page.locator(".nsm-count input").first
    count.fill(str(COUNT))
    count.press("Enter")
    page.wait_for_timeout(400)  # the settings reach the kernel before the click

    page.evaluate(_RECORD_JS)
    page.locator(".nsm-search").first.click()
    app_page.wait_state("s => s.state === 'running' && s.updates >= 1", 30_000)
    # the candidates arrive at once (hollow), then their worst cases one by one
    app_page.wait_traces("t => t.waiting.x.length + t.certified.x.length"
                         " + t['not certified'].x.length >= 2", 40_000)  # fmt: skip
    done = app_page.wait_state("s => s.state === 'done'", 60_000)
    page.evaluate("() => clearInterval(window.__nsmTimer)")
    log = page.evaluate("() => window.__nsmLog")
    status = page.locator(".nsm-status").first.inner_text()
    assert done["status"] in ("optimal", "time_limit"), status
    live = [e for e in log if e["state"] == "running"]
    assert any(e["waiting"] > 0 for e in live), log[-20:]  # hollow markers while it ran
    assert any(e["waiting"] > 0 and e["bubbles"] > 0 for e in live), log[-20:]  # filling in
    counts = page.locator(".nsm-status .nsm-counts").first
    m = int(counts.get_attribute("data-candidates"))
    assert 2 <= m <= COUNT and int(counts.get_attribute("data-finished")) == m, status
    assert int(counts.get_attribute("data-certified")) >= 1, status
    traces = app_page.wait_traces(
        f"t => t.waiting.x.length === 0 && t.certified.x.length + t['not certified'].x.length"
        f" === {m}",
        15_000,
    )
    assert sorted(traces["certified"]["x"] + traces["not certified"]["x"]) == list(range(1, m + 1))

    # the most robust design is selected; click another bubble with the mouse
    sel = page.locator(".nsm-details .nsm-selection").first
    page.wait_for_selector(".nsm-details .nsm-selection", timeout=15_000)
    first = int(sel.get_attribute("data-selected"))
    other = 0 if first != 0 else 1
    # the bubbles sit at their place by nominal error; customdata names each one's design
    name = "certified" if other in traces["certified"]["customdata"] else "not certified"
    point = traces[name]["customdata"].index(other)
    chosen = f".nsm-details .nsm-selection[data-selected='{other}']"
    page.locator(".nsm-bubbles").first.scroll_into_view_if_needed()
    for attempt in range(3):  # the plot may still move between reading the point and clicking
        x, y = app_page.on_graph(_POINT_XY_JS, [name, point])
        page.mouse.move(x, y)
        page.wait_for_timeout(300)
        page.mouse.click(x, y)
        try:
            page.wait_for_selector(chosen, timeout=10_000)
            break
        except Exception:
            if attempt == 2:
                raise
    n_in = surrogates.load(NET).network.input_size
    assert page.locator(".nsm-details table tr").count() == n_in + 1
    details = page.locator(".nsm-details").first.inner_text()
    assert f"design {other}" in details and "worst attained" in details, details
    page.wait_for_function(
        f"() => {{ const d = ({_SPECTRA_JS})(); return d && d.title.startsWith('design {other}')"
        " && d.n['worst case F(x′)'] > 0; }",
        timeout=15_000,
    )
    spectra = page.evaluate(_SPECTRA_JS)
    n_out = surrogates.load(NET).network.output_size
    assert spectra["n"] == {"target": n_out, "design F(x)": n_out, "worst case F(x′)": n_out}
    assert all(math.isfinite(v) for v in spectra["y"])
    place = traces[name]["x"][point]
    app_page.wait_traces(f"t => t.selected.x.length === 1 && t.selected.x[0] === {place}")
    app_page.wait_buttons_idle(".nsm-search")
    # every candidate exported, with its certified bound
    page.locator(".nsm-export-json").first.click()
    with page.expect_download(timeout=30_000) as info:
        page.locator(".nsm-export-links a[data-file$='-robust.json']").first.click()
    doc = json.loads(open(info.value.path(), encoding="utf-8").read())
    assert len(doc["candidates"]) == m and doc["eps"] > 0
    assert sum(c["status"] == "optimal" for c in doc["candidates"]) == int(
        counts.get_attribute("data-certified")
    )
    app_page.screenshot("NSM_APP5_SCREENSHOT", 1500)
    assert not page_errors, page_errors
