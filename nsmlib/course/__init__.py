"""The notebooks as a course: exercise checks, the paper's stated numbers beside ours, the book.

* :func:`check` is what a notebook's check cell calls after a cell tagged ``exercise``: it
  says whether the student's answer holds, with a friendly message (an :class:`ExerciseError`
  when it does not, which Jupyter shows as that message alone, without a traceback), and with
  ``expect=`` (an :class:`Expect`) what type and shape of answer it expects;
* :func:`beside` sets the paper's stated numbers for one experiment (:data:`PAPER`) next to
  ours, in a cell tagged ``paper``: each of ours an :class:`Ours` that says whether it is
  certified, stopped at a limit with a gap, or a heuristic, and bars only where both sides
  measure the same thing;
* :mod:`nsmlib.course.book` builds the static site of the executed notebooks (``make book``).

Solutions live in each notebook's hidden cells tagged ``solution``, which run only when the
parameters cell sets ``SOLUTIONS = True`` (papermill does so in ``make test``).
"""

from __future__ import annotations

from nsmlib.course.exercises import ExerciseError, Expect, check
from nsmlib.course.paper import Beside, Ours, Row, beside
from nsmlib.course.stated import PAPER, PaperExperiment, PaperNumber

__all__ = [
    "PAPER",
    "Beside",
    "ExerciseError",
    "Expect",
    "Ours",
    "PaperExperiment",
    "PaperNumber",
    "Row",
    "beside",
    "check",
]
