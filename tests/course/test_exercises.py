"""The check cells' verdicts: held, untried, wrong, and untried under NSM_REQUIRE_ANSWERS; a
wrong answer shown as its message alone (no traceback), and answers of the wrong type or shape
told what was expected."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from nsmlib.course import ExerciseError, Expect, check
from nsmlib.course.exercises import describe


@pytest.mark.parametrize(
    ("answer", "verdict", "message"),
    [
        (3, True, "well done, that holds."),
        (3, None, "well done"),
        (3, np.True_, "well done"),
    ],
)
def test_an_answer_that_holds(answer, verdict, message, capsys) -> None:
    assert check("1.1", answer, lambda v: verdict, hint="h") is True
    assert message in capsys.readouterr().out


def test_untried_runs_on(capsys, monkeypatch) -> None:
    monkeypatch.delenv("NSM_REQUIRE_ANSWERS", raising=False)
    assert check("1.2", ..., lambda v: 1 / 0, hint="count the inks") is False
    out = capsys.readouterr().out
    assert "1.2: not tried yet" in out and "count the inks" in out


@pytest.mark.parametrize("flag", ["1", "true", "yes"])
def test_untried_fails_when_answers_are_required(flag, monkeypatch) -> None:
    monkeypatch.setenv("NSM_REQUIRE_ANSWERS", flag)
    with pytest.raises(ExerciseError, match="no answer given"):
        check("1.3", ..., lambda v: True, hint="h")


@pytest.mark.parametrize(
    ("test", "expected"),
    [
        (lambda v: False, r"1\.4: not yet\. try 3"),
        (lambda v: "the objective went up.", r"not yet\. the objective went up\. try 3"),
        (lambda v: v.no_such_attribute, r"not yet \(AttributeError: .*\)\. try 3"),
        (lambda v: np.False_, r"1\.4: not yet\. try 3"),
        (lambda v: np.array([True, False]), r"not one truth value .*try 3"),
    ],
)
def test_a_wrong_answer_says_why(test, expected) -> None:
    with pytest.raises(ExerciseError, match=expected):
        check("1.4", 2, test, hint="try 3")


def test_the_verdict_is_an_assertion() -> None:
    """A notebook's "Run all" stops at a wrong answer as at any failed assert."""
    assert issubclass(ExerciseError, AssertionError)


# --- what a student sees: the hint, not a traceback ------------------------------------------


def _failure(answer, test, **kw) -> ExerciseError:
    with pytest.raises(ExerciseError) as info:
        check("01.2", answer, test, hint="Sum the counts over both layers.", **kw)
    return info.value


def test_the_verdict_renders_as_its_message_alone() -> None:
    err = _failure(2, lambda v: "the rows differ.")
    lines = err._render_traceback_()
    assert lines == ["Exercise 01.2: not yet. the rows differ. Sum the counts over both layers."]
    assert not any("Traceback" in line or "File " in line for line in lines)


def test_ipython_shows_the_hint_without_the_checks_source(capsys) -> None:
    """IPython's own display hook for exceptions, the one Jupyter's kernel uses."""
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    try:
        shell.run_cell(
            "from nsmlib.course import Expect, check\n"
            "def same_size(answer):\n"
            "    return 'the rows differ.'\n"
            "check('01.2', 42, same_size, hint='Sum the counts.',\n"
            "      expect=Expect.whole_numbers('binaries', 'rows', 'columns'))\n"
        )
    finally:
        InteractiveShell.clear_instance()
    out = capsys.readouterr()
    shown = out.out + out.err
    assert "expected a tuple (binaries, rows, columns) of three whole numbers, got int 42" in shown
    assert "Traceback" not in shown and "same_size" not in shown and "def " not in shown


