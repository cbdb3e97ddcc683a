"""App 2 (``apps/02-material-selection.ipynb``) in headless Chromium: random targets, solve.

A screenshot of the solved app is written to ``$NSM_APP2_SCREENSHOT`` (default ``/tmp/app2.png``).
"""

from __future__ import annotations

import io
import json
import math
import re

import numpy as np

NOTEBOOK = "02-material-selection.ipynb"
SOLVE_TIMEOUT_MS = 120_000


def test_random_targets_solve_swatches(open_app, page, page_errors, app_page):
    open_app(NOTEBOOK, ready=".nsm-solve")
    page.wait_for_selector(".nsm-status .nsm-state[data-state='idle']", state="attached")
    # D typed out of range is said (the slider's own readout would clamp it in silence)
    box = page.locator(".nsm-d-typed input").first
    box.fill("9")
    box.press("Enter")
    page.wait_for_function(
        "() => /D: 9 is above the upper limit 4; set to 4/.test("
        "document.querySelector('.nsm-typed-message')?.innerText || '')",
        timeout=30_000,
    )
    assert box.input_value() == "4"
    box.fill("2")  # back to the default D = 2 for the solve below
    box.press("Enter")
    page.wait_for_function(
        "() => (document.querySelector('.nsm-typed-message')?.innerText || '') === ''",
        timeout=30_000,
    )
    page.locator(".nsm-random button, button.nsm-random").first.click()
    page.wait_for_function(
        "() => document.querySelectorAll('.nsm-targets .nsm-target').length === 3",
        timeout=30_000,
    )
    page.locator(".nsm-solve button, button.nsm-solve").first.click()
    page.wait_for_selector(
        ".nsm-status .nsm-state[data-state='done']", state="attached", timeout=SOLVE_TIMEOUT_MS
    )
    text = page.locator(".nsm-status").first.inner_text()
    m = re.search(r"gap\s+([-+0-9.eE]+)\s*%", text)
    assert m, f"no finite gap in the status line: {text!r}"
    assert math.isfinite(float(m.group(1))) and float(m.group(1)) >= 0.0
    status = page.locator(".nsm-status .nsm-state").first.get_attribute("data-status")
    assert status in ("optimal", "time_limit", "interrupted"), text
    # the default case (spectral-44ink, D = 2, three seeded random pixels): ``auto`` takes the
    # decomposition (946 ink pairs bounded at once, the survivors by the branch-and-bound), which
    # certifies well within the app's time limit, where the MILP's bound stayed at 0
    assert status == "optimal" and float(m.group(1)) == 0.0, text
    assert "certified optimal" in text and "not certified" not in text, text
    assert "· decomposition" in text, text  # the status line names the method auto took
    page.wait_for_selector(".nsm-swatches .nsm-swatch", state="visible", timeout=15_000)
    n_swatches = page.locator(".nsm-swatches .nsm-swatch").count()
    assert 1 <= n_swatches <= 2
    assert page.locator(".nsm-swatches .nsm-verdict").count() == 1
    # the figure shows the 3 target markers and the 3 reproductions (joined by gaps: 3 * 32)
    # (a FigureWidget whose browser model stopped applying edits is rebuilt after a few s)
    app_page.wait_traces("t => t.targets.x.length === 3 && t.reproduction.x.length === 96", 30_000)
    app_page.screenshot("NSM_APP2_SCREENSHOT", 1250)
    # the result exported as JSON: the chosen inks and one prediction per target
    page.locator(".nsm-export-json").first.click()
    with page.expect_download(timeout=30_000) as info:
        page.locator(".nsm-export-links a[data-file$='.json']").first.click()
    doc = json.loads(open(info.value.path(), encoding="utf-8").read())
    assert doc["status"] == "optimal" and len(doc["target"]) == 3
    assert 1 <= len(doc["selected"]) <= 2 and len(doc["prediction"]) == 3
    assert not [e for e in page_errors if "pageerror" in e], page_errors


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_upload_validation_in_browser(open_app, page):
    """A bad upload is rejected with a message; a valid .npy replaces the painting."""
    open_app(NOTEBOOK, ready=".nsm-upload")
    page.wait_for_selector(".nsm-status .nsm-state[data-state='idle']", state="attached")

    def upload(name: str, data: bytes) -> None:
        # ipywidgets' FileUpload opens a detached <input type=file>: answer its chooser
        with page.expect_file_chooser() as chooser:
            page.locator(".nsm-upload").first.click()
        chooser.value.set_files(
            files=[{"name": name, "mimeType": "application/octet-stream", "buffer": data}]
        )

    bad = _npy(np.full((4, 4, 31), 1.5))
    upload("bad.npy", bad)
    page.wait_for_function(
        "() => (document.querySelector('.nsm-status') || {}).innerText?.includes('rejected')",
        timeout=30_000,
    )
    assert "[0, 1]" in page.locator(".nsm-status").first.inner_text()
    good = _npy(np.random.default_rng(1).uniform(0.1, 0.9, (6, 9, 31)))
    upload("good.npy", good)
    page.wait_for_function(
        "() => (document.querySelector('.nsm-status') || {}).innerText?.includes('loaded good')",
        timeout=30_000,
    )
    assert "6×9" in page.locator(".nsm-status").first.inner_text()
