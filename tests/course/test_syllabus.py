"""The course map: one row per numbered notebook, the README's table says the same."""

from __future__ import annotations

import json
from pathlib import Path

from nsmlib.course import book
from nsmlib.course.syllabus import SYLLABUS, lesson, readme_table

README = Path(__file__).resolve().parents[2] / "README.md"


def test_every_numbered_notebook_has_one_row_with_its_title() -> None:
    notebooks = book.numbered()
    assert [x.number for x in SYLLABUS] == [p.name[:2] for p in notebooks]
    for x, path in zip(SYLLABUS, notebooks, strict=True):
        title, _ = book._title_and_intro(json.loads(path.read_text(encoding="utf-8")))
        assert x.title.split(":")[0] in title, (x.title, title)
        assert x.learn and x.needs and x.app and "/" in x.times


def test_the_readme_table_is_the_course_map() -> None:
    assert readme_table() in README.read_text(encoding="utf-8")


def test_a_lesson_without_a_row_is_none() -> None:
    assert lesson("01").number == "01" and lesson("99") is None
