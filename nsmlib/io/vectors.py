"""Read vectors given on the command line: ``.npy``, ``.csv``, ``.json`` files or number lists.

Every file is read within limits, checked before it is loaded, so that a hostile or broken file
is bad input (:class:`~nsmlib.errors.InputError`, naming the file and what is wrong), never a
memory or recursion error:

- ``.npy``: the header is read first; Python objects (pickles) are never loaded, and the shape
  must hold at most :data:`MAX_ENTRIES` entries, all present in the file;
- ``.csv``/``.txt``/``.json``: at most :data:`MAX_TEXT_BYTES` of UTF-8 text; JSON nests at most
  :data:`MAX_JSON_DEPTH` levels (checked before it is parsed) and a number has at most
  :data:`MAX_NUMBER_CHARS` characters and fits a float;
- a bare number (a 0-d array, a JSON scalar) is read as a vector of one value.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from nsmlib.errors import InputError

MAX_ENTRIES = 10_000_000
"""Most numbers one file may hold (80 MB as float64): a million targets of ten outputs."""

MAX_TEXT_BYTES = 64 * 2**20
"""Largest ``.csv``/``.txt``/``.json`` file (64 MiB, some three million numbers as text);
larger matrices belong in a ``.npy`` file."""

MAX_JSON_DEPTH = 16
"""Deepest nesting of a JSON file; a target file needs three levels (an object, rows,
values)."""

MAX_NUMBER_CHARS = 100
"""Longest number in a JSON file (a float64 needs at most 24 characters)."""

_NPY_MAX_HEADER = 10_000
_JSON_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_JSON_KEYS = ("target", "x", "values", "design")


def _same_lengths(rows, what: str, name: str) -> None:
    """Refuse ragged rows by name, before numpy reports an inhomogeneous shape."""
    if isinstance(rows, list) and rows and all(isinstance(r, list) for r in rows):
        lengths = sorted({len(r) for r in rows})
        if len(lengths) > 1:
            raise InputError(
                f"{what} file {name} has ragged rows: {lengths[0]} to {lengths[-1]} entries; "
                "every row needs the same length"
            )


def _read_npy(path: Path, what: str) -> np.ndarray:
    """An ``.npy`` file, its header checked before a byte of data is read."""
    fmt = np.lib.format
    name = path.name
    size = path.stat().st_size
    with path.open("rb") as fh:
        try:
            version = fmt.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(fh, _NPY_MAX_HEADER)
            elif version == (2, 0):
                shape, fortran, dtype = fmt.read_array_header_2_0(fh, _NPY_MAX_HEADER)
            else:
                raise InputError(
                    f"{what} file {name} is in .npy format version {version[0]}.{version[1]}, "
                    "which nsmlib does not read; save it with numpy.save"
                )
        except (ValueError, EOFError, SyntaxError, TypeError, RecursionError, MemoryError) as exc:
            raise InputError(f"{what} file {name} is not a valid .npy file ({exc})") from None
        if any(int(d) < 0 for d in shape):
            raise InputError(f"{what} file {name} claims the impossible shape {tuple(shape)}")
        if dtype.hasobject:
            raise InputError(
                f"{what} file {name} holds Python objects (a pickle), which nsmlib never loads"
            )
        if dtype.kind not in "iuf" or dtype.fields is not None or dtype.subdtype is not None:
            raise InputError(f"{what} file {name} holds {dtype} values, not real numbers")
        entries = math.prod(int(d) for d in shape)
        if entries > MAX_ENTRIES:
            raise InputError(
                f"{what} file {name} claims {entries:,} entries (shape {tuple(shape)}), over "
                f"the limit of {MAX_ENTRIES:,}"
            )
        need = entries * dtype.itemsize
        have = size - fh.tell()
        if need > have:
            raise InputError(
                f"{what} file {name} claims shape {tuple(shape)} ({need:,} bytes of data) but "
                f"holds only {max(have, 0):,}: the file is cut short"
            )
        data = np.frombuffer(fh.read(need), dtype=dtype, count=entries)
    return data.reshape(shape, order="F" if fortran else "C").astype(np.float64)


def _json_depth(text: str) -> int:
    """How deep the brackets of a JSON text nest (strings left out), without parsing it."""
    bare = _JSON_STRING.sub('""', text).encode("utf-8", "surrogatepass")
    b = np.frombuffer(bare, dtype=np.uint8)
    opens = (b == ord("[")) | (b == ord("{"))
    marks = np.flatnonzero(opens | (b == ord("]")) | (b == ord("}")))
    if marks.size == 0:
        return 0
    return int(np.cumsum(np.where(opens[marks], 1, -1)).max())


def _json_number(name: str, what: str):
    """The ``parse_int``/``parse_float`` hook: every JSON number as a float, refused when it is
    too long or does not fit a float (``1e400``), instead of an ``OverflowError`` later."""

    def parse(token: str) -> float:
        if len(token) > MAX_NUMBER_CHARS:
            raise InputError(
                f"{what} file {name} holds a number of {len(token):,} characters "
                f"({token[:12]}...), too large (at most {MAX_NUMBER_CHARS} characters)"
            )
        v = float(token)
        if math.isinf(v):
            raise InputError(
                f"{what} file {name} holds {token[:24]}, a number too large for a float"
            )
        return v

    return parse


def _read_json(text: str, name: str, what: str):
    depth = _json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise InputError(
            f"{what} file {name} nests {depth:,} levels deep (at most {MAX_JSON_DEPTH}; a "
            "target file needs 3)"
        )
    number = _json_number(name, what)
    try:
        data = json.loads(text, parse_int=number, parse_float=number)
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise InputError(f"{what} file {name} nests too deep") from None
    if isinstance(data, dict):
        for key in _JSON_KEYS:
            if key in data:
                data = data[key]
                break
        else:
            keys = ", ".join(repr(k) for k in _JSON_KEYS)
            raise InputError(f"{what} file {name} holds an object without any of the keys {keys}")
    _same_lengths(data, what, name)
    arr = np.asarray(data)
    if arr.dtype.kind not in "iuf":
        raise InputError(
            f"{what} file {name} holds no numeric vector (it holds {arr.dtype.name} values)"
        )
    return arr


def _read_text(path: Path, what: str) -> str:
    size = path.stat().st_size
    if size > MAX_TEXT_BYTES:
        raise InputError(
            f"{what} file {path.name} has {size:,} bytes, over the limit of "
            f"{MAX_TEXT_BYTES:,} for text; save a large matrix as .npy"
        )
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} file {path.name} is not UTF-8 text ({exc.reason})") from None


def _read_file(path: Path, what: str) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix == ".npy":
        return _read_npy(path, what)
    text = _read_text(path, what)
    try:
        if suffix == ".json":
            return _read_json(text, path.name, what)
        rows = [r for r in text.splitlines() if r.strip() and not r.lstrip().startswith("#")]
        table = [[float(v) for v in r.replace(",", " ").split()] for r in rows]
        _same_lengths(table, what, path.name)
        arr = np.asarray(table, dtype=np.float64)
        if not np.all(np.isfinite(arr)):  # nan, inf, or a number too large such as 1e400
            raise InputError(f"{what} file {path.name} holds NaN, infinite or too large values")
        return arr
    except (ValueError, TypeError) as exc:  # json.JSONDecodeError is a ValueError
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{what} file {path.name} holds no numeric vector ({exc})") from None


def read_vector(spec: str, what: str = "vector", matrix: bool = False) -> np.ndarray:
    """A 1-D float array from a file path or a comma-separated list of numbers.

    Parameters
    ----------
    spec
        A ``.npy``, ``.csv``, ``.txt`` or ``.json`` file, or numbers separated by commas.
    what
        What the vector is (``"target"``, ``"lower bound"``): every message starts with it.
    matrix
        Keep a 2-D array as it is (one row per line of a ``.csv``, rows of ``.npy``/``.json``),
        and let ``;`` separate rows of an inline list.

    Returns
    -------
    numpy.ndarray
        float64, finite, not empty; a bare number comes back as a vector of one value.

    Raises
    ------
    InputError
        A missing file, one over the limits of this module, or one that holds no numbers.
    """
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix in (".npy", ".csv", ".json", ".txt"):
        if not path.is_file():
            raise InputError(f"{what} file not found: {spec}")
        try:
            arr = _read_file(path, what)
        except OSError as exc:
            raise InputError(f"{what} file {path.name} cannot be read ({exc.strerror})") from None
    elif matrix and ";" in spec:
        try:
            rows = [[float(v) for v in r.split(",") if v.strip()] for r in spec.split(";")]
            arr = np.asarray(rows, dtype=np.float64)
        except ValueError:
            raise InputError(
                f"{what} {spec!r} is not a ';'-separated list of number rows"
            ) from None
    else:
        try:
            arr = np.asarray([float(v) for v in spec.split(",") if v.strip()], dtype=np.float64)
        except ValueError:
            raise InputError(
                f"{what} {spec!r} is neither a .npy/.csv/.json file "
                "nor a comma-separated list of numbers"
            ) from None
    arr = np.atleast_1d(np.asarray(arr, dtype=np.float64))
    if matrix and arr.ndim == 2 and arr.shape[0] > 1:
        pass
    elif arr.ndim > 1:
        if 1 in arr.shape:
            arr = arr.reshape(-1)
        else:
            raise InputError(f"{what} must be one vector, got an array of shape {arr.shape}")
    if arr.size == 0:
        raise InputError(f"{what} is empty")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} holds NaN or infinite values")
    return arr
