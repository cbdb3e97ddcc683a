"""Read an ONNX file of a feed-forward ReLU network.

A binary file is parsed by protobuf with onnx's own messages but without importing the
``onnx`` package (:mod:`nsmlib.io._onnx_proto`: ``import onnx`` alone takes longer than most
solves of a small network); the ``onnx`` package is imported only for what that module hands
on (text formats, external data, subgraphs, exotic tensor types, unreadable files) and by
callers that pass an ``onnx.ModelProto``.

Supported operators (a registry: :data:`OP_READERS`): ``Gemm`` (any ``alpha``, ``beta``,
``transA=0``, ``transB``), ``MatMul`` with a constant right operand, ``Add`` / ``Sub`` / ``Mul``
/ ``Div`` by a constant, ``Relu``, ``LeakyRelu``, ``Conv`` and ``ConvTranspose`` in 1-D and 2-D
(strides, pads, ``auto_pad``, dilations, groups, output padding), ``BatchNormalization``
(inference), ``MaxPool``, ``AveragePool`` and their global forms, ``Flatten``, ``Reshape``,
``Unsqueeze``, ``Squeeze``, ``Transpose`` (of the per-sample axes), ``Identity`` and ``Dropout``
(inference).  The reader follows the shape of one sample (channels first); shape arithmetic on
constants, such as ``Shape`` -> ``Gather`` -> ``Concat`` -> ``Reshape``, is folded
(:mod:`nsmlib.io.onnx_fold`).  The graph must be a single chain from the input to the output; a
node that reads anything but the running tensor and constants (a residual branch) is rejected,
as is every other operator or attribute, by type and node index.

Hostile or damaged files are refused the same way, each by an :mod:`nsmlib.errors` error that
names the node (index, name, operator) and what is wrong: a tensor whose stored data does not
fill its declared shape, string or complex tensors, a bias that does not broadcast, zero or
negative strides, dilations or groups, negative pads, a permutation that is not one, NaN,
infinite or absurdly large weights (:data:`nsmlib.io.limits.MAX_ABS_WEIGHT`), a batch
normalisation with negative variance, a division by zero.  The size of every matrix is computed
from the declared shapes and checked against :mod:`nsmlib.io.limits` before it is built (a graph
input of a billion values is refused before anything is read), an elementwise constant becomes
a scaling or a bias (never a dense ``n x n``), and the steps are composed as they are read.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

import nsmlib.io.limits as _limits
import nsmlib.io.structured as structured
from nsmlib.errors import DimensionError, InputError, UnsupportedLayerError
from nsmlib.io._assemble import RELU, Sparse, Step, affine, assemble, step_shape
from nsmlib.io._onnx_proto import load as proto_load
from nsmlib.io._onnx_proto import onnx_load
from nsmlib.io.onnx_fold import fold
from nsmlib.io.onnx_values import MALFORMED as _MALFORMED
from nsmlib.io.onnx_values import Shape
from nsmlib.io.onnx_values import arg as _arg
from nsmlib.io.onnx_values import attr as _attr
from nsmlib.io.onnx_values import bad as _bad
from nsmlib.io.onnx_values import flat as _flat
from nsmlib.io.onnx_values import ints as _ints
from nsmlib.io.onnx_values import number as _number
from nsmlib.io.onnx_values import tensor as _tensor
from nsmlib.io.onnx_values import weights as _weights
from nsmlib.io.onnx_values import width as _width
from nsmlib.network import NetworkDefinition


def _gemm(node, pos, args, shape):
    if _attr(node, "transA", 0):
        raise UnsupportedLayerError("Gemm", pos, "transA=1 is not a layer on a batch of vectors")
    _flat(node, pos, shape, "a Gemm")
    w = _arg(args, 0)
    if w is None:
        raise UnsupportedLayerError("Gemm", pos, "its weight is not a constant")
    if np.ndim(w) != 2:
        raise _bad(node, pos, f"its weight has shape {np.shape(w)}, not a matrix", DimensionError)
    w = _weights(node, pos, w, "weight")
    alpha, beta = _number(node, pos, "alpha", 1.0), _number(node, pos, "beta", 1.0)
    # Y = alpha * X B' + beta * C with B' = B (transB=0, shape in x out) or B.T: W = B'.T
    weight = alpha * (w if _attr(node, "transB", 0) else w.T)
    n_out, n_in = weight.shape
    if shape is not None and n_in != _width(shape):
        raise _bad(
            node, pos, f"its weight takes {n_in} inputs but gets {_width(shape)}", DimensionError
        )
    c = _arg(args, 1)
    c = np.zeros(n_out) if c is None else _weights(node, pos, c, "bias").reshape(-1)
    if c.size not in (1, n_out):
        raise _bad(node, pos, f"its bias has {c.size} values for {n_out} outputs", DimensionError)
    bias = beta * np.broadcast_to(c, (n_out,))
    return [affine(weight, bias)]


def _matmul(node, pos, args, shape):
    w = _arg(args, 0)
    if w is None or np.ndim(w) != 2:
        raise UnsupportedLayerError("MatMul", pos, "its right operand is not a constant matrix")
    w = _weights(node, pos, w, "right operand").T
    if shape is not None and shape[-1] != w.shape[1]:
        raise _bad(
            node, pos, f"its {w.shape[1]} x {w.shape[0]} matrix does not take a last axis "
            f"of {shape[-1]}", DimensionError,
        )  # fmt: skip
    if shape is None or len(shape) == 1:
        return [affine(w, np.zeros(w.shape[0]))]
    rep = _limits.size(shape[:-1])  # a MatMul acts on the last axis
    _limits.check_matrix(rep * w.shape[0], rep * w.shape[1], "its map of every position")
    return [
        affine(
            np.kron(np.eye(rep), w), np.zeros(rep * w.shape[0]), "dense", (*shape[:-1], w.shape[0])
        )
    ]


def _per_sample(c, shape: Shape, node, pos) -> np.ndarray:
    """A constant operand broadcast onto one sample of ``shape`` (a leading batch axis of 1
    allowed)."""
    c = _weights(node, pos, c, "constant")
    while c.ndim > len(shape) and c.shape[0] == 1:
        c = c[0]
    try:
        return np.broadcast_to(c, shape).reshape(-1)
    except ValueError:
        raise UnsupportedLayerError(
            node.op_type, pos, f"its constant of shape {c.shape} does not broadcast onto {shape}"
        ) from None


def _add(node, pos, args, shape, sign=1.0):
    c = _arg(args, 0)
    if c is None:
        raise UnsupportedLayerError(
            node.op_type, pos, "it adds two computed tensors (a residual branch)"
        )
    if shape is None:
        raise UnsupportedLayerError(node.op_type, pos, "the width before it is unknown")
    n = _width(shape)
    return [affine(Sparse.identity(n), sign * _per_sample(c, shape, node, pos), "bias", shape)]


def _sub(node, pos, args, shape):
    return _add(node, pos, args, shape, sign=-1.0)


def _mul(node, pos, args, shape, inverse=False):
    if _arg(args, 0) is None or shape is None:
        raise UnsupportedLayerError(node.op_type, pos, "it scales by a computed tensor")
    d = _per_sample(args[0], shape, node, pos)
    if inverse:
        zeros = np.flatnonzero(d == 0)
        if len(zeros):
            raise _bad(node, pos, f"it divides by zero (at {len(zeros)} of {len(d)} entries)")
        with np.errstate(all="ignore"):
            d = 1.0 / d
        if not np.all(np.isfinite(d)):
            raise _bad(node, pos, "it divides by a number so small that 1/c overflows")
    return [affine(Sparse.diagonal(d), np.zeros(len(d)), "scale", shape)]


def _div(node, pos, args, shape):
    return _mul(node, pos, args, shape, inverse=True)


def _relu(node, pos, args, shape):
    return [RELU]


def _leaky(node, pos, args, shape):
    return [("leaky", _number(node, pos, "alpha", 0.01))]


def _skip(node, pos, args, shape):
    return []


def _flatten(node, pos, args, shape):
    if shape is None:
        return []
    full = (1, *shape)
    axis = int(_attr(node, "axis", 1)) % (len(full) + 1)
    if axis == 0:
        raise UnsupportedLayerError("Flatten", pos, "axis=0 flattens the batch dimension")
    if axis == 1:
        return [("reshape", (_width(shape),))]
    raise UnsupportedLayerError("Flatten", pos, f"axis={axis} keeps a per-sample matrix")


def _reshape(node, pos, args, shape):
    if _arg(args, 0) is None:
        raise UnsupportedLayerError("Reshape", pos, "its target shape is computed, not constant")
    if shape is None:
        raise UnsupportedLayerError("Reshape", pos, "the shape before it is unknown")
    full = (1, *shape)
    target = [int(v) for v in np.asarray(args[0]).reshape(-1)]
    if not _attr(node, "allowzero", 0):
        target = [full[i] if v == 0 else v for i, v in enumerate(target)]
    if target.count(-1) == 1:
        known = _limits.size([v for v in target if v != -1])
        target[target.index(-1)] = _limits.size(full) // max(known, 1)
    if any(v < 1 for v in target):
        raise _bad(node, pos, f"its target shape {tuple(target)} has an empty or negative axis")
    if _limits.size(target) != _limits.size(full) or not target or target[0] != 1:
        raise UnsupportedLayerError(
            "Reshape", pos, f"{tuple(target)} does not keep the batch axis of a {full} tensor"
        )
    return [("reshape", tuple(target[1:]))]


def _axes(node, args) -> list[int] | None:
    if args and args[0] is not None:
        return [int(v) for v in np.asarray(args[0]).reshape(-1)]
    return _attr(node, "axes", None)


def _unsqueeze(node, pos, args, shape):
    axes = _axes(node, args)
    if shape is None or not axes:
        raise UnsupportedLayerError("Unsqueeze", pos, "its axes or the shape before it are unknown")
    full = list((1, *shape))
    rank = len(full) + len(axes)
    for a in sorted(int(v) % rank for v in axes):
        if a == 0:
            raise UnsupportedLayerError("Unsqueeze", pos, "it adds an axis before the batch axis")
        full.insert(a, 1)
    return [("reshape", tuple(full[1:]))]


def _squeeze(node, pos, args, shape):
    if shape is None:
        raise UnsupportedLayerError("Squeeze", pos, "the shape before it is unknown")
    full = (1, *shape)
    axes = _axes(node, args)
    drop = (
        {int(a) % len(full) for a in axes}
        if axes
        else {i for i in range(1, len(full)) if full[i] == 1}
    )
    if 0 in drop:
        raise UnsupportedLayerError("Squeeze", pos, "it removes the batch axis")
    if any(full[i] != 1 for i in drop):
        raise _bad(node, pos, f"it squeezes an axis longer than 1 of a {full} tensor")
    return [("reshape", tuple(n for i, n in enumerate(full) if i not in drop and i > 0) or (1,))]


def _transpose(node, pos, args, shape):
    if shape is None:
        raise UnsupportedLayerError("Transpose", pos, "the shape before it is unknown")
    perm = _attr(node, "perm", None)
    perm = list(range(len(shape), -1, -1)) if perm is None else [int(p) for p in perm]
    if sorted(perm) != list(range(len(shape) + 1)):
        raise _bad(
            node, pos, f"perm={perm} is not a permutation of the axes of a {(1, *shape)} tensor",
            DimensionError,
        )  # fmt: skip
    if perm[0] != 0:
        raise UnsupportedLayerError("Transpose", pos, f"perm={perm} moves the batch axis")
    inner = [p - 1 for p in perm[1:]]
    P = Sparse.permutation(structured.transpose_index(shape, inner))
    return [affine(P, np.zeros(P.shape[0]), "transpose", tuple(shape[i] for i in inner))]


def _spatial(node, pos, shape, args_w=None) -> tuple[Shape, int]:
    if shape is None or len(shape) < 2:
        raise UnsupportedLayerError(
            node.op_type, pos, f"it needs a (channels, spatial...) input but gets {shape}"
        )
    d = len(shape) - 1
    if d > 2:
        raise UnsupportedLayerError(node.op_type, pos, f"{d}-D kernels are not supported")
    return shape, d


def _pads(node, pos, shape, d, kernel, strides, dilations) -> tuple[tuple, tuple]:
    auto = _attr(node, "auto_pad", "NOTSET")
    auto = auto.decode() if isinstance(auto, bytes) else auto
    if auto in ("NOTSET", ""):
        p = _ints(node, pos, "pads", [0] * (2 * d), 2 * d, 0)
        return tuple(p[:d]), tuple(p[d:])
    if auto == "VALID":
        return (0,) * d, (0,) * d
    if auto in ("SAME_UPPER", "SAME_LOWER"):
        begin, end = [], []
        for a in range(d):
            out = -(-shape[a + 1] // strides[a])
            total = max(
                0, (out - 1) * strides[a] + dilations[a] * (kernel[a] - 1) + 1 - shape[a + 1]
            )
            small, big = total // 2, total - total // 2
            begin.append(small if auto == "SAME_UPPER" else big)
            end.append(big if auto == "SAME_UPPER" else small)
        return tuple(begin), tuple(end)
    raise UnsupportedLayerError(node.op_type, pos, f"auto_pad={auto!r}")


def _conv(node, pos, args, shape):
    shape, d = _spatial(node, pos, shape)
    w = _arg(args, 0)
    if w is None:
        raise UnsupportedLayerError(node.op_type, pos, "its weight is not a constant")
    if np.ndim(w) - 2 != d:
        raise UnsupportedLayerError(node.op_type, pos, f"a {np.ndim(w) - 2}-D kernel on {shape}")
    w = _weights(node, pos, w, "weight")
    if w.size == 0:
        raise _bad(node, pos, f"its weight of shape {w.shape} is empty", DimensionError)
    kernel = w.shape[2:]
    strides = _ints(node, pos, "strides", [1] * d, d, 1)
    dil = _ints(node, pos, "dilations", [1] * d, d, 1)
    groups = int(_attr(node, "group", 1))
    if groups < 1:
        raise _bad(node, pos, f"group={groups}: it must be at least 1")
    transposed = node.op_type == "ConvTranspose"
    if transposed:
        if _attr(node, "output_shape", None) is not None:
            raise UnsupportedLayerError(node.op_type, pos, "output_shape= (give pads instead)")
        auto = _attr(node, "auto_pad", "NOTSET")
        if (auto.decode() if isinstance(auto, bytes) else auto) not in ("NOTSET", ""):
            raise UnsupportedLayerError(node.op_type, pos, f"auto_pad={auto!r}")
        p = _ints(node, pos, "pads", [0] * (2 * d), 2 * d, 0)
        op = _ints(node, pos, "output_padding", [0] * d, d, 0)
        M, out = structured.conv_transpose_matrix(
            w, shape, strides, (p[:d], p[d:]), op, dil, groups
        )
    else:
        pads = _pads(node, pos, shape, d, kernel, strides, dil)
        M, out = structured.conv_matrix(w, shape, strides, pads, dil, groups)
    bias = _arg(args, 1)
    bias = np.zeros(out[0]) if bias is None else _weights(node, pos, bias, "bias").reshape(-1)
    if bias.size != out[0]:
        raise _bad(
            node, pos, f"its bias has {bias.size} values for {out[0]} output channels",
            DimensionError,
        )  # fmt: skip
    b = np.repeat(bias, _limits.size(out[1:]))
    return [affine(M, b, f"{'convtranspose' if transposed else 'conv'}{d}d", out)]


def _batchnorm(node, pos, args, shape):
    if len([o for o in node.output if o]) > 1 or _attr(node, "training_mode", 0):
        raise UnsupportedLayerError("BatchNormalization", pos, "it is in training mode")
    if any(a is None for a in args[:4]) or len(args) < 4:
        raise UnsupportedLayerError("BatchNormalization", pos, "its statistics are not constant")
    names = ("scale", "bias", "mean", "variance")
    gamma, beta, mean, var = (
        _weights(node, pos, a, what).reshape(-1) for a, what in zip(args[:4], names, strict=True)
    )
    if len({len(gamma), len(beta), len(mean), len(var)}) != 1:
        sizes = ", ".join(
            f"{k} {len(v)}" for k, v in zip(names, (gamma, beta, mean, var), strict=True)
        )
        raise _bad(node, pos, f"its statistics differ in length ({sizes})", DimensionError)
    eps = _number(node, pos, "epsilon", 1e-5)
    if np.any(var < 0):
        raise _bad(node, pos, f"its variance is negative at channel {int(np.argmax(var < 0))}")
    with np.errstate(all="ignore"):
        root = np.sqrt(var + eps)
    if np.any(root <= 0):
        raise _bad(node, pos, "variance + epsilon is zero: it divides by zero")
    with np.errstate(all="ignore"):
        d = gamma / root
        shift = beta - d * mean
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(shift))):
        raise _bad(node, pos, "its folded scale overflows (a variance too close to zero)")
    shape = shape or (len(d),)
    w, b = structured.channel_affine(d, shift, shape, diagonal=True)
    return [affine(w, b, "batchnorm", shape)]


def _pool(node, pos, args, shape):
    shape, d = _spatial(node, pos, shape)
    if node.op_type.startswith("Global"):
        kernel, strides, dil, pads, ceil = tuple(shape[1:]), [1] * d, [1] * d, None, False
    else:
        kernel = [int(v) for v in _attr(node, "kernel_shape", [])]
        if len(kernel) != d:
            raise UnsupportedLayerError(node.op_type, pos, f"kernel_shape={kernel} on {shape}")
        kernel = _ints(node, pos, "kernel_shape", [], d, 1)
        strides = _ints(node, pos, "strides", [1] * d, d, 1)
        dil = _ints(node, pos, "dilations", [1] * d, d, 1)
        pads = _pads(node, pos, shape, d, kernel, strides, dil)
        ceil = bool(_attr(node, "ceil_mode", 0))
    windows, counts, out = structured.pool_windows(shape, kernel, strides, pads, dil, ceil)
    if "Max" in node.op_type:
        if len([o for o in node.output if o]) > 1:
            raise UnsupportedLayerError(node.op_type, pos, "its Indices output is used")
        return [("maxpool", windows, out)]
    div = counts if _attr(node, "count_include_pad", 0) else np.array([len(w) for w in windows])
    M = structured.average_matrix(windows, div, _width(shape))
    return [affine(M, np.zeros(len(M)), "avgpool", out)]


OP_READERS = {
    "Gemm": _gemm,
    "MatMul": _matmul,
    "Add": _add,
    "Sub": _sub,
    "Mul": _mul,
    "Div": _div,
    "Relu": _relu,
    "LeakyRelu": _leaky,
    "Flatten": _flatten,
    "Reshape": _reshape,
    "Unsqueeze": _unsqueeze,
    "Squeeze": _squeeze,
    "Transpose": _transpose,
    "Conv": _conv,
    "ConvTranspose": _conv,
    "BatchNormalization": _batchnorm,
    "MaxPool": _pool,
    "AveragePool": _pool,
    "GlobalMaxPool": _pool,
    "GlobalAveragePool": _pool,
    "Identity": _skip,
    "Dropout": _skip,
}


def _input_shape(inp) -> Shape | None:
    dims = inp.type.tensor_type.shape.dim
    per = [int(d.dim_value) if d.dim_value > 0 else None for d in list(dims)[1:]]
    if not per or None in per:
        return None
    return tuple(per)


def _label(idx: int, node) -> str:
    """A node as refusals of the caps name it: ``node 3 (fc1, Gemm)``."""
    return (
        f"node {idx} ({node.name}, {node.op_type})" if node.name else f"node {idx} ({node.op_type})"
    )


def _check_step(node, pos: str, step: Step, shape: Shape | None) -> None:
    """A step's arrays are finite and a reshape keeps the number of values."""
    if step[0] == "affine":
        w = step[1].vals if isinstance(step[1], Sparse) else step[1]
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(step[2]))):
            raise _bad(node, pos, "its map overflows float64")
    if step[0] == "reshape" and shape is not None:
        if _limits.size(step[1]) != _limits.size(shape):
            raise _bad(
                node, pos, f"it reshapes {shape} into {tuple(step[1])}, another number of values",
                DimensionError,
            )  # fmt: skip


