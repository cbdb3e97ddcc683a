"""The course map: one row per numbered notebook, the README's table says the same."""

from __future__ import annotations

import json
from pathlib import Path

from nsmlib.course import book
from nsmlib.course.syllabus import SYLLABUS, lesson, readme_table, student_minutes

README = Path(__file__).resolve().parents[2] / "README.md"


def test_every_numbered_notebook_has_one_row_with_its_title() -> None:
    notebooks = book.numbered()
    assert [x.number for x in SYLLABUS] == [p.name[:2] for p in notebooks]
    for x, path in zip(SYLLABUS, notebooks, strict=True):
        title, _ = book._title_and_intro(json.loads(path.read_text(encoding="utf-8")))
        assert x.title.split(":")[0] in title, (x.title, title)
        assert x.learn and x.needs and x.app and x.quick and x.full and x.student


def test_the_student_time_is_the_estimate_of_each_notebook() -> None:
    for x, path in zip(SYLLABUS, book.numbered(), strict=True):
        minutes = student_minutes(json.loads(path.read_text(encoding="utf-8")))
        assert x.student == f"{minutes} min", (x.number, x.student, minutes)


def test_the_student_estimate_counts_prose_cells_and_exercises() -> None:
    md = {"cell_type": "markdown", "source": ["word " * 1000], "metadata": {}}
    code = {"cell_type": "code", "source": ["x = 1"], "metadata": {}}
    ex = {"cell_type": "code", "source": ["x = ..."], "metadata": {"tags": ["exercise"]}}
    assert student_minutes({"cells": [md]}) == 10
    assert student_minutes({"cells": [md, *[code] * 10, ex, ex]}) == 40  # 10 + 6 + 24, rounded


def test_each_notebook_states_the_times_of_the_course_map() -> None:
    for x, path in zip(SYLLABUS, book.numbered(), strict=True):
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        params = next(c for c in cells if "parameters" in c["metadata"].get("tags", []))
        first = params["source"][0]
        assert f"(~{x.quick} busy)" in first and f"(~{x.full} quiet)" in first, (x.number, first)


def test_the_quick_times_fit_a_lab() -> None:
    # the measured quick runs beside two busy processes are at most a minute each
    for x in SYLLABUS:
        value, unit = x.quick.split()
        assert unit == "s" and float(value) <= 60, (x.number, x.quick)


def test_the_readme_table_is_the_course_map() -> None:
    assert readme_table() in README.read_text(encoding="utf-8")


def test_a_lesson_without_a_row_is_none() -> None:
    assert lesson("01").number == "01" and lesson("99") is None
