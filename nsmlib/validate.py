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


def number(value, name: str) -> float:
    """A real number (or its text), not NaN; infinities pass (the callers bound them)."""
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
    v = number(value, name)
    if not math.isfinite(v) or v != round(v):
        raise InputError(f"{name} must be a whole number, got {value!r}")
    return int(v)


def time_limit(value, name: str = "time_limit") -> float:
    """Seconds: finite and positive."""
    v = number(value, name)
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
    v = number(value, name)
    if not 0.0 <= v < 1.0:
        raise InputError(f"{name} must lie in [0, 1), got {value!r}")
    return v


def non_negative(value, name: str) -> float:
    """A finite number ``>= 0`` (an absolute tolerance)."""
    v = number(value, name)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def positive(value, name: str) -> float:
    """A finite number ``> 0``."""
    v = number(value, name)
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
        k = number(v, name)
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


VALUE_MAX = 1e6
"""Largest magnitude of a target entry, a box bound or a fixed sum.

The big-M rows of the MILP scale with the box: HiGHS's integrality tolerance (1e-6) times a
big-M of the box's size is how far a relaxed ReLU may drift, about 1 at this limit.  Beyond it
(measured: a 2-6-6-3 net on ``[-1e7, 1e7]``) HiGHS no longer certifies even tiny nets within
seconds, at 1e15 it rejects the model, and it reads 1e20 as infinite.  Every shipped surrogate's
box lies within ``[0, 70]`` and its outputs are of order 1: the limit is far beyond any physical
design."""

SEED_LIMIT = 2**32
"""Seeds are whole numbers in ``[0, 2**32)``, the range every random generator nsmlib uses
accepts."""


def magnitude(value, name: str):
    """A finite number, or array of numbers, each of magnitude at most :data:`VALUE_MAX`.

    Returns a float for a scalar, a float64 array otherwise; the message names ``name``, the
    first offending value and the limit."""
    import numpy as np

    if np.ndim(value) == 0:
        v = number(value, name)
        if not math.isfinite(v):
            raise InputError(f"{name} must be a finite number, got {value!r}")
        if abs(v) > VALUE_MAX:
            raise InputError(
                f"{name}: {v:g} is too large to solve (|value| must be at most {VALUE_MAX:g})"
            )
        return v
    arr = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} holds NaN or infinite values")
    big = np.flatnonzero(np.abs(arr) > VALUE_MAX)
    if big.size:
        v = float(arr.reshape(-1)[big[0]])
        flat = arr.reshape(-1)
        where = f" (entry {int(big[0])})" if np.any(flat != flat[0]) else ""
        raise InputError(
            f"{name}: {v:g}{where} is too large to solve (|value| must be at most {VALUE_MAX:g})"
        )
    return arr


def seed(value, name: str = "seed") -> int:
    """A random seed: a whole number in ``[0, 2**32)``."""
    v = _integer(value, name)
    if not 0 <= v < SEED_LIMIT:
        raise InputError(f"{name} must be a whole number from 0 to 2**32 - 1, got {value!r}")
    return v


_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")
_HOST = r"(?:[A-Za-z0-9_](?:[A-Za-z0-9_.-]*[A-Za-z0-9_])?|\[[0-9A-Fa-f:.]+\])"


def scheduler(address, name: str = "scheduler") -> str | None:
    """A Dask scheduler address: ``tcp://host:port`` (also ``tls://``, ``ucx://``, ``ws://``,
    ``wss://``), ``inproc://...`` or ``host:port`` (read as ``tcp://``).

    ``None`` stays ``None`` (no scheduler: a local cluster).  Nothing is connected to: this
    checks the form only, so that a typo is bad input before any cluster starts."""
    import re

    if address is None:
        return None
    if not isinstance(address, str):
        raise InputError(f"{name} must be an address such as tcp://host:8786, got {address!r}")
    text = address.strip()
    hint = "give an address such as tcp://host:8786 or host:8786"
    if not text:
        raise InputError(f"{name} is empty; {hint}")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "", text
    elif scheme.lower() not in _SCHEMES:
        raise InputError(
            f"{name} {address!r} has the unknown protocol {scheme!r} "
            f"(Dask speaks {', '.join(_SCHEMES)}); {hint}"
        )
    if scheme.lower() == "inproc":
        if not re.fullmatch(r"[^\s/]+(?:/[^\s/]+)*", rest):
            raise InputError(f"{name} {address!r} is not an inproc:// address")
        return text
    m = re.fullmatch(_HOST + r":(\d{1,5})", rest)  # Dask needs the port
    if m is None:
        raise InputError(f"{name} {address!r} is not a scheduler address; {hint}")
    if not 1 <= int(m.group(1)) <= 65535:
        raise InputError(f"{name} {address!r} has port {m.group(1)}, outside 1 .. 65535")
    return text