class _Graph:
    """The walk along the chain of an ONNX graph, one node at a time (see :func:`read_onnx`)."""

    def __init__(self, graph, table: dict) -> None:
        self.graph, self.table = graph, table
        self.consts: dict = {t.name: t for t in graph.initializer}  # converted when used
        self.sparse = {t.values.name for t in graph.sparse_initializer}
        self.sparse |= {t.indices.name for t in graph.sparse_initializer} - {""}
        inputs = [i for i in graph.input if i.name not in self.consts and i.name not in self.sparse]
        if len(inputs) != 1:
            raise InputError(
                f"the ONNX graph has {len(inputs)} inputs; nsmlib reads single-input models"
            )
        self.current = inputs[0].name
        self.shape = _input_shape(inputs[0])
        self.declared = self.shape
        if self.shape is not None:
            _limits.check_entries(
                _limits.size(self.shape), f"the graph input {inputs[0].name!r}", "values per sample"
            )
        self.at = f"the graph input {inputs[0].name!r}"

    def value(self, name: str):
        """The constant ``name`` (``None`` if absent), an initializer converted on first use."""
        v = self.consts.get(name)
        if v is not None and not isinstance(v, np.ndarray):
            v = self.consts[name] = _tensor(v, f"initializer {name!r}")
        return v

    def steps(self) -> Iterator[Step]:
        for idx, node in enumerate(self.graph.node):
            pos = f"node {idx} ({node.name or node.op_type})"
            self.at = _label(idx, node)
            try:
                with np.errstate(all="ignore"):
                    produced = self.node(node, pos)
            except UnsupportedLayerError:
                raise
            except (DimensionError, InputError) as exc:
                msg = " ".join(str(exc).split())
                raise _limits.reworded(
                    exc, "" if pos in msg else f"{node.op_type} at {pos}: "
                ) from None
            except _MALFORMED as exc:
                detail = " ".join(str(exc).split())[:200]
                raise _bad(
                    node, pos, f"it cannot be read ({type(exc).__name__}: {detail})"
                ) from None
            for step in produced:
                _check_step(node, pos, step, self.shape)
                self.shape = step_shape(step, self.shape)
                yield step
        outs = [o.name for o in self.graph.output]
        if self.current not in outs:
            raise UnsupportedLayerError(
                "graph", "the output", "the chain of nodes does not reach the output"
            )

    def node(self, node, pos: str) -> list[Step]:
        """The steps of one node (none for a constant or folded one)."""
        consts = self.consts
        if node.op_type == "Constant":
            value = _attr(node, "value", None)
            if value is None:
                raise UnsupportedLayerError("Constant", pos, "only tensor constants are read")
            consts[node.output[0]] = _tensor(value, "its value")
            return []
        ins = [i for i in node.input if i]
        for i in ins:
            if i in self.sparse:
                raise _bad(node, pos, f"{i!r} is a sparse initializer; store it dense")
        if node.op_type == "Shape" and ins == [self.current] and self.shape is not None:
            full = np.array((1, *self.shape), dtype=np.int64)  # the batch axis taken as 1
            start, end = _attr(node, "start", 0), _attr(node, "end", None)
            consts[node.output[0]] = full[start:end]
            return []
        if self.current not in ins and all(i in consts for i in ins):
            values = [self.value(i) if i else None for i in node.input]
            folded = fold(node, values, lambda k, dflt, n=node: _attr(n, k, dflt))
            if folded is None:
                raise UnsupportedLayerError(node.op_type, pos, "on constants only")
            for out, value in zip(node.output, folded, strict=False):
                consts[out] = np.asarray(value)
            return []
        reader = self.table.get(node.op_type)
        if reader is None:
            raise UnsupportedLayerError(node.op_type, pos)
        if self.current not in ins:
            raise UnsupportedLayerError(
                node.op_type, pos, "it does not read the previous layer's output (a branch)"
            )
        if ins.count(self.current) > 1:
            raise UnsupportedLayerError(
                node.op_type, pos, "it reads the previous layer's output twice (not an affine map)"
            )
        others = [i for i in ins if i != self.current]
        if ins[0] != self.current and node.op_type not in ("Add", "Mul"):
            raise UnsupportedLayerError(node.op_type, pos, "the layer input must come first")
        for o in others:
            if o not in consts:
                raise UnsupportedLayerError(
                    node.op_type,
                    pos,
                    f"operand {o!r} is computed, not constant (a residual branch)",
                )
        args = [self.value(o) for o in others]
        produced = list(reader(node, pos, args, self.shape))
        self.current = node.output[0]
        return produced


