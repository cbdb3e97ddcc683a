"""``make book``: the course as a static site, built and opened in headless Chromium.

One lesson is executed as a student first meets it (quick mode, exercises untried) and its page
is opened from disk: every figure draws and every formula is typeset, with plotly.js and
MathJax from beside the page and no request leaving the folder.  Every numbered notebook is
converted (unexecuted, which is fast) to check the course map; a lesson that fails becomes a
page that says so, and the build goes on.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest

from nsmlib.course import book

FIRST = book.NOTEBOOKS / "01-relu-network-is-a-milp.ipynb"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> tuple[Path, list[dict]]:
    pytest.importorskip("papermill")
    pytest.importorskip("nbconvert")
    out = tmp_path_factory.mktemp("book")
    return out, book.build(out, [FIRST], timeout=300)


def _solution_sources(notebook: Path) -> list[str]:
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    return ["".join(c["source"]) for c in cells if "solution" in c["metadata"].get("tags", [])]


@pytest.mark.slow
def test_the_lesson_page_has_no_solutions(site) -> None:
    out, lessons = site
    (lesson,) = lessons
    assert lesson["number"] == "01" and lesson["title"].startswith("01")
    assert isinstance(lesson["seconds"], float) and lesson["figures"] >= 1
    text = (out / lesson["page"]).read_text(encoding="utf-8")
    solutions = _solution_sources(FIRST)
    assert solutions, "notebook 01 has solution cells"
    assert "celltag_exercise" in text and "celltag_solution" not in text
    words = html.unescape(re.sub(r"<[^>]+>", "", text))  # the page as a reader sees it
    for s in solutions:
        body = max(s.strip().splitlines()[1:], key=len).strip()  # the longest answer line
        assert body and body not in words, body
    assert "not tried yet" in text  # the check cells ran with the exercises untried
    assert "injected-parameters" not in text
    assert "require.min.js" not in text and 'src="plotly.min.js"' in text
    assert (out / "plotly.min.js").stat().st_size > 1_000_000
    index = (out / "index.html").read_text(encoding="utf-8")
    assert f"href='{lesson['page']}'" in index


@pytest.mark.slow
def test_every_lesson_is_on_the_course_map(tmp_path) -> None:
    pytest.importorskip("nbconvert")
    from nsmlib.course.syllabus import lesson

    notebooks = book.numbered()
    lessons = book.build(tmp_path, execute_notebooks=False)
    assert [x["page"] for x in lessons] == [p.with_suffix(".html").name for p in notebooks]
    index = (tmp_path / "index.html").read_text(encoding="utf-8")
    for x in lessons:
        assert (tmp_path / x["page"]).is_file()
        assert f"href='{x['page']}'" in index and x["title"] in index
        row = lesson(x["number"])
        for column in (row.learn, row.needs, row.app, row.quick, row.full, row.student):
            assert html.escape(column) in index, column
    # the introductions are whole and rendered: notebook 04's list after "two jobs" is there
    words = html.unescape(re.sub(r"<[^>]+>", "", index))
    assert "They do two jobs:" in words and "they decide the binaries." in words
    assert "<strong>they decide the binaries.</strong>" in index
    assert "**" not in words  # markdown rendered, formulas kept for MathJax
    assert "$l^l_j \\le a^l_j(x) \\le u^l_j$" in words


FAILING = {
    "cells": [
        {"cell_type": "markdown", "id": "a", "metadata": {},
         "source": ["# 99 · A lesson that fails\n", "\n", "Its *introduction*, $x_1$.\n"]},
        {"cell_type": "code", "id": "b", "metadata": {"tags": ["parameters"]},
         "execution_count": None, "outputs": [], "source": ["QUICK = False\nSOLUTIONS = False"]},
        {"cell_type": "code", "id": "c", "metadata": {}, "execution_count": None,
         "outputs": [], "source": ["print('before')\nraise ValueError('the check broke')"]},
        {"cell_type": "code", "id": "d", "metadata": {}, "execution_count": None,
         "outputs": [], "source": ["print('never')"]},
    ],
    "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                "language": "python"}},
    "nbformat": 4, "nbformat_minor": 5,
}  # fmt: skip


def test_a_failing_lesson_becomes_a_page_and_the_book_goes_on(tmp_path, capsys) -> None:
    pytest.importorskip("papermill")
    src = tmp_path / "notebooks"
    src.mkdir()
    bad = src / "99-fails.ipynb"
    bad.write_text(json.dumps(FAILING), encoding="utf-8")
    out = tmp_path / "site"
    assert book.main(["--out", str(out), str(bad), "--timeout", "300"]) == 1
    captured = capsys.readouterr()
    assert "1 failed" in captured.out and "the check broke" in captured.err
    text = (out / "99-fails.html").read_text(encoding="utf-8")
    words = html.unescape(re.sub(r"<[^>]+>", "", text))
    assert "This lesson failed while the book was built" in words
    assert "ValueError" in words and "the check broke" in words and "before" in words
    index = (out / "index.html").read_text(encoding="utf-8")
    assert "href='99-fails.html'" in index and "failed in this build" in index
    assert "A lesson that fails" in index and "<em>introduction</em>" in index


def test_the_book_command_names_a_missing_notebook(tmp_path, capsys) -> None:
    assert book.main(["--out", str(tmp_path), str(tmp_path / "nope.ipynb")]) == 2
    assert "no such notebook" in capsys.readouterr().err


def test_the_page_draws_offline(site, browser) -> None:
    out, lessons = site
    page = browser.new_page()
    errors: list[str] = []
    outside: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on(
        "request",  # about:blank and data: URLs stay in the page; anything else must be ours
        lambda r: (
            None if r.url.startswith((out.as_uri(), "about:", "data:")) else outside.append(r.url)
        ),
    )
    try:
        page.goto((out / lessons[0]["page"]).as_uri())
        page.wait_for_function(
            "n => [...document.querySelectorAll('.plotly-graph-div')]"
            ".filter(d => d.querySelector('.main-svg')).length >= n",
            arg=lessons[0]["figures"],
            timeout=60_000,
        )
        drawn = page.evaluate(
            "() => [...document.querySelectorAll('.plotly-graph-div')]"
            ".filter(d => d.querySelector('.main-svg')).length"
        )
        assert drawn == lessons[0]["figures"], (drawn, lessons[0]["figures"])
        assert page.evaluate("() => typeof window.Plotly") == "object"
        # MathJax, from beside the page, typesets every formula
        page.wait_for_function(
            "() => window.MathJax && MathJax.Hub && MathJax.Hub.queue.pending === 0"
            " && document.querySelectorAll('.MathJax_Display, .MathJax').length > 0",
            timeout=120_000,
        )
        typeset = page.evaluate(
            "() => document.querySelectorAll('script[type^=\"math/tex\"]').length"
        )
        assert typeset >= 10, typeset
        raw = page.evaluate(
            "() => [...document.querySelectorAll('.jp-MarkdownOutput')]"
            ".map(e => e.innerText).join(' ')"
        )
        assert "Math Processing Error" not in page.evaluate("() => document.body.innerText")
        assert "$$" not in raw and "\\max(" not in raw, raw[:500]
    finally:
        page.close()
    assert not [e for e in errors if "Plotly" in e or "plotly" in e], errors
    assert not outside, outside
