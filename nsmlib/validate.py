"""One validation layer for the numeric options of the command line and the Python API.

Each check takes the value and the name the caller knows it by (``--time-limit`` on the command
line, ``time_limit`` in Python) and returns the value as the library uses it, or raises
:class:`~nsmlib.errors.InputError` with one sentence that names the option, the value and the
rule it breaks.  Nothing here allocates in proportion to the value it checks.
"""

from __future__ import annotations

import math
import os
from numbers import Real

from nsmlib.errors import InputError

GRID_MAX_STEPS = 1_000_000
"""Most grid steps one input may have: finer grids are continuous for any practical purpose,
and enumeration would allocate ``steps + 1`` values per input."""


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (Real, str)):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if math.isnan(v):
        raise InputError(f"{name} must be a number, got NaN")
    return v


def _integer(value, name: str) -> int:
    v = _number(value, name)
    if not math.isfinite(v) or v != round(v):
        raise InputError(f"{name} must be a whole number, got {value!r}")
    return int(v)


def time_limit(value, name: str = "time_limit") -> float:
    """Seconds: finite and positive."""
    v = _number(value, name)
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be a positive, finite number of seconds, got {value!r}")
    return v


def cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def threads(value, name: str = "threads") -> tuple[int | None, str]:
    """Threads: ``None`` (the solver's default) or at least 1, capped at the machine's cores.

    Returns the count and a note (empty unless the count was capped)."""
    if value is None:
        return None, ""
    v = _integer(value, name)
    if v < 1:
        raise InputError(f"{name} must be at least 1, got {value!r}")
    n = cores()
    if v > n:
        return n, f"{name} capped at {n}, the machine's cores (asked for {v})"
    return v, ""


def gap(value, name: str = "mip_gap") -> float:
    """A relative gap in ``[0, 1)``."""
    v = _number(value, name)
    if not 0.0 <= v < 1.0:
        raise InputError(f"{name} must lie in [0, 1), got {value!r}")
    return v


def non_negative(value, name: str) -> float:
    """A finite number ``>= 0`` (an absolute tolerance)."""
    v = _number(value, name)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def positive(value, name: str) -> float:
    """A finite number ``> 0``."""
    v = _number(value, name)
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be a positive, finite number, got {value!r}")
    return v


def count(value, name: str) -> int:
    """A whole number ``>= 1`` (workers, jobs)."""
    v = _integer(value, name)
    if v < 1:
        raise InputError(f"{name} must be at least 1, got {value!r}")
    return v


def select(value, inputs: int, name: str = "select") -> int | None:
    """How many inputs may be non-zero: ``None`` or ``1 .. inputs``."""
    if value is None:
        return None
    v = _integer(value, name)
    if not 1 <= v <= inputs:
        raise InputError(f"{name} must be between 1 and the {inputs} inputs, got {value!r}")
    return v


def grid_steps(values, name: str = "grid") -> list[int]:
    """Grid steps per input: whole numbers, ``0`` (continuous) or ``1 .. GRID_MAX_STEPS``."""
    out = []
    for v in values:
        k = _number(v, name)
        if not math.isfinite(k) or k != round(k) or k < 0:
            raise InputError(
                f"{name} steps must be non-negative whole numbers (0 = continuous), got {v!r}"
            )
        if k > GRID_MAX_STEPS:
            raise InputError(
                f"{name} of {k:.6g} steps per input is over the limit of {GRID_MAX_STEPS}; "
                "leave the input continuous instead"
            )
        out.append(int(k))
    return out
