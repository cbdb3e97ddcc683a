"""Check cells of the course's exercises.

An exercise is three cells: the student's cell (tagged ``exercise``), which sets a name to
``...`` (Python's ``Ellipsis``) until the student writes an answer; a hidden cell (tagged
``solution``) that sets the answer only when ``SOLUTIONS`` is true; and a check cell that calls
:func:`check`::

    check("05.1", n_inks, lambda v: v == best_count, hint="count the inks of the optimum")

An answer still ``...`` is *not tried*: the check says so and the notebook runs on, so "Run all"
works before a student has done anything.  A wrong answer raises :class:`ExerciseError` with the
hint; in Jupyter it shows as that one message, without a traceback or the check's source
(:meth:`ExerciseError._render_traceback_`).  With ``NSM_REQUIRE_ANSWERS=1`` in the environment
(the test suite sets it, together with ``SOLUTIONS = True``) an untried answer is an error too,
so a missing solution cannot pass.

A check that takes a structured answer says what it expects with :class:`Expect`, so that an
answer of the wrong type or shape is told so plainly, before the test runs::

    check("01.2", size, same_size, expect=Expect.whole_numbers("binaries", "rows", "columns"),
          hint="...")
    # size = 42: "Exercise 01.2: expected a tuple (binaries, rows, columns) of three whole
    #             numbers, got int 42. ..."
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

REQUIRE_ENV = "NSM_REQUIRE_ANSWERS"


class ExerciseError(AssertionError):
    """A check cell's verdict: the answer does not hold yet (the message says why).

    IPython shows an exception through its ``_render_traceback_`` where it has one: this one
    renders as its message alone, so the student reads the hint, not the check's source.
    """

    def _render_traceback_(self) -> list[str]:
        return str(self).splitlines() or [type(self).__name__]


def _required() -> bool:
    return os.environ.get(REQUIRE_ENV, "").strip().lower() in ("1", "true", "yes")


_WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}


def _count(n: int) -> str:
    return _WORDS.get(n, str(n))


def _short(v: Any, width: int = 40) -> str:
    text = repr(v)
    return text if len(text) <= width else text[: width - 3] + "..."


def describe(value: Any) -> str:
    """A value as a check's message names it: its type, and its shape or a short repr
    (``int 42``, ``tuple of 2 items (1, 2)``, ``ndarray of shape (3, 4)``)."""
    kind = type(value).__name__
    shape = getattr(value, "shape", None)
    if isinstance(value, numbers.Number) or shape == ():  # numpy scalars too
        return f"{kind} {str(value) if shape == () else _short(value)}"
    if isinstance(shape, tuple):
        return f"{kind} of shape {shape}"
    if isinstance(value, tuple | list | set | frozenset | dict):
        n = len(value)
        items = "item" if n == 1 else "items"
        return f"{kind} of {n} {items} {_short(value)}"
    if callable(value) and not isinstance(value, type):
        return f"{kind} {getattr(value, '__name__', '')}".rstrip()
    return f"{kind} {_short(value)}"


def _real(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _whole(v: Any) -> bool:
    """An int or a numpy integer (not a bool, not a float such as 3.0: it cannot index)."""
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _sequence(v: Any) -> bool:
    """A tuple, a list, or a 1-d array."""
    return isinstance(v, tuple | list) or getattr(v, "ndim", None) == 1


@dataclass(frozen=True)
class Expect:
    """What a check expects an answer to be: a description (``"a tuple (binaries, rows,
    columns) of three whole numbers"``) and a test of type and shape only (whether the answer
    is *right* is the check's own test).  Build one with the constructors below, or pass a
    ``type`` (or a tuple of types) as ``expect=`` to :func:`check`."""

    description: str
    accepts: Callable[[Any], bool]

    @classmethod
    def whole_numbers(cls, *names: str) -> Expect:
        """A tuple (or list, or 1-d array) of ``len(names)`` whole numbers, in that order."""
        n = len(names)

        def ok(v):
            return _sequence(v) and len(v) == n and all(_whole(x) for x in v)

        return cls(f"a tuple ({', '.join(names)}) of {_count(n)} whole numbers", ok)

    @classmethod
    def numbers(cls, *names: str) -> Expect:
        """A tuple (or list, or 1-d array) of ``len(names)`` real numbers, in that order."""
        n = len(names)

        def ok(v):
            return _sequence(v) and len(v) == n and all(_real(x) for x in v)

        return cls(f"a tuple ({', '.join(names)}) of {_count(n)} numbers", ok)

    @classmethod
    def number(cls, what: str = "a number") -> Expect:
        """One real number (a Python or numpy float or int, not a bool)."""
        return cls(what, _real)

    @classmethod
    def whole_number(cls, what: str = "a whole number") -> Expect:
        """One whole number: an int or a numpy integer (not a bool, nor ``3.0``)."""
        return cls(what, _whole)

    @classmethod
    def boolean(cls) -> Expect:
        """``True`` or ``False`` (a numpy boolean too)."""
        import numpy as np

        return cls("True or False", lambda v: isinstance(v, bool | np.bool_))

    @classmethod
    def one_of(cls, *choices: Any) -> Expect:
        """One of ``choices`` (compared with ``==``)."""
        shown = ", ".join(repr(c) for c in choices)

        def ok(v):
            try:
                return any(bool(v == c) for c in choices)
            except (TypeError, ValueError):  # e.g. an array
                return False

        return cls(f"one of {shown}", ok)

    @classmethod
    def array(cls, shape: tuple[int | None, ...] | int, what: str = "") -> Expect:
        """An array (or nested list) of numbers of ``shape`` (``None``: any length there); a
        1-d shape may be given as its length."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)

        def ok(v):
            import numpy as np

            try:
                a = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                return False
            return a.ndim == len(shape) and all(
                s is None or s == t for s, t in zip(shape, a.shape, strict=True)
            )

        dims = " x ".join("any number" if s is None else str(s) for s in shape)
        text = f"{dims} numbers" if len(shape) == 1 else f"an array of shape ({dims}) of numbers"
        if len(shape) == 1:
            text = "an array of " + text
        return cls(f"{text}{f', {what}' if what else ''}", ok)

    @classmethod
    def function(cls, *args: str) -> Expect:
        """A function of the named arguments (checked by count where Python can tell)."""
        import inspect

        def ok(v):
            if not callable(v):
                return False
            try:
                inspect.signature(v).bind(*args)
            except TypeError:
                return False
            except ValueError:  # a builtin without a signature
                return True
            return True

        return cls(f"a function of {_count(len(args))} arguments ({', '.join(args)})", ok)

    @classmethod
    def mapping(cls, *keys: str) -> Expect:
        """A dict with (at least) the given keys."""
        shown = ", ".join(keys)

        def ok(v):
            return isinstance(v, Mapping) and all(k in v for k in keys)

        return cls(f"a dict with the keys {shown}", ok)

    @classmethod
    def set_of_whole_numbers(cls) -> Expect:
        """A set (or list or tuple) of whole numbers."""

        def ok(v):
            return isinstance(v, set | frozenset | list | tuple) and all(_whole(x) for x in v)

        return cls("a set of whole numbers", ok)

    @classmethod
    def of_type(cls, types: type | tuple[type, ...], what: str = "") -> Expect:
        """An instance of ``types`` (``what`` names it: ``"a variant name (a str)"``)."""
        ts = types if isinstance(types, tuple) else (types,)
        names = " or ".join(t.__name__ for t in ts)
        article = "an" if names[:1].lower() in "aeiou" else "a"
        return cls(what or f"{article} {names}", lambda v: isinstance(v, ts))


