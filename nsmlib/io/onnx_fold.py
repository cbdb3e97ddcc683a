"""Constant folding of the shape arithmetic in ONNX graphs.

Exporters write ``Reshape`` targets as small subgraphs (``Shape`` of the running tensor, then
``Gather``, ``Slice``, ``Concat``, ...: torch's ``nn.Unflatten`` does).  A node whose inputs are
all known is evaluated here in numpy, with the batch dimension taken as 1, so that the reader
sees a constant wherever the graph computes one.

The size of every result is computed first and checked against :mod:`nsmlib.io.limits` (a
``ConstantOfShape`` of a billion values is refused before it exists), and an integer division
or modulo by zero is refused, not warned about.
"""

from __future__ import annotations

import math

import numpy as np

import nsmlib.io.limits as limits
from nsmlib.errors import InputError
from nsmlib.io._onnx_proto import to_array

_INTEGER_TYPES = {2, 3, 4, 5, 6, 7, 12, 13}  # TensorProto integer types
_BOOL = 9


def _slice(x, starts, ends, axes=None, steps=None):
    axes = range(len(starts)) if axes is None else axes
    steps = [1] * len(starts) if steps is None else steps
    idx = [slice(None)] * x.ndim
    for s, e, a, st in zip(starts, ends, axes, steps, strict=True):
        idx[int(a) % x.ndim] = slice(int(s), int(e), int(st))
    return x[tuple(idx)]


def _unsqueeze(x, axes):
    rank = x.ndim + len(axes)
    for a in sorted(int(a) % rank for a in axes):
        x = np.expand_dims(x, a)
    return x


def _squeeze(x, axes=None):
    if axes is None or len(axes) == 0:
        return np.squeeze(x)
    return np.squeeze(x, axis=tuple(int(a) % x.ndim for a in axes))


def _result(n: int) -> None:
    limits.check_entries(n, "its result")


def _no_zero(b, op: str) -> None:
    if np.any(np.asarray(b) == 0):
        raise InputError(f"{op} by zero")


def _broadcast(a, b) -> None:
    _result(limits.size(np.broadcast_shapes(np.shape(a), np.shape(b))))


def _range_length(start, limit, delta) -> int:
    start, limit, delta = (float(np.asarray(v).reshape(-1)[0]) for v in (start, limit, delta))
    if delta == 0 or not all(math.isfinite(v) for v in (start, limit, delta)):
        raise InputError(f"Range({start:g}, {limit:g}, {delta:g}) has no finite length")
    return max(math.ceil((limit - start) / delta), 0)


def _div(a, b):
    if np.issubdtype(a.dtype, np.integer) and np.issubdtype(b.dtype, np.integer):
        return np.trunc(a / b).astype(np.int64)
    return a / b


def _reshape(x, shape, allowzero=0):
    shape = [int(v) for v in shape]
    if not allowzero:
        shape = [x.shape[i] if v == 0 else v for i, v in enumerate(shape)]
    return x.reshape(shape)


def fold(node, values: list, attr) -> list | None:
    """The outputs of ``node`` given its inputs' values (``None`` for an absent optional input),
    or ``None`` if the operator is not folded here.  ``attr(name, default)`` reads attributes."""
    op, v = node.op_type, values
    if op == "Identity":
        return [v[0]]
    if op in ("Add", "Sub", "Mul", "Mod", "Div"):
        _broadcast(v[0], v[1])
    if op in ("Add", "Sub", "Mul", "Mod"):
        if op == "Mod":
            _no_zero(v[1], "a modulo")
        fn = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Mod": np.mod}[op]
        return [fn(v[0], v[1])]
    if op == "Div":
        _no_zero(v[1], "a division")
        return [_div(v[0], v[1])]
    if op == "Gather":
        data, idx = np.asarray(v[0]), np.asarray(v[1]).astype(np.int64)
        axis = int(attr("axis", 0))
        _result(idx.size * limits.size(data.shape) // max(data.shape[axis], 1))
        return [np.take(data, idx, axis=axis)]
    if op == "Slice":
        if len(v) > 1:
            return [_slice(v[0], *[None if a is None else list(a) for a in v[1:]])]
        return [_slice(v[0], attr("starts", []), attr("ends", []), attr("axes", None))]
    if op == "Concat":
        _result(sum(np.size(a) for a in v))
        return [np.concatenate([np.atleast_1d(a) for a in v], axis=int(attr("axis", 0)))]
    if op == "Unsqueeze":
        return [_unsqueeze(v[0], list(v[1]) if len(v) > 1 else attr("axes", []))]
    if op == "Squeeze":
        axes = list(v[1]) if len(v) > 1 and v[1] is not None else attr("axes", None)
        return [_squeeze(v[0], axes)]
    if op == "Cast":
        to = int(attr("to", 1))
        if to in _INTEGER_TYPES:
            return [np.asarray(v[0]).astype(np.int64)]
        return [np.asarray(v[0]).astype(np.bool_ if to == _BOOL else np.float64)]
    if op == "Reshape":
        return [_reshape(v[0], v[1], int(attr("allowzero", 0)))]
    if op == "ConstantOfShape":
        value = attr("value", None)
        if value is not None and hasattr(value, "dims"):
            value = to_array(value)
        fill = np.asarray(value).reshape(-1)[0] if value is not None else 0.0
        dims = [int(s) for s in np.asarray(v[0]).reshape(-1)]
        if any(s < 0 for s in dims):
            raise InputError(f"a negative dimension in {dims}")
        _result(limits.size(dims))
        return [np.full(dims, fill)]
    if op == "Range":
        _result(_range_length(v[0], v[1], v[2]))
        return [np.arange(v[0], v[1], v[2])]
    if op == "Neg":
        return [-v[0]]
    return None
