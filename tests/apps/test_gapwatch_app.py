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


FAST = "demo-peaks-2"  # the MILP alone certifies a reachable target in about a second
ROWS = ".nsm-runs tr.nsm-run"


def test_two_runs_on_one_target_are_overlaid_then_cleared(open_app, page, page_errors, app_page):
    """MILP alone, then the hybrid, on one reachable target: both runs stay in the gap panel
    (``run 1 incumbent``, ``run 2 incumbent``) and in the runs table until *Clear runs*."""
    open_app(NOTEBOOK, ready=".nsm-start")
    n_out = surrogates.load(FAST).network.output_size
    page.locator(".nsm-surrogate select").first.select_option(FAST)
    page.wait_for_function(
        "(n) => document.querySelector('.nsm-description').innerText.includes(n)", arg=FAST
    )
    app_page.wait_traces(f"t => t.target && t.target.y.length === {n_out}")
    preset = page.locator(".nsm-preset select").first  # a new surrogate's first preset
    assert "(reachable)" in preset.evaluate("e => e.options[e.selectedIndex].text")
    app_page.wait_state("s => s.state === 'idle'", 10_000)
    assert page.locator(ROWS).count() == 0
    assert "no finished run yet" in page.locator(".nsm-runs").first.inner_text()

    for n, (mode, label) in enumerate((("milp", "MILP alone"), ("hybrid", "hybrid")), start=1):
        page.locator(".nsm-mode button", has_text=label).first.click()
        page.wait_for_timeout(300)  # the toggle reaches the kernel before the click
        page.locator(".nsm-start").first.click()
        page.wait_for_function(
            "([sel, n]) => document.querySelectorAll(sel).length === n", arg=[ROWS, n],
            timeout=60_000,
        )  # fmt: skip
        row = page.locator(ROWS).nth(n - 1)
        assert row.get_attribute("data-mode") == mode
        assert row.get_attribute("data-status") == "optimal", page.locator(".nsm-runs").inner_text()
        app_page.wait_buttons_idle(".nsm-start")
    traces = app_page.wait_traces(
        "t => t['run 1 incumbent'].y.length >= 1 && t['run 2 incumbent'].y.length >= 1"
        " && t['run 2 bound'].y.length >= 1 && t['run 3 incumbent'].y.length === 0",
        15_000,
    )
    assert all(math.isfinite(v) for v in traces["run 1 incumbent"]["y"])
    assert traces["incumbent"]["y"], "the live run's curve is drawn too"
    text = page.locator(".nsm-runs").first.inner_text()
    assert "MILP alone" in text and "hybrid (MILP + neural adjoint)" in text, text
    app_page.screenshot("NSM_APP3_RUNS_SCREENSHOT", 1500)
    # the last run, shared as a standalone report
    page.locator(".nsm-export-html").first.click()
    with page.expect_download(timeout=30_000) as info:
        page.locator(".nsm-export-links a[data-file$='-report.html']").first.click()
    report = open(info.value.path(), encoding="utf-8").read()
    assert "hybrid (MILP + neural adjoint)" in report and "certified" in report

    page.locator(".nsm-clear-runs").first.click()
    page.wait_for_function(
        "(sel) => document.querySelectorAll(sel).length === 0", arg=ROWS, timeout=15_000
    )
    app_page.wait_traces(
        "t => t['run 1 incumbent'].y.length === 0 && t['run 2 incumbent'].y.length === 0", 15_000
    )
    assert not page_errors, page_errors