def _expectation(expect: Expect | type | tuple[type, ...] | None) -> Expect | None:
    if expect is None or isinstance(expect, Expect):
        return expect
    return Expect.of_type(expect)


def check(
    name: str,
    answer: Any,
    test: Callable[[Any], bool | str | None],
    *,
    hint: str,
    success: str = "that holds.",
    expect: Expect | type | tuple[type, ...] | None = None,
) -> bool:
    """Say whether an exercise's answer holds.

    Parameters
    ----------
    name
        The exercise's label, e.g. ``"05.1"``.
    answer
        The student's value; ``...`` while untried.
    test
        Called on the answer.  A true value (``True``, a numpy ``True``, or ``None``) means it
        holds; a false one means it does not (the hint is shown); a string means it does not
        and says why (shown before the hint).  An exception inside the test counts as a wrong
        answer and is reported by type and message, not as a traceback.
    hint
        What to try, shown when the answer does not hold or is untried.
    success
        Shown when it holds.  Do not print the answer's value here: the book shows this text.
    expect
        The answer's type and shape (:class:`Expect`, or a type): an answer that is not is
        told what was expected and what it got (``expected a tuple (binaries, rows, columns)
        of three whole numbers, got int 42``), and the test does not run.

    Returns
    -------
    bool
        ``True`` when the answer holds, ``False`` when it is untried.

    Raises
    ------
    ExerciseError
        When the answer does not hold, or is untried under ``NSM_REQUIRE_ANSWERS=1``.
    """
    expected = _expectation(expect)
    if answer is Ellipsis:
        if _required():
            raise ExerciseError(f"Exercise {name}: no answer given (still `...`). {hint}")
        print(f"Exercise {name}: not tried yet. Replace the `...` above and run again. {hint}")
        return False
    if expected is not None:
        try:
            fits = bool(expected.accepts(answer))
        except Exception:  # a strange answer may break the shape test too
            fits = False
        if not fits:
            raise ExerciseError(
                f"Exercise {name}: expected {expected.description}, got {describe(answer)}. {hint}"
            )
    try:
        verdict = test(answer)
    except Exception as err:  # a wrong answer may well break the test itself
        where = f" Expected {expected.description}." if expected is not None else ""
        raise ExerciseError(
            f"Exercise {name}: not yet ({type(err).__name__}: {err}).{where} {hint}"
        ) from None
    if isinstance(verdict, str):
        raise ExerciseError(f"Exercise {name}: not yet. {verdict} {hint}")
    try:
        holds = verdict is None or bool(verdict)  # numpy booleans count as booleans
    except Exception as err:  # e.g. an array of several truth values
        raise ExerciseError(
            f"Exercise {name}: the check returned {type(verdict).__name__}, not one truth value"
            f" ({err}). {hint}"
        ) from None
    if holds:
        print(f"Exercise {name}: well done, {success}")
        return True
    raise ExerciseError(f"Exercise {name}: not yet. {hint}")
