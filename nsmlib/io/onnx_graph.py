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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import nsmlib.io.structured as structured
from nsmlib.errors import InputError, UnsupportedLayerError
from nsmlib.io._assemble import RELU, Step, affine, assemble, step_shape
from nsmlib.io._onnx_proto import attribute_value, onnx_load, to_array
from nsmlib.io._onnx_proto import load as proto_load
from nsmlib.io.onnx_fold import fold
from nsmlib.network import NetworkDefinition

Shape = tuple[int, ...]


def _attr(node, name: str, default):
    for a in node.attribute:
        if a.name == name:
            return attribute_value(a)
    return default


def _width(shape: Shape | None) -> int | None:
    return int(np.prod(shape)) if shape is not None else None


def _flat(node, pos, shape: Shape | None, what: str) -> None:
    if shape is not None and len(shape) != 1:
        raise UnsupportedLayerError(
            node.op_type, pos, f"{what} on a tensor of shape {shape} (Flatten it first)"
        )


def _gemm(node, pos, args, shape):
    if _attr(node, "transA", 0):
        raise UnsupportedLayerError("Gemm", pos, "transA=1 is not a layer on a batch of vectors")
    _flat(node, pos, shape, "a Gemm")
    w = args[0]
    if w is None:
        raise UnsupportedLayerError("Gemm", pos, "its weight is not a constant")
    w = np.asarray(w, dtype=np.float64)
    alpha, beta = float(_attr(node, "alpha", 1.0)), float(_attr(node, "beta", 1.0))
    # Y = alpha * X B' + beta * C with B' = B (transB=0, shape in x out) or B.T: W = B'.T
    weight = alpha * (w if _attr(node, "transB", 0) else w.T)
    n_out = weight.shape[0]
    c = args[1] if len(args) > 1 and args[1] is not None else np.zeros(n_out)
    bias = beta * np.broadcast_to(np.asarray(c, dtype=np.float64).reshape(-1), (n_out,))
    return [affine(weight, bias)]


def _matmul(node, pos, args, shape):
    if args[0] is None or args[0].ndim != 2:
        raise UnsupportedLayerError("MatMul", pos, "its right operand is not a constant matrix")
    w = np.asarray(args[0], dtype=np.float64).T
    if shape is None or len(shape) == 1:
        return [affine(w, np.zeros(w.shape[0]))]
    rep = int(np.prod(shape[:-1]))  # a MatMul acts on the last axis
    return [
        affine(
            np.kron(np.eye(rep), w), np.zeros(rep * w.shape[0]), "dense", (*shape[:-1], w.shape[0])
        )
    ]


def _per_sample(c, shape: Shape, node, pos) -> np.ndarray:
    """A constant operand broadcast onto one sample of ``shape`` (a leading batch axis of 1
    allowed)."""
    c = np.asarray(c, dtype=np.float64)
    while c.ndim > len(shape) and c.shape[0] == 1:
        c = c[0]
    try:
        return np.broadcast_to(c, shape).reshape(-1)
    except ValueError:
        raise UnsupportedLayerError(
            node.op_type, pos, f"its constant of shape {c.shape} does not broadcast onto {shape}"
        ) from None


def _add(node, pos, args, shape, sign=1.0):
    c = args[0]
    if c is None:
        raise UnsupportedLayerError(
            node.op_type, pos, "it adds two computed tensors (a residual branch)"
        )
    if shape is None:
        raise UnsupportedLayerError(node.op_type, pos, "the width before it is unknown")
    n = _width(shape)
    return [affine(np.eye(n), sign * _per_sample(c, shape, node, pos), "bias", shape)]


def _sub(node, pos, args, shape):
    return _add(node, pos, args, shape, sign=-1.0)


def _mul(node, pos, args, shape, inverse=False):
    if args[0] is None or shape is None:
        raise UnsupportedLayerError(node.op_type, pos, "it scales by a computed tensor")
    d = _per_sample(args[0], shape, node, pos)
    if inverse:
        d = 1.0 / d
    return [affine(np.diag(d), np.zeros(len(d)), "scale", shape)]


