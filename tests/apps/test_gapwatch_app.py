"""App 3 (``apps/03-gap-watch.ipynb``) in headless Chromium: start, watch, stop.

Uses the fixtures of ``tests/apps/conftest.py``.  The default problem (``spectral-4ink``, flat
gray 0.45, the MILP alone, 20 s) runs long enough to see the live updates reach the page; the
test starts it from the gradient design, so there is a design to keep when it presses Stop.
A screenshot goes to ``$NSM_APP3_SCREENSHOT`` (default ``/tmp/app3.png``).
"""

from __future__ import annotations

import math

from nsmlib import surrogates

NOTEBOOK = "03-gap-watch.ipynb"
DEFAULT = "spectral-4ink"


def test_live_updates_then_stop_keeps_a_design(open_app, page, page_errors, app_page):
    """Start the default solve, see it update live, stop it, read the design back."""
    open_app(NOTEBOOK, ready=".nsm-start")
    s = surrogates.load(DEFAULT)
    n_in, n_out = s.network.input_size, s.network.output_size
    traces = app_page.wait_traces(f"t => t.target && t.target.y.length === {n_out}")
    assert all(abs(v - 0.45) < 1e-12 for v in traces["target"]["y"])  # the default gray
    labels = [t.strip() for t in page.locator(".nsm-mode button").all_inner_texts()]
    assert labels[:2] == ["MILP alone", "hybrid (MILP + neural adjoint)"], labels
    assert page.locator(".nsm-mode button.mod-active").first.inner_text().strip() == "MILP alone"
    assert app_page.wait_state("s => s.state === 'idle'", 10_000)

    page.locator(".nsm-gradient-start input[type=checkbox]").check()
    page.wait_for_timeout(300)  # the tick reaches the kernel before the click
    page.locator(".nsm-start").first.click()

    # at least two live updates reach the page while it runs
    first = app_page.wait_state("s => s.state === 'running' && s.updates >= 1", 30_000)
    second = app_page.wait_state(
        f"s => s.state === 'running' && s.updates > {first['updates']}", 30_000
    )
    assert second["updates"] > first["updates"] >= 1
    assert "running" in page.locator(".nsm-status").first.inner_text()
    # wait for the first incumbent (the gradient start) to be drawn, then stop
    app_page.wait_traces("t => t.incumbent && t.incumbent.y.length >= 1", 40_000)
    state = app_page.state()
    assert state["state"] == "running", f"finished before the stop: {state}"
    page.locator(".nsm-stop").first.click()

    done = app_page.wait_state("s => s.state === 'done'", 60_000)
    text = page.locator(".nsm-status").first.inner_text()
    assert done["status"] == "interrupted", text
    assert "stopped" in text and "design kept" in text, text
    traces = app_page.wait_traces(
        f"t => t.design.y.length === {n_in} && t['prediction F(x)'].y.length === {n_out}",
        15_000,
    )
    assert all(0.0 <= v <= 1.0 for v in traces["design"]["y"])  # in the box [0, 1]^4
    assert all(math.isfinite(v) for v in traces["prediction F(x)"]["y"])
    assert page.locator(".nsm-details table tr").count() == n_in + 1
    app_page.wait_buttons_idle(".nsm-start")
    app_page.screenshot("NSM_APP3_SCREENSHOT", 1400)
    assert not page_errors, page_errors
