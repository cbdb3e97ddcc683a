"""App 1's bound picker, integer-vs-rounded toggle, uploads and exports in headless Chromium.

Uses the fixtures of ``tests/apps/conftest.py``.  One page per test (a voila page costs a
kernel start): the first solves ``demo-peaks-2`` with two bound methods and reads the stability
chart, downloads every export (JSON, CSV, HTML report, PNG from the figure's camera button)
and checks each against the status line; the second uploads an ONNX file and a broken one;
the third solves ``photonics-4shell`` on the grid and rounded.
"""

from __future__ import annotations

import csv
import io
import json
import re

import pytest

from nsmlib.apps.presets import LABELS
from nsmlib.io.export import to_onnx
from nsmlib.network import random_mlp

NOTEBOOK = "01-inversion.ipynb"
SOLVE_MS = 90_000

# JS: the stability chart's bars {name: y}
_STABILITY_JS = """() => {
    const gd = document.querySelector('.nsm-stability .js-plotly-plot');
    if (!gd || !gd.data) return null;
    return Object.fromEntries(gd.data.map(t => [t.name, {x: t.x, y: Array.from(t.y || [])}]));
}"""


def _solve(page, app_page) -> dict:
    page.locator(".nsm-solve").first.click()
    app_page.wait_state("s => s.state !== 'done' && s.state !== 'idle'", 30_000)  # this solve
    done = app_page.wait_state("s => s.state === 'done'", SOLVE_MS)
    app_page.wait_buttons_idle(".nsm-solve")
    return done


def _objective(page) -> float:
    text = page.locator(".nsm-status").first.inner_text()
    m = re.search(r"objective ([-+0-9.eE]+)", text)
    assert m, text
    return float(m.group(1))


def _download(page, selector: str):
    with page.expect_download(timeout=30_000) as info:
        page.locator(selector).first.click()
    d = info.value
    return d.suggested_filename, open(d.path(), "rb").read()


def _upload(page, path) -> None:
    with page.expect_file_chooser(timeout=20_000) as chooser:
        page.locator(".nsm-upload").first.click()
    chooser.value.set_files(str(path))


def test_bound_methods_chart_and_every_export(open_app, page, page_errors, app_page):
    open_app(NOTEBOOK, ready=".nsm-solve")
    app_page.wait_state("s => s.state === 'idle'", 30_000)
    assert page.locator(".nsm-grid-mode").first.is_hidden()  # demo-peaks-2 has no grid
    assert page.locator(".nsm-export-json").first.is_disabled()
    seen = {}
    for label, method in (("interval", "ibp"), ("LP", "lp")):
        page.locator(".nsm-bounds-method button", has_text=label).first.click()
        page.wait_for_timeout(300)  # the choice reaches the kernel before the click
        done = _solve(page, app_page)
        assert done["status"] == "optimal", page.locator(".nsm-status").first.inner_text()
        text = page.locator(".nsm-status").first.inner_text()
        m = re.search(r"unstable ReLUs per layer \[([0-9, ]+)\]", text)
        assert m, text
        seen[method] = [int(v) for v in m.group(1).split(",")]
        page.wait_for_function(
            f"() => {{ const d = ({_STABILITY_JS})(); return d && "
            f"d['unstable (one binary each)'].y.length === {len(seen) * len(seen[method])}; }}",
            timeout=20_000,
        )
    bars = page.evaluate(_STABILITY_JS)["unstable (one binary each)"]
    layers = len(seen["ibp"])
    # bars per layer, methods in the order tried: the status lines' counts
    assert [bars["y"][2 * l] for l in range(layers)] == seen["ibp"]
    assert [bars["y"][2 * l + 1] for l in range(layers)] == seen["lp"]
    assert sum(seen["lp"]) <= sum(seen["ibp"])
    objective = _objective(page)

    # JSON
    page.locator(".nsm-export-json").first.click()
    name, data = _download(page, ".nsm-export-links a[data-file$='.json']")
    doc = json.loads(data)
    assert name.endswith(".json") and doc["status"] == "optimal"
    assert doc["objective"] == pytest.approx(objective, rel=1e-5, abs=1e-9)
    assert len(doc["x"]) == 2
    # CSV: three files
    page.locator(".nsm-export-csv").first.click()
    page.wait_for_selector(".nsm-export-links a[data-file$='-trace.csv']", state="attached")
    links = page.locator(".nsm-export-links a")
    assert links.count() == 3
    name, data = _download(page, ".nsm-export-links a[data-file$='-design.csv']")
    rows = list(csv.reader(io.StringIO(data.decode())))
    assert len(rows) == 1 + 2 and [float(r[1]) for r in rows[1:]] == pytest.approx(doc["x"])
    # the standalone HTML report
    page.locator(".nsm-export-html").first.click()
    name, data = _download(page, ".nsm-export-links a[data-file$='.html']")
    report = data.decode()
    assert name.endswith("-report.html") and "<html" in report.lower()
    markup = re.sub(r"<script[^>]*>.*?</script>", "", report, flags=re.S)  # plotly.js inlined
    assert report.count("<script") >= 2 and not re.search(r"<script[^>]+src=", report)
    assert not re.search(r"""(src|href)=["']https?://""", markup)
    # PNG from the dashboard's camera button (drawn by the browser)
    fig = page.locator(".nsm-figure").first
    fig.hover()
    with page.expect_download(timeout=30_000) as info:
        fig.locator(".modebar-btn[data-title^='Download plot']").first.click()
    png = open(info.value.path(), "rb").read()
    assert info.value.suggested_filename.endswith(".png") and png[:8] == b"\x89PNG\r\n\x1a\n"
    assert not page_errors, page_errors


