"""Caps on what reading a model may allocate, checked from declared shapes before any array.

A model file of a hundred bytes can declare a tensor of a billion values, or an operator whose
affine map is a dense matrix of many gigabytes (an elementwise ``Add`` on a wide input, a
convolution on a large image, huge pads).  Every reader computes the size of each matrix it is
about to build (rows x columns of a dense map; the nonzeros of a convolution or pooling) from
the declared shapes and checks it here first, so such a file is refused in milliseconds with an
:class:`~nsmlib.errors.InputError` that names the node, and memory stays flat.

The caps (:class:`ReadLimits`):

* :data:`MAX_MATRIX_ENTRIES` entries in any one matrix a reader builds (2**24, a 4096 x 4096
  layer: 128 MiB of float64), and as many nonzeros in any one convolution or pooling;
* :data:`MAX_TOTAL_ENTRIES` weights and biases in the whole network (50 million: 400 MB).
  Reading composes at most a few matrices at a time, so the peak stays near
  ``8 * (MAX_TOTAL_ENTRIES + 3 * MAX_MATRIX_ENTRIES)`` bytes, about 0.8 GB, under 1.5 GB with
  the interpreter, numpy and protobuf (torch adds its own few hundred MB when it is imported);
* :data:`MAX_ABS_WEIGHT` on the magnitude of every stored weight (1e30): a product of two
  such numbers, and sums of millions of them, stay far inside float64 (about 1.8e308), while
  a float32 3e38 times anything above 6 overflows.  No trained network comes near it; a larger
  value is a corrupt or hostile file.

They hold for :func:`nsmlib.io.read_network` and every reader, the command line included.
Override them per call (``read_network(path, limits=ReadLimits(...))``), for a block of code
(``with using(ReadLimits(...)):``), for a process through ``NSM_READ_MATRIX_ENTRIES`` and
``NSM_READ_TOTAL_ENTRIES``, or by assigning the module constants.  App 1 reads uploads with
tighter caps, its parameter cap for both (:mod:`nsmlib.apps.upload`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

from nsmlib.errors import InputError

#: default cap on the entries of any one matrix a reader builds (and on a convolution's or
#: pooling's nonzeros): 2**24, a 4096 x 4096 float64 matrix of 128 MiB
MAX_MATRIX_ENTRIES = 2**24
#: default cap on all the weights and biases of a network read (400 MB of float64)
MAX_TOTAL_ENTRIES = 50_000_000
#: the largest magnitude a stored weight, bias or constant may have
MAX_ABS_WEIGHT = 1e30
_ENV_MATRIX, _ENV_TOTAL = "NSM_READ_MATRIX_ENTRIES", "NSM_READ_TOTAL_ENTRIES"


@dataclass(frozen=True)
class ReadLimits:
    """Caps on one read (see the module's text).

    Parameters
    ----------
    matrix_entries
        Most entries of any one matrix built while reading (rows x columns), and most
        nonzeros of one convolution or pooling.
    total_entries
        Most weights and biases of the whole network.
    max_abs_weight
        Largest magnitude of a stored weight, bias or constant.
    source
        Where the caps come from, quoted in refusals (an environment variable, a setting).
    """

    matrix_entries: int = MAX_MATRIX_ENTRIES
    total_entries: int = MAX_TOTAL_ENTRIES
    max_abs_weight: float = MAX_ABS_WEIGHT
    source: str = ""

    def __post_init__(self) -> None:
        if int(self.matrix_entries) < 1 or int(self.total_entries) < 1:
            raise InputError("read caps must be positive")
        if not (np.isfinite(self.max_abs_weight) and self.max_abs_weight > 0):
            raise InputError("max_abs_weight must be a positive finite number")


class LimitError(InputError):
    """A model over the caps of :class:`ReadLimits`, refused before the arrays exist.

    Attributes
    ----------
    what
        What would be too large, with the node or key it comes from.
    count
        How many entries it would hold.
    cap
        The cap it is over.
    """

    def __init__(self, message: str, what: str, count: int, cap: int) -> None:
        super().__init__(message)
        self.what, self.count, self.cap = what, int(count), int(cap)


_ACTIVE: ContextVar[ReadLimits | None] = ContextVar("nsmlib_read_limits", default=None)


def _env_int(name: str, default: int) -> int:
    try:
        v = int(float(os.environ.get(name, default)))
    except (ValueError, OverflowError):
        return default
    return v if v > 0 else default


def default_limits() -> ReadLimits:
    """The caps in force when none are given: the module constants, or the environment's
    ``NSM_READ_MATRIX_ENTRIES`` / ``NSM_READ_TOTAL_ENTRIES``."""
    env = _ENV_MATRIX in os.environ or _ENV_TOTAL in os.environ
    return ReadLimits(
        matrix_entries=_env_int(_ENV_MATRIX, MAX_MATRIX_ENTRIES),
        total_entries=_env_int(_ENV_TOTAL, MAX_TOTAL_ENTRIES),
        max_abs_weight=MAX_ABS_WEIGHT,
        source=f"{_ENV_MATRIX} / {_ENV_TOTAL}" if env else "",
    )


def active() -> ReadLimits:
    """The caps of the read under way (:func:`using`), else :func:`default_limits`."""
    limits = _ACTIVE.get()
    return limits if limits is not None else default_limits()


@contextmanager
def using(limits: ReadLimits | None) -> Iterator[ReadLimits]:
    """Read with ``limits`` inside the block (``None``: keep the caps in force)."""
    if limits is None:
        yield active()
        return
    token = _ACTIVE.set(limits)
    try:
        yield limits
    finally:
        _ACTIVE.reset(token)


def _source(limits: ReadLimits, constant: str, env: str) -> str:
    return limits.source or f"nsmlib.io.limits.{constant}, or {env}"


def check_matrix(rows: int, cols: int, what: str) -> None:
    """Refuse a ``rows x cols`` matrix over the per-matrix cap, before it exists."""
    limits = active()
    n = int(rows) * int(cols)
    if n > limits.matrix_entries:
        raise LimitError(
            f"{what} would be a {int(rows):,} x {int(cols):,} matrix ({n:,} entries); the cap "
            f"is {limits.matrix_entries:,} entries per matrix "
            f"({_source(limits, 'MAX_MATRIX_ENTRIES', _ENV_MATRIX)})",
            f"{what} ({int(rows):,} x {int(cols):,})",
            n,
            limits.matrix_entries,
        )


def check_entries(n: int, what: str, unit: str = "values") -> None:
    """Refuse ``n`` values (a vector, a constant, a convolution's nonzeros) over the
    per-matrix cap, before they exist."""
    limits = active()
    if int(n) > limits.matrix_entries:
        raise LimitError(
            f"{what} would hold {int(n):,} {unit}; the cap is {limits.matrix_entries:,} "
            f"({_source(limits, 'MAX_MATRIX_ENTRIES', _ENV_MATRIX)})",
            what,
            n,
            limits.matrix_entries,
        )


def check_total(n: int, what: str) -> None:
    """Refuse a network whose weights and biases reach ``n``, over the total cap."""
    limits = active()
    if int(n) > limits.total_entries:
        raise LimitError(
            f"{what}: the network reaches {int(n):,} parameters; the cap is "
            f"{limits.total_entries:,} ({_source(limits, 'MAX_TOTAL_ENTRIES', _ENV_TOTAL)})",
            f"the network up to {what}",
            n,
            limits.total_entries,
        )


def reworded(exc: Exception, prefix: str) -> Exception:
    """``exc`` (an :mod:`nsmlib.errors` error) with ``prefix`` before its message (on one
    line), as a refusal that names where it happened."""
    msg = prefix + " ".join(str(exc).split())
    if isinstance(exc, LimitError):
        return LimitError(msg, prefix + exc.what, exc.count, exc.cap)
    return type(exc)(msg)


def size(shape) -> int:
    """The number of entries of ``shape``, in Python integers (no int64 overflow)."""
    return math.prod(int(s) for s in shape)


def check_values(values: np.ndarray, what: str) -> np.ndarray:
    """``values`` as float64, refused (naming ``what``) if it holds NaN, infinities or a
    magnitude above the cap; no numpy warning is raised."""
    arr = np.asarray(values)
    if arr.dtype.kind == "c":
        raise InputError(f"{what} holds complex values; a network's weights are real")
    if arr.dtype.kind not in "biuf":
        raise InputError(f"{what} holds {arr.dtype} values, not numbers")
    with np.errstate(all="ignore"):
        arr = arr.astype(np.float64, copy=False)
        if arr.size == 0:
            return arr
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{what} holds NaN or infinite values")
        big = float(np.max(np.abs(arr)))
    cap = active().max_abs_weight
    if big > cap:
        raise InputError(
            f"{what} holds a value of magnitude {big:.3g}; stored weights beyond ±{cap:g} are "
            "refused (nsmlib.io.limits.MAX_ABS_WEIGHT)"
        )
    return arr


__all__ = [
    "MAX_ABS_WEIGHT",
    "MAX_MATRIX_ENTRIES",
    "MAX_TOTAL_ENTRIES",
    "LimitError",
    "ReadLimits",
    "active",
    "check_entries",
    "check_matrix",
    "check_total",
    "check_values",
    "default_limits",
    "reworded",
    "size",
    "using",
]
