"""A busy machine on purpose: CPU-bound processes beside the lessons, as in a lab.

A class server runs many kernels on few cores, so every lesson's quick run must pass, and stay
fit for a lab, while other processes take the CPU.  :func:`busy` starts ``n`` processes that
spin until they are stopped; the notebook tests run inside it when ``NSM_TEST_LOAD=n`` is set
(``make test`` sets 2), and ``benchmarks/course_times.py`` measures the lessons' run times in
it (the times of :data:`nsmlib.course.syllabus.SYLLABUS`).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator

#: the environment variable that asks the notebook tests for busy processes beside them
LOAD_ENV = "NSM_TEST_LOAD"
#: at most this many busy processes (a typo such as 200 must not stall the machine)
MAX_LOAD = 16

_SPIN = "while True: pass"


def load_from_env(environ: dict[str, str] | None = None) -> int:
    """The number of busy processes :data:`LOAD_ENV` asks for (0 when unset or empty).

    Raises
    ------
    ValueError
        When the value is not a whole number in ``0 .. MAX_LOAD``.
    """
    raw = (os.environ if environ is None else environ).get(LOAD_ENV, "").strip()
    if not raw:
        return 0
    try:
        n = int(raw)
    except ValueError:
        raise ValueError(f"{LOAD_ENV}={raw!r}: give a whole number of busy processes") from None
    if not 0 <= n <= MAX_LOAD:
        raise ValueError(f"{LOAD_ENV}={n}: give 0 to {MAX_LOAD} busy processes")
    return n


@contextlib.contextmanager
def busy(n: int) -> Iterator[list[subprocess.Popen]]:
    """Run ``n`` CPU-bound processes for the duration of the ``with`` block.

    Each is a Python interpreter spinning in ``while True: pass`` at normal priority.  They are
    stopped (by their own handles, never by name) when the block ends, also on an error.

    Parameters
    ----------
    n
        How many (0: none, the block runs on a quiet machine).

    Yields
    ------
    list of subprocess.Popen
        The running processes.
    """
    if not 0 <= n <= MAX_LOAD:
        raise ValueError(f"busy: give 0 to {MAX_LOAD} processes, not {n}")
    procs: list[subprocess.Popen] = []
    try:
        for _ in range(n):
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-c", _SPIN],
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()