def read_onnx(
    source,
    name: str | None = None,
    readers: dict | None = None,
    limits: _limits.ReadLimits | None = None,
) -> NetworkDefinition:
    """Read an ONNX model (a path or an ``onnx.ModelProto``) into a network description.

    ``readers`` extends or overrides :data:`OP_READERS`: operator type -> function of the node,
    its position, its constant operands and the shape of one sample of the running tensor
    (``None`` if unknown), returning read steps (:mod:`nsmlib.io._assemble`).  ``limits``
    replaces the caps of :mod:`nsmlib.io.limits` for this read.
    """
    with _limits.using(limits):
        return _read_onnx(source, name, readers)


def _read_onnx(source, name: str | None, readers: dict | None) -> NetworkDefinition:
    if isinstance(source, (str, Path)):
        path = Path(source)
        if not path.is_file():
            raise InputError(f"model file not found: {path}")
        try:
            # onnx.load reads these suffixes (and unknown ones) as binary protobuf
            binary = path.suffix.lower() in (".onnx", ".pb")
            model = proto_load(path) if binary else onnx_load(path)
        except Exception as exc:
            raise InputError(
                f"{path.name} is not a readable ONNX file ({exc.__class__.__name__})"
            ) from None
        name = name or path.stem
    else:
        model = source
    table = dict(OP_READERS)
    table.update(readers or {})
    walk = _Graph(model.graph, table)
    declared = walk.declared
    where = lambda: walk.at  # noqa: E731
    if declared is not None and len(declared) == 1:
        return assemble(walk.steps(), name or "onnx-model", input_size=declared[0], where=where)
    return assemble(walk.steps(), name or "onnx-model", input_shape=declared, where=where)
