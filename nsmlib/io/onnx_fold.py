"""Constant folding of the shape arithmetic in ONNX graphs.

Exporters write ``Reshape`` targets as small subgraphs (``Shape`` of the running tensor, then
``Gather``, ``Slice``, ``Concat``, ...: torch's ``nn.Unflatten`` does).  A node whose inputs are
all known is evaluated here in numpy, with the batch dimension taken as 1, so that the reader
sees a constant wherever the graph computes one.
"""

from __future__ import annotations

import numpy as np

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
    if op in ("Add", "Sub", "Mul", "Mod"):
        fn = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Mod": np.mod}[op]
        return [fn(v[0], v[1])]
    if op == "Div":
        return [_div(v[0], v[1])]
    if op == "Gather":
        return [np.take(v[0], np.asarray(v[1]).astype(np.int64), axis=int(attr("axis", 0)))]
    if op == "Slice":
        if len(v) > 1:
            return [_slice(v[0], *[None if a is None else list(a) for a in v[1:]])]
        return [_slice(v[0], attr("starts", []), attr("ends", []), attr("axes", None))]
    if op == "Concat":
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
        return [np.full([int(s) for s in v[0]], fill)]
    if op == "Range":
        return [np.arange(v[0], v[1], v[2])]
    if op == "Neg":
        return [-v[0]]
    return None
