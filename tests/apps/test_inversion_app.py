"""App 1 (``apps/01-inversion.ipynb``) in headless Chromium: solve, read the figure back.

Uses the fixtures of ``tests/apps/conftest.py``.  A screenshot of the solved app is written to
``$NSM_APP1_SCREENSHOT`` (default ``/tmp/app1.png``).
"""

from __future__ import annotations

import math
import re

from nsmlib import surrogates

NOTEBOOK = "01-inversion.ipynb"
DEFAULT = "demo-peaks-2"
SOLVE_TIMEOUT_MS = 90_000


def test_solve_certifies_then_switch_surrogate(open_app, page, page_errors, app_page):
    """Solve the default target, read the certificate and the figure, switch surrogate."""
    open_app(NOTEBOOK, ready=".nsm-solve")
    n_out = surrogates.load(DEFAULT).network.output_size
    # the target curve is drawn before solving; no prediction yet
    traces = app_page.wait_traces(f"t => t.target && t.target.y.length === {n_out}")
    assert page.locator(".nsm-target-slider").count() == n_out
    assert len(traces["prediction F(x)"]["y"]) == 0

    page.locator(".nsm-solve").first.click()
    page.wait_for_selector(
        ".nsm-status .nsm-state[data-state='done']", state="attached", timeout=SOLVE_TIMEOUT_MS
    )
    text = page.locator(".nsm-status").first.inner_text()
    status = page.locator(".nsm-status .nsm-state").first.get_attribute("data-status")
    m = re.search(r"gap\s+([-+0-9.eE]+)\s*%", text)
    assert m, f"no gap in the status line: {text!r}"
    gap = float(m.group(1))
    assert math.isfinite(gap) and gap >= 0.0
    # the default target (a simulated design on demo-peaks-2) certifies in seconds
    assert status == "optimal" and gap == 0.0, text

    traces = app_page.wait_traces(
        f"t => t['prediction F(x)'] && t['prediction F(x)'].y.length === {n_out}", 30_000
    )
    pred = traces["prediction F(x)"]["y"]
    assert all(math.isfinite(v) for v in pred)
    assert len(traces["incumbent"]["x"]) >= 1 and len(traces["bound"]["x"]) >= 1
    assert len(traces["design"]["y"]) == surrogates.load(DEFAULT).network.input_size

    # buttons back to idle
    app_page.wait_buttons_idle(".nsm-solve")
    app_page.screenshot("NSM_APP1_SCREENSHOT", 1500)
    assert not page_errors, page_errors

    # same page (a voila page costs a kernel start): switch the surrogate
    _check_switch_surrogate(page, app_page)


def _check_switch_surrogate(page, app_page) -> None:
    """Picking another surrogate rebuilds the sliders and the design panel."""
    names = surrogates.names()
    if len(names) < 2:
        return
    n0 = surrogates.load(DEFAULT).network.output_size
    # prefer a surrogate with another output size, so the slider count must change
    other = next(
        (n for n in names if surrogates.load(n).network.output_size != n0),
        next(n for n in names if n != DEFAULT),
    )
    s = surrogates.load(other)
    options = page.locator(".nsm-surrogate select option").all_inner_texts()
    assert [o.strip() for o in options] == names

    page.locator(".nsm-surrogate select").select_option(other)
    page.wait_for_function(
        "(n) => document.querySelector('.nsm-description').innerText.includes(n)",
        arg=other,
        timeout=30_000,
    )
    page.wait_for_function(
        "(n) => document.querySelectorAll('.nsm-target-slider').length === n",
        arg=s.network.output_size,
        timeout=30_000,
    )
    app_page.wait_traces(
        f"t => t.target.y.length === {s.network.output_size}"
        f" && t.box.x.length === {s.network.input_size}",
        30_000,
    )