def test_a_failing_check_in_a_notebook_shows_one_short_message(tmp_path, monkeypatch) -> None:
    """A real kernel runs a check cell that fails: its error output is the message alone."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel", reason="ipykernel is not installed: no python3 kernel")
    repo = Path(__file__).resolve().parents[2]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(repo),
                       os.environ.get("PYTHONPATH")])))  # fmt: skip
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    monkeypatch.delenv("NSM_REQUIRE_ANSWERS", raising=False)
    cells = [
        "from nsmlib.course import Expect, check\nsize = 42",
        "def same_size(answer):\n"
        "    wrong = [k for k, a in zip(('binaries', 'rows', 'columns'), answer)]\n"
        "    return not wrong\n"
        "\n"
        "check('01.2', size, same_size, hint='Sum the counts over both layers.',\n"
        "      expect=Expect.whole_numbers('binaries', 'rows', 'columns'))",
        "check('1.9', 2, lambda v: v == 3, hint='try 3')",
        "print('ran on')",
    ]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}  # fmt: skip
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=120, allow_errors=True,
                                     resources={"metadata": {"path": str(tmp_path)}})  # fmt: skip
    client.execute()
    errors = [o for c in nb.cells for o in c.outputs if o.output_type == "error"]
    assert len(errors) == 2
    first, second = errors
    assert first.ename == "ExerciseError"
    assert first.traceback == [
        "Exercise 01.2: expected a tuple (binaries, rows, columns) of three whole numbers, got "
        "int 42. Sum the counts over both layers."
    ]
    assert second.traceback == ["Exercise 1.9: not yet. try 3"]
    joined = "\n".join(first.traceback + second.traceback)
    assert "Traceback" not in joined and "same_size" not in joined and "lambda" not in joined
    assert not nb.cells[3].outputs or "ran on" in nb.cells[3].outputs[0].get("text", "")


# --- the expected type and shape ---------------------------------------------------------------


def test_exercise_01_2_says_what_it_expected() -> None:
    """`size = 42` once gave only "TypeError: 'int' object is not iterable"."""

    def same_size(answer):  # the check of notebook 01, which zips the answer
        return all(a == b for a, b in zip(answer, (1, 2, 3), strict=True))

    err = _failure(42, same_size, expect=Expect.whole_numbers("binaries", "rows", "columns"))
    assert str(err) == (
        "Exercise 01.2: expected a tuple (binaries, rows, columns) of three whole numbers, "
        "got int 42. Sum the counts over both layers."
    )
    assert "iterable" not in str(err)
    assert check("01.2", (1, 2, 3), same_size, hint="h",
                 expect=Expect.whole_numbers("binaries", "rows", "columns"))  # fmt: skip


@pytest.mark.parametrize(
    ("expect", "good", "bad", "message"),
    [
        (Expect.whole_numbers("b", "r", "c"), [(1, 2, 3), [np.int64(1), 2, 3], np.arange(3)],
         [(1, 2), (1, 2, 3.0), (1, True, 3), "123"],
         "expected a tuple (b, r, c) of three whole numbers"),
        (Expect.numbers("l", "u"), [(0.5, 1), np.array([0.1, 0.2])], [(1,), ("a", 1), 3.0],
         "expected a tuple (l, u) of two numbers"),
        (Expect.number(), [1, 2.5, np.float64(0.1)], [True, "1", None, (1,)],
         "expected a number"),
        (Expect.whole_number("a box id"), [3, np.int32(4)], [3.0, True, "3"],
         "expected a box id"),
        (Expect.boolean(), [True, np.False_], [1, "True"], "expected True or False"),
        (Expect.one_of("above", "below"), ["above"], ["Above", ["above"], np.array([1, 2])],
         "expected one of 'above', 'below'"),
        (Expect.array(31), [np.zeros(31), [0.0] * 31], [np.zeros((1, 31)), np.zeros(30), "x"],
         "expected an array of 31 numbers"),
        (Expect.array((None, 4)), [np.zeros((2, 4))], [np.zeros(4)],
         "expected an array of shape (any number x 4) of numbers"),
        (Expect.function("a", "h", "z"), [lambda a, h, z: True], [lambda a: 1, 3],
         "expected a function of three arguments (a, h, z)"),
        (Expect.mapping("population", "generations"), [{"population": 4, "generations": 2}],
         [{"population": 4}, (4, 2)], "expected a dict with the keys population, generations"),
        (Expect.set_of_whole_numbers(), [{1, 2}, [0], set()], [{1.5}, 3],
         "expected a set of whole numbers"),
        (str, ["plain"], [3], "expected a str"),
    ],
)  # fmt: skip
def test_expected_types_and_shapes(expect, good, bad, message) -> None:
    for answer in good:
        assert check("2.1", answer, lambda v: True, hint="h", expect=expect), answer
    for answer in bad:
        with pytest.raises(ExerciseError, match=re.escape(message) + ", got ") as info:
            check("2.1", answer, lambda v: True, hint="h", expect=expect)
        assert str(info.value).endswith(". h"), info.value


@pytest.mark.parametrize(
    ("answer", "described"),
    [
        (42, "int 42"),
        ((1, 2), "tuple of 2 items (1, 2)"),
        (np.zeros((3, 4)), "ndarray of shape (3, 4)"),
        (np.float64(0.5), "float64 0.5"),
        ("x" * 80, "str 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx..."),
    ],
)
def test_an_answer_is_described_by_type_and_shape(answer, described) -> None:
    assert describe(answer) == described


def test_the_test_does_not_run_on_a_misshapen_answer() -> None:
    ran = []
    with pytest.raises(ExerciseError, match="got int 42"):
        check("3.1", 42, ran.append, hint="h", expect=Expect.numbers("l", "u"))
    assert ran == []


def test_a_test_that_breaks_names_what_was_expected() -> None:
    with pytest.raises(ExerciseError, match=r"\(ZeroDivisionError: .*\)\. Expected a number\. h"):
        check("3.2", 1, lambda v: 1 / 0, hint="h", expect=Expect.number())