def test_upload_a_model_then_a_broken_one(open_app, page, page_errors, app_page, tmp_path):
    net = random_mlp([3, 12, 12, 4], seed=5, name="tiny")
    good = tmp_path / "tiny.onnx"
    good.write_bytes(to_onnx(net).SerializeToString())
    bad = tmp_path / "broken.onnx"
    bad.write_bytes(b"\x00\x01 not onnx")
    open_app(NOTEBOOK, ready=".nsm-solve")
    app_page.wait_state("s => s.state === 'idle'", 30_000)
    _upload(page, good)
    page.wait_for_selector(".nsm-upload-message [data-ok='1']", timeout=30_000)
    assert page.locator(".nsm-surrogate select").first.input_value() == "upload: tiny"
    page.wait_for_function(
        "() => document.querySelectorAll('.nsm-target-slider').length === 4", timeout=20_000
    )
    page.locator(".nsm-preset select").first.select_option(label=LABELS["reachable"])
    page.wait_for_timeout(300)
    done = _solve(page, app_page)
    assert done["status"] == "optimal" and _objective(page) < 1e-5
    _upload(page, bad)
    page.wait_for_selector(".nsm-upload-message [data-ok='0']", timeout=30_000)
    assert "broken.onnx" in page.locator(".nsm-upload-message").first.inner_text()
    assert page.locator(".nsm-surrogate select").first.input_value() == "upload: tiny"
    assert not page_errors, page_errors


def test_integer_against_rounded_on_the_grid(open_app, page, page_errors, app_page):
    open_app(NOTEBOOK, ready=".nsm-solve")
    page.locator(".nsm-surrogate select").first.select_option("photonics-4shell")
    page.wait_for_function(
        "() => document.querySelector('.nsm-description').innerText.includes('photonics')",
        timeout=30_000,
    )
    toggle = page.locator(".nsm-grid-mode").first
    toggle.wait_for(state="visible", timeout=20_000)
    objectives = {}
    for label, key in (("integer", "integer"), ("rounded", "rounded")):
        toggle.locator("button", has_text=label).first.click()
        page.wait_for_timeout(300)
        done = _solve(page, app_page)
        assert done["status"] == ("optimal" if key == "integer" else "rounded")
        objectives[key] = _objective(page)
    compare = page.locator(".nsm-status .nsm-grid-compare").first
    assert float(compare.get_attribute("data-integer")) == pytest.approx(
        objectives["integer"], rel=1e-4
    )
    assert float(compare.get_attribute("data-rounded")) == pytest.approx(
        objectives["rounded"], rel=1e-4
    )
    assert objectives["integer"] <= objectives["rounded"] + 1e-9
    assert not page_errors, page_errors
