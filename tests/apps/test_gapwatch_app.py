"""App 3 (``apps/03-gap-watch.ipynb``) in headless Chromium: start, watch, stop.

Uses the fixtures of ``tests/apps/conftest.py``.  The default problem (``spectral-4ink``, flat
gray 0.45, the MILP alone, 20 s) runs long enough to see the live updates reach the page; the
test starts it from the gradient design, so there is a design to keep when it presses Stop.
A screenshot goes to ``$NSM_APP3_SCREENSHOT`` (default ``/tmp/app3.png``).
"""

from __future__ import annotations

import math
import os

from nsmlib import surrogates

NOTEBOOK = "03-gap-watch.ipynb"
DEFAULT = "spectral-4ink"
SCREENSHOT = os.environ.get("NSM_APP3_SCREENSHOT", "/tmp/app3.png")

# JS: the traces ({name, x, y}) of the plotly graph div of the app's FigureWidget.
_FIG_DATA_JS = """() => {
    const root = document.querySelector('.nsm-figure');
    if (!root) return null;
    const gd = root.classList.contains('js-plotly-plot') ? root
             : root.querySelector('.js-plotly-plot');
    if (!gd || !gd.data) return null;
    return gd.data.map(t => ({
        name: t.name,
        x: Array.from(t.x || []),
        y: Array.from(t.y || []),
    }));
}"""

_STATE_JS = """() => {
    const s = document.querySelector('.nsm-status .nsm-state');
    return s ? {state: s.dataset.state, status: s.dataset.status || null,
                updates: parseInt(s.dataset.updates || '0')} : null;
}"""


def _traces(page) -> dict:
    data = page.evaluate(_FIG_DATA_JS)
    return {} if data is None else {t["name"]: t for t in data}


def _wait_traces(page, predicate_js: str, timeout_ms: int = 60_000) -> dict:
    """Wait until ``predicate_js`` (JS taking ``{name: trace}``) holds for the figure."""
    page.wait_for_function(
        f"""() => {{ const d = ({_FIG_DATA_JS})();
                    if (!d) return false;
                    const t = Object.fromEntries(d.map(tr => [tr.name, tr]));
                    return ({predicate_js})(t); }}""",
        timeout=timeout_ms,
    )
    return _traces(page)


def _wait_state(page, predicate_js: str, timeout_ms: int) -> dict:
    page.wait_for_function(
        f"() => {{ const s = ({_STATE_JS})(); return !!s && ({predicate_js})(s); }}",
        timeout=timeout_ms,
    )
    return page.evaluate(_STATE_JS)


def test_live_updates_then_stop_keeps_a_design(open_app, page, page_errors):
    """Start the default solve, see it update live, stop it, read the design back."""
    open_app(NOTEBOOK, ready=".nsm-start")
    s = surrogates.load(DEFAULT)
    n_in, n_out = s.network.input_size, s.network.output_size
    traces = _wait_traces(page, f"t => t.target && t.target.y.length === {n_out}")
    assert all(abs(v - 0.45) < 1e-12 for v in traces["target"]["y"])  # the default gray
    labels = [t.strip() for t in page.locator(".nsm-mode button").all_inner_texts()]
    assert labels[:2] == ["MILP alone", "hybrid (MILP + neural adjoint)"], labels
    assert page.locator(".nsm-mode button.mod-active").first.inner_text().strip() == "MILP alone"
    assert _wait_state(page, "s => s.state === 'idle'", 10_000)

    page.locator(".nsm-gradient-start input[type=checkbox]").check()
    page.wait_for_timeout(300)  # the tick reaches the kernel before the click
    page.locator(".nsm-start").first.click()

    # at least two live updates reach the page while it runs
    first = _wait_state(page, "s => s.state === 'running' && s.updates >= 1", 30_000)
    second = _wait_state(
        page, f"s => s.state === 'running' && s.updates > {first['updates']}", 30_000
    )
    assert second["updates"] > first["updates"] >= 1
    assert "running" in page.locator(".nsm-status").first.inner_text()
    # wait for the first incumbent (the gradient start) to be drawn, then stop
    _wait_traces(page, "t => t.incumbent && t.incumbent.y.length >= 1", 40_000)
    state = page.evaluate(_STATE_JS)
    assert state["state"] == "running", f"finished before the stop: {state}"
    page.locator(".nsm-stop").first.click()

    done = _wait_state(page, "s => s.state === 'done'", 60_000)
    text = page.locator(".nsm-status").first.inner_text()
    assert done["status"] == "interrupted", text
    assert "stopped" in text and "design kept" in text, text
    traces = _wait_traces(
        page,
        f"t => t.design.y.length === {n_in} && t['prediction F(x)'].y.length === {n_out}",
        15_000,
    )
    assert all(0.0 <= v <= 1.0 for v in traces["design"]["y"])  # in the box [0, 1]^4
    assert all(math.isfinite(v) for v in traces["prediction F(x)"]["y"])
    assert page.locator(".nsm-details table tr").count() == n_in + 1
    page.wait_for_function(
        "() => !document.querySelector('.nsm-start').disabled"
        " && document.querySelector('.nsm-stop').disabled",
        timeout=10_000,
    )
    page.set_viewport_size({"width": 1280, "height": 1400})
    page.wait_for_timeout(500)
    page.screenshot(path=SCREENSHOT, full_page=True)
    assert not page_errors, page_errors