def _div(node, pos, args, shape):
    return _mul(node, pos, args, shape, inverse=True)


def _relu(node, pos, args, shape):
    return [RELU]


def _leaky(node, pos, args, shape):
    return [("leaky", float(_attr(node, "alpha", 0.01)))]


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
    if args[0] is None:
        raise UnsupportedLayerError("Reshape", pos, "its target shape is computed, not constant")
    if shape is None:
        raise UnsupportedLayerError("Reshape", pos, "the shape before it is unknown")
    full = (1, *shape)
    target = [int(v) for v in np.asarray(args[0]).reshape(-1)]
    if not _attr(node, "allowzero", 0):
        target = [full[i] if v == 0 else v for i, v in enumerate(target)]
    if target.count(-1) == 1:
        known = int(np.prod([v for v in target if v != -1]))
        target[target.index(-1)] = int(np.prod(full)) // max(known, 1)
    if int(np.prod(target)) != int(np.prod(full)) or not target or target[0] != 1:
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
    return [("reshape", tuple(n for i, n in enumerate(full) if i not in drop and i > 0) or (1,))]


def _transpose(node, pos, args, shape):
    if shape is None:
        raise UnsupportedLayerError("Transpose", pos, "the shape before it is unknown")
    perm = _attr(node, "perm", None)
    perm = list(range(len(shape), -1, -1)) if perm is None else [int(p) for p in perm]
    if perm[0] != 0:
        raise UnsupportedLayerError("Transpose", pos, f"perm={perm} moves the batch axis")
    inner = [p - 1 for p in perm[1:]]
    P = structured.transpose_matrix(shape, inner)
    return [affine(P, np.zeros(len(P)), "transpose", tuple(shape[i] for i in inner))]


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
        p = [int(v) for v in _attr(node, "pads", [0] * (2 * d))]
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
    w = args[0]
    if w is None:
        raise UnsupportedLayerError(node.op_type, pos, "its weight is not a constant")
    w = np.asarray(w, dtype=np.float64)
    if w.ndim - 2 != d:
        raise UnsupportedLayerError(node.op_type, pos, f"a {w.ndim - 2}-D kernel on {shape}")
    kernel = w.shape[2:]
    strides = [int(v) for v in _attr(node, "strides", [1] * d)]
    dil = [int(v) for v in _attr(node, "dilations", [1] * d)]
    groups = int(_attr(node, "group", 1))
    transposed = node.op_type == "ConvTranspose"
    if transposed:
        if _attr(node, "output_shape", None) is not None:
            raise UnsupportedLayerError(node.op_type, pos, "output_shape= (give pads instead)")
        auto = _attr(node, "auto_pad", "NOTSET")
        if (auto.decode() if isinstance(auto, bytes) else auto) not in ("NOTSET", ""):
            raise UnsupportedLayerError(node.op_type, pos, f"auto_pad={auto!r}")
        p = [int(v) for v in _attr(node, "pads", [0] * (2 * d))]
        op = [int(v) for v in _attr(node, "output_padding", [0] * d)]
        M, out = structured.conv_transpose_matrix(
            w, shape, strides, (p[:d], p[d:]), op, dil, groups
        )
    else:
        pads = _pads(node, pos, shape, d, kernel, strides, dil)
        M, out = structured.conv_matrix(w, shape, strides, pads, dil, groups)
    bias = args[1] if len(args) > 1 and args[1] is not None else np.zeros(out[0])
    b = np.repeat(np.asarray(bias, dtype=np.float64), int(np.prod(out[1:])))
    return [affine(M, b, f"{'convtranspose' if transposed else 'conv'}{d}d", out)]


def _batchnorm(node, pos, args, shape):
    if len([o for o in node.output if o]) > 1 or _attr(node, "training_mode", 0):
        raise UnsupportedLayerError("BatchNormalization", pos, "it is in training mode")
    if any(a is None for a in args[:4]) or len(args) < 4:
        raise UnsupportedLayerError("BatchNormalization", pos, "its statistics are not constant")
    gamma, beta, mean, var = (np.asarray(a, dtype=np.float64).reshape(-1) for a in args[:4])
    d = gamma / np.sqrt(var + float(_attr(node, "epsilon", 1e-5)))
    shape = shape or (len(d),)
    w, b = structured.channel_affine(d, beta - d * mean, shape)
    return [affine(w, b, "batchnorm", shape)]


