"""The course map: what each lesson teaches, what it needs, its app and its run times.

One row per numbered notebook, the single source of the README's course table and of the
book's index (:mod:`nsmlib.course.book`); ``tests/course/test_syllabus.py`` checks that the
README's table says the same.  ``needs`` names concepts first, then the lessons that teach
them.  ``quick`` is the wall time of the quick run on a 2-core machine with two CPU-bound
processes beside the lesson (as on a class server during a lab, and as ``make test`` runs it;
``benchmarks/course_times.py`` measures it), ``full`` the full run's on the same machine when
quiet, both with one solver thread.  ``student`` is the time a student spends on the lesson,
an estimate that :func:`student_minutes` computes from the notebook itself.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Lesson:
    """One row of the course map."""

    number: str
    title: str
    learn: str
    needs: str
    app: str
    quick: str
    full: str
    student: str


SYLLABUS: tuple[Lesson, ...] = (
    Lesson("01", "A ReLU network is a mixed-integer program",
           "linear pieces, the big-M formulation, one certified inversion checked against a "
           "dense grid",
           "Python, linear programming", "01",
           "24 s", "18 s", "65 min"),
    Lesson("02", "Surrogates of physical processes",
           "the three processes (halftone, nanosphere, contoning), training a surrogate, its "
           "held-out error",
           "least-squares training of a network; 01", "—",
           "32 s", "30 s", "75 min"),
    Lesson("03", "Spectral separation",
           "the paper's gray ramp on 4 and 44 inks, certificates, prints under three illuminants",
           "the L1 objective as an LP, optimality gaps; 01, 02", "01, 03",
           "28 s", "2.4 min", "50 min"),
    Lesson("04", "Bounds and stable neurons",
           "interval, LP and MILP bounds (CROWN comes in 10); stable ReLUs cost no binary; "
           "soundness by sampling",
           "big-M, LP relaxations; 01", "01 (bound picker)",
           "36 s", "2.5 min", "55 min"),
    Lesson("05", "Material selection",
           "at most D of K inks shared by many targets (eq. 6), against brute force and a "
           "genetic algorithm; the Fig. 4 sweep over the number of inks",
           "binary indicator constraints, combinatorial search; 03, 04", "02",
           "35 s", "1.5 min", "65 min"),
    Lesson("06", "Integer-constrained design",
           "10 nm grids and integer layer counts, integer optimum vs rounding (Fig. 5)",
           "integer variables, rounding; 04", "01 (integer vs rounded)",
           "38 s", "2.3 min", "55 min"),
    Lesson("07", "Robustness",
           "the certified worst case of a design under perturbation (eq. 9)",
           "maximising over a box, bounds; 04", "05",
           "21 s", "80 s", "50 min"),
    Lesson("08", "Gradient vs MILP on the gray ramp",
           "neural adjoint and tandem against the exact solve (Fig. 2)",
           "gradient descent, local optima; 03", "03",
           "24 s", "2.2 min", "45 min"),
    Lesson("09", "The hybrid",
           "gradient designs handed to a running MILP (Fig. 6)",
           "incumbents and dual bounds of branch-and-bound; 08", "03 (runs overlaid)",
           "44 s", "2.6 min", "45 min"),
    Lesson("10", "Branch and bound, seen",
           "nsmlib's branch-and-bound on input boxes, drawn step by step",
           "branching, pruning by bounds; 04", "04",
           "29 s", "103 s", "65 min"),
    Lesson("11", "Many targets at once",
           "batches on Dask workers, resumable from the command line",
           "independent tasks, a scheduler and workers; 03", "—",
           "27 s", "81 s", "40 min"),
    Lesson("12", "Robust designs",
           "a convolutional metasurface surrogate read layer by layer, Fig. 7",
           "convolutions as matrices, worst cases; 07, 11", "05",
           "38 s", "2.6 min", "45 min"),
    Lesson("13", "Scalability",
           "time to certify and unstable ReLUs against depth (6-12 x 50) and width (100-400), "
           "MILP and branch-and-bound (Fig. 8), on a family trained with one recipe",
           "how binaries grow with a net; 04, 10", "—",
           "42 s", "2.7 min", "45 min"),
    Lesson("14", "Branching on z",
           "the paper's branching on the ReLU binaries (one LP per node) beside nsmlib's input "
           "splitting, on the same toy (Fig. 1, right)",
           "LP duality, branching on binaries; 01, 10", "04",
           "13 s", "25 s", "55 min"),
)  # fmt: skip


def lesson(number: str) -> Lesson | None:
    """The course map's row of lesson ``number`` (``"01"``...), ``None`` when it has none."""
    return next((x for x in SYLLABUS if x.number == number), None)


#: the estimate of :func:`student_minutes`: words read a minute, minutes per code cell run
#: and read, minutes per exercise tried
WORDS_PER_MINUTE, MINUTES_PER_CELL, MINUTES_PER_EXERCISE = 100, 0.5, 12


def student_minutes(nb: dict) -> int:
    r"""The minutes a student spends on notebook ``nb`` (its JSON), to the nearest 5.

    .. math::

        T = \frac{\text{words of prose}}{100} + 0.5\,n_\text{code cells}
            + 12\,n_\text{exercises}

    An estimate for planning a class: the prose and its math read carefully, every cell run
    and its output looked at, every exercise tried, got wrong once and then right.
    """
    cells = nb["cells"]
    words = sum(len("".join(c["source"]).split()) for c in cells if c["cell_type"] == "markdown")
    code = sum(c["cell_type"] == "code" for c in cells)
    exercises = sum("exercise" in c.get("metadata", {}).get("tags", []) for c in cells)
    t = words / WORDS_PER_MINUTE + MINUTES_PER_CELL * code + MINUTES_PER_EXERCISE * exercises
    return int(5 * round(t / 5))


def readme_table() -> str:
    """The course table as the README prints it (a markdown table)."""
    head = (
        "| # | notebook | you learn | needs | app | quick run, busy | full run | student |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )
    rows = "".join(
        f"| {x.number} | {x.title} | {x.learn} | {x.needs} | {x.app} | {x.quick} | {x.full} |"
        f" {x.student} |\n"
        for x in SYLLABUS
    )
    return head + rows
