"""ONNX tensors and node attributes read with every check a hostile file needs.

A tensor (:func:`tensor`) must hold real numbers whose stored data fills its declared shape
exactly, within the caps of :mod:`nsmlib.io.limits`; a constant operand (:func:`weights`) is
also finite and within :data:`nsmlib.io.limits.MAX_ABS_WEIGHT`; integer and float attributes
(:func:`ints`, :func:`number`) are checked for length, smallest value and finiteness.  Every
refusal is an :mod:`nsmlib.errors` error naming the node.  Used by :mod:`nsmlib.io.onnx_graph`.
"""

from __future__ import annotations

import numpy as np

import nsmlib.io.limits as _limits
from nsmlib.errors import DimensionError, InputError, NsmlibError, UnsupportedLayerError
from nsmlib.io._onnx_proto import DTYPES, attribute_value, to_array

Shape = tuple[int, ...]

# TensorProto.DataType values read as numbers: numpy's own types and bfloat16 / float8
_NUMERIC = {*DTYPES, 16, 17, 18, 19, 20}
_TYPE_NAMES = {0: "undefined", 8: "string", 14: "complex64", 15: "complex128"}
# where a TensorProto keeps its values when it has no raw_data
_FIELDS = {1: "float_data", 11: "double_data", 7: "int64_data", 12: "uint64_data",
           13: "uint64_data"}  # fmt: skip
_ITEMSIZE = {k: np.dtype(v).itemsize for k, v in DTYPES.items()} | {16: 2, 17: 1, 18: 1,
                                                                     19: 1, 20: 1}  # fmt: skip
# errors of malformed attributes or values that numpy or Python raise: refused, by node
MALFORMED = (ValueError, IndexError, TypeError, KeyError, ZeroDivisionError, OverflowError)


def bad(node, pos: str, reason: str, cls: type = InputError) -> NsmlibError:
    """An error naming the node: ``"<op> at node <i> (<name>): <reason>"``."""
    return cls(f"{node.op_type} at {pos}: {reason}")


def tensor(t, what: str) -> np.ndarray:
    """``to_array(t)`` after checking that ``t`` holds numbers, that its declared size is
    under the caps, and that its stored data fills that shape exactly."""
    dt = int(t.data_type)
    if dt not in _NUMERIC:
        kind = _TYPE_NAMES.get(dt, f"data type {dt}")
        raise InputError(f"{what} is a {kind} tensor; only real numbers are read")
    dims = [int(d) for d in t.dims]
    if any(d < 0 for d in dims):
        raise InputError(f"{what} declares a negative dimension {tuple(dims)}")
    n = _limits.size(dims)
    _limits.check_entries(n, what)
    external = t.HasField("data_location") and t.data_location == 1
    stored = None
    if not external and not t.HasField("segment"):
        if t.HasField("raw_data"):
            item = _ITEMSIZE.get(dt)
            if item is not None:
                stored = len(t.raw_data) / item
        else:
            stored = len(getattr(t, _FIELDS.get(dt, "int32_data")))
    if stored is not None and stored != n:
        have = f"{stored:,.0f}" if float(stored).is_integer() else f"{stored:,.2f}"
        raise InputError(f"{what} declares shape {tuple(dims)} ({n:,} values) but stores {have}")
    try:
        arr = np.asarray(to_array(t))
    except NsmlibError:
        raise
    except Exception as exc:
        raise InputError(f"{what} cannot be read ({type(exc).__name__})") from None
    if arr.size != n:
        raise InputError(
            f"{what} declares shape {tuple(dims)} ({n:,} values) but holds {arr.size:,}"
        )
    return arr


def weights(node, pos: str, value, what: str) -> np.ndarray:
    """A constant operand as float64, refused (naming the node) when it is over the caps, not
    numeric, NaN, infinite or beyond :data:`nsmlib.io.limits.MAX_ABS_WEIGHT`."""
    arr = np.asarray(value)
    _limits.check_entries(arr.size, f"its {what}")
    return _limits.check_values(arr, f"its {what}")


def ints(node, pos: str, name: str, default, d: int | None = None, minimum: int | None = None):
    """An integer-list attribute, with its length (``d``) and smallest value checked."""
    values = attr(node, name, default)
    if values is None:
        return None
    values = [int(v) for v in values]
    if d is not None and len(values) != d:
        raise bad(node, pos, f"{name}={values} needs {d} values", DimensionError)
    if minimum is not None and any(v < minimum for v in values):
        raise bad(node, pos, f"{name}={values}: each must be at least {minimum}")
    return values


def number(node, pos: str, name: str, default: float) -> float:
    """A float attribute, finite and within :data:`nsmlib.io.limits.MAX_ABS_WEIGHT`."""
    v = float(attr(node, name, default))
    if not np.isfinite(v) or abs(v) > _limits.active().max_abs_weight:
        raise bad(node, pos, f"{name}={v:g} is not a usable number")
    return v


def arg(args: list, i: int):
    return args[i] if len(args) > i else None


def attr(node, name: str, default):
    for a in node.attribute:
        if a.name == name:
            return attribute_value(a)
    return default


def width(shape: Shape | None) -> int | None:
    return int(np.prod(shape)) if shape is not None else None


def flat(node, pos, shape: Shape | None, what: str) -> None:
    if shape is not None and len(shape) != 1:
        raise UnsupportedLayerError(
            node.op_type, pos, f"{what} on a tensor of shape {shape} (Flatten it first)"
        )