def _pool(node, pos, args, shape):
    shape, d = _spatial(node, pos, shape)
    if node.op_type.startswith("Global"):
        kernel, strides, dil, pads, ceil = tuple(shape[1:]), [1] * d, [1] * d, None, False
    else:
        kernel = [int(v) for v in _attr(node, "kernel_shape", [])]
        if len(kernel) != d:
            raise UnsupportedLayerError(node.op_type, pos, f"kernel_shape={kernel} on {shape}")
        strides = [int(v) for v in _attr(node, "strides", [1] * d)]
        dil = [int(v) for v in _attr(node, "dilations", [1] * d)]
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


def read_onnx(source, name: str | None = None, readers: dict | None = None) -> NetworkDefinition:
    """Read an ONNX model (a path or an ``onnx.ModelProto``) into a network description.

    ``readers`` extends or overrides :data:`OP_READERS`: operator type -> function of the node,
    its position, its constant operands and the shape of one sample of the running tensor
    (``None`` if unknown), returning read steps (:mod:`nsmlib.io._assemble`).
    """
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
    graph = model.graph
    consts = {init.name: to_array(init) for init in graph.initializer}
    inputs = [i for i in graph.input if i.name not in consts]
    if len(inputs) != 1:
        raise InputError(
            f"the ONNX graph has {len(inputs)} inputs; nsmlib reads single-input models"
        )
    current = inputs[0].name
    shape = _input_shape(inputs[0])
    declared = shape
    steps: list[Step] = []
    for idx, node in enumerate(graph.node):
        pos = f"node {idx} ({node.name or node.op_type})"
        if node.op_type == "Constant":
            value = _attr(node, "value", None)
            if value is None:
                raise UnsupportedLayerError("Constant", pos, "only tensor constants are read")
            consts[node.output[0]] = to_array(value)
            continue
        ins = [i for i in node.input if i]
        if node.op_type == "Shape" and ins == [current] and shape is not None:
            full = np.array((1, *shape), dtype=np.int64)  # the batch axis taken as 1
            start, end = _attr(node, "start", 0), _attr(node, "end", None)
            consts[node.output[0]] = full[start:end]
            continue
        if current not in ins and all(i in consts for i in ins):
            values = [consts.get(i) if i else None for i in node.input]
            folded = fold(node, values, lambda k, dflt, n=node: _attr(n, k, dflt))
            if folded is None:
                raise UnsupportedLayerError(node.op_type, pos, "on constants only")
            for out, value in zip(node.output, folded, strict=False):
                consts[out] = np.asarray(value)
            continue
        reader = table.get(node.op_type)
        if reader is None:
            raise UnsupportedLayerError(node.op_type, pos)
        if current not in ins:
            raise UnsupportedLayerError(
                node.op_type, pos, "it does not read the previous layer's output (a branch)"
            )
        others = [i for i in ins if i != current]
        if ins[0] != current and node.op_type not in ("Add", "Mul"):
            raise UnsupportedLayerError(node.op_type, pos, "the layer input must come first")
        for o in others:
            if o not in consts:
                raise UnsupportedLayerError(
                    node.op_type,
                    pos,
                    f"operand {o!r} is computed, not constant (a residual branch)",
                )
        args = [consts.get(o) for o in others]
        for step in reader(node, pos, args, shape):
            shape = step_shape(step, shape)
            steps.append(step)
        current = node.output[0]
    outs = [o.name for o in graph.output]
    if current not in outs:
        raise UnsupportedLayerError(
            "graph", "the output", "the chain of nodes does not reach the output"
        )
    if declared is not None and len(declared) == 1:
        return assemble(steps, name or "onnx-model", input_size=declared[0])
    return assemble(steps, name or "onnx-model", input_shape=declared)
