"""nsmlib.report.html_report: one standalone page of a real solve, parsed back."""

import re
from html.parser import HTMLParser

import numpy as np
import pytest

from nsmlib import invert
from nsmlib.errors import InputError
from nsmlib.report import check_report_path, html_report, write_report

SOLVE = {"time_limit": 20, "threads": 1}
PLOTLY_MARKER = "* plotly.js v"
"""The banner that opens plotly.js's bundle: once per inlined copy."""
VOID = {"meta", "br", "hr", "img", "input", "link", "col", "area", "base", "source", "wbr"}


class _Checker(HTMLParser):
    """Collects every tag's attributes and checks that the tags nest and close."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.attrs, self.problems, self.text = [], [], [], []

    def handle_starttag(self, tag, attrs):
        self.attrs.append((tag, dict(attrs)))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1] not in ("script", "style"):
            self.text.append(data)


def _parse(page):
    p = _Checker()
    p.feed(page)
    p.close()
    assert not p.problems and not p.stack, (p.problems, p.stack)
    return p


@pytest.fixture(scope="module")
def no_design(peaks):
    t = peaks.network.forward([0.4, 0.4])
    res = invert(peaks.network, t, peaks.lower, peaks.upper, total=5.0, **SOLVE)
    assert res.x is None
    return res, t


@pytest.fixture(scope="module")
def pages(peaks, solved, no_design):
    """Reports of the cases, built once: ``{case: (result, target, page)}``."""
    out = {}
    res, t = solved
    out["surrogate"] = (res, t, html_report(res, t, surrogate=peaks, network=peaks.network))
    out["bare"] = (res, t, html_report(res, t, title="bare"))  # no names, no axis, no box
    res, t = no_design
    out["no-design"] = (res, t, html_report(res, t, surrogate=peaks, notes=["a", "b"]))
    return out


CASES = ["surrogate", "bare", "no-design"]


@pytest.mark.parametrize("case", CASES)
def test_standalone_page(pages, case):
    res, t, page = pages[case]
    assert page.startswith("<!DOCTYPE html>")
    assert page.count(PLOTLY_MARKER) == 1  # inlined in the first figure, reused by the rest
    parsed = _parse(page)
    for tag, attrs in parsed.attrs:  # the markup itself loads nothing from anywhere
        assert tag != "link"
        for key in ("src", "href"):
            assert not re.match(r"\s*(https?:)?//", attrs.get(key) or ""), (tag, attrs)
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*https?://""", _outside_scripts(page))
    text = " ".join(parsed.text)
    objective = f"{res.objective:.6g}" if np.isfinite(res.objective) else "–"
    assert f"objective ‖F(x) − t‖₁ {objective}" in text
    assert res.status in text and "nsmlib 0.1.0" in text and "Generated" in text


def _outside_scripts(page):
    return re.sub(r"<script\b.*?</script>", "", page, flags=re.S)


def test_sections_of_a_certified_design(pages, peaks, solved):
    res, t, page = pages["surrogate"]
    text = " ".join(_parse(page).text)
    assert "certified optimal" in text and "unstable ReLUs per hidden layer" in text
    assert f"{sum(res.unstable)} in all" in text
    for name in peaks.input_names:
        assert name in text
    for v in res.x:
        assert f"{v:.6g}" in text
    assert page.count('class="plotly-graph-div"') == 3  # target, trace, design
    assert "normalised wavelength" in page  # the surrogate's axis title in the figure
    by_name = html_report(res, t, surrogate="demo-peaks-2", network=peaks.network)
    assert "normalised wavelength" in by_name and peaks.input_names[0] in by_name


def test_no_design_says_so(pages):
    res, t, page = pages["no-design"]
    text = " ".join(_parse(page).text)
    assert "No design found" in text and "admit no design" in text
    assert page.count('class="plotly-graph-div"') == 1  # the target alone, no trace, no design
    assert "<p>a</p>" in page and "<p>b</p>" in page


class _Shifted:
    """The network plus one: tells whether the page re-simulates the prediction."""

    def __init__(self, net):
        self.net = net

    def forward(self, x):
        return self.net.forward(x) + 1.0


def test_prediction_is_resimulated_and_text_escaped(peaks, solved):
    res, t = solved
    nasty = ["<b>a</b>", "</script><i>"]
    page = html_report(
        res, t, title="<script>alert(1)</script> & co", input_names=nasty,
        network=_Shifted(peaks.network), notes="x < y",
    )  # fmt: skip
    parsed = _parse(page)
    assert not any(tag in ("b", "i") for tag, _ in parsed.attrs)
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in page and "x &lt; y" in page
    text = " ".join(parsed.text)
    assert f"{res.prediction[0] + 1.0:.6g}" in text


@pytest.mark.parametrize("where", ["missing-folder", "a-folder"])
def test_unwritable_paths_are_refused(tmp_path, where):
    path = tmp_path / "nope" / "r.html" if where == "missing-folder" else tmp_path
    with pytest.raises(InputError, match="cannot write the report"):
        check_report_path(path)
    with pytest.raises(InputError):
        write_report(path, "<html></html>")


def test_write_report(tmp_path, pages):
    page = pages["bare"][2]
    path = write_report(tmp_path / "r.html", page)
    assert path.read_text(encoding="utf-8") == page
