"""Read vectors given on the command line: ``.npy``, ``.csv``, ``.json`` files or number lists."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nsmlib.errors import InputError


def _same_lengths(rows, what: str, name: str) -> None:
    """Refuse ragged rows by name, before numpy reports an inhomogeneous shape."""
    if isinstance(rows, list) and rows and all(isinstance(r, list) for r in rows):
        lengths = sorted({len(r) for r in rows})
        if len(lengths) > 1:
            raise InputError(
                f"{what} file {name} has ragged rows: {lengths[0]} to {lengths[-1]} entries; "
                "every row needs the same length"
            )


def read_vector(spec: str, what: str = "vector", matrix: bool = False) -> np.ndarray:
    """A 1-D float array from a file path or a comma-separated list of numbers; with
    ``matrix``, a 2-D array (one row per line of a ``.csv``, rows of ``.npy``/``.json``) is kept
    as it is, and ``;`` separates rows of an inline list."""
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix in (".npy", ".csv", ".json", ".txt"):
        if not path.is_file():
            raise InputError(f"{what} file not found: {spec}")
        try:
            if suffix == ".npy":
                arr = np.load(path, allow_pickle=False)
            elif suffix == ".json":
                data = json.loads(path.read_text())
                if isinstance(data, dict):
                    for key in ("target", "x", "values", "design"):
                        if key in data:
                            data = data[key]
                            break
                _same_lengths(data, what, path.name)
                arr = np.asarray(data, dtype=np.float64)
            else:
                text = path.read_text()
                rows = [
                    r for r in text.splitlines() if r.strip() and not r.lstrip().startswith("#")
                ]
                table = [[float(v) for v in r.replace(",", " ").split()] for r in rows]
                _same_lengths(table, what, path.name)
                arr = np.asarray(table, dtype=np.float64)
        except (ValueError, TypeError, json.JSONDecodeError) as exc:
            raise InputError(f"{what} file {path.name} holds no numeric vector ({exc})") from None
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
    arr = np.asarray(arr, dtype=np.float64)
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
