"""Read an ONNX file of a feed-forward ReLU network.

A binary file is parsed by protobuf with onnx's own messages but without importing the
``onnx`` package (:mod:`nsmlib.io._onnx_proto`: ``import onnx`` alone takes longer than most
solves of a small network); the ``onnx`` package is imported only for what that module hands
on (text formats, external data, subgraphs, exotic tensor types, unreadable files) and by
callers that pass an ``onnx.ModelProto``.

Supported operators (a registry: :data:`OP_READERS`): ``Gemm`` (any ``alpha``, ``beta``,
``transA=0``, ``transB``), ``MatMul`` with a constant right operand, ``Add`` / ``Sub`` of a
constant, ``Relu``, ``Flatten``, ``Identity`` and ``Dropout`` (inference).  The graph must be a
single chain from the input to the output; a node that reads anything but the running tensor and
constants (a residual branch) is rejected, as is every other operator, by type and node index.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nsmlib.errors import InputError, UnsupportedLayerError
from nsmlib.io._assemble import RELU, Step, affine, assemble
from nsmlib.io._onnx_proto import attribute_value, onnx_load, to_array
from nsmlib.io._onnx_proto import load as proto_load
from nsmlib.network import NetworkDefinition


def _attr(node, name: str, default):
    for a in node.attribute:
        if a.name == name:
            return attribute_value(a)
    return default


def _gemm(node, pos, args, width):
    if _attr(node, "transA", 0):
        raise UnsupportedLayerError("Gemm", pos, "transA=1 is not a layer on a batch of vectors")
    w = args[0]
    if w is None:
        raise UnsupportedLayerError("Gemm", pos, "its weight is not a constant")
    alpha, beta = float(_attr(node, "alpha", 1.0)), float(_attr(node, "beta", 1.0))
    # Y = alpha * X B' + beta * C with B' = B (transB=0, shape in x out) or B.T: W = B'.T
    weight = alpha * (w if _attr(node, "transB", 0) else w.T)
    n_out = weight.shape[0]
    c = args[1] if len(args) > 1 and args[1] is not None else np.zeros(n_out)
    bias = beta * np.broadcast_to(np.asarray(c, dtype=np.float64).reshape(-1), (n_out,))
    return [affine(weight, bias)]


def _matmul(node, pos, args, width):
    if args[0] is None or args[0].ndim != 2:
        raise UnsupportedLayerError("MatMul", pos, "its right operand is not a constant matrix")
    return [affine(args[0].T, np.zeros(args[0].shape[1]))]


def _add(node, pos, args, width, sign=1.0):
    c = args[0]
    if c is None:
        raise UnsupportedLayerError(
            node.op_type, pos, "it adds two computed tensors (a residual branch)"
        )
    c = np.asarray(c, dtype=np.float64).reshape(-1)
    if width is None:
        raise UnsupportedLayerError(node.op_type, pos, "the width before it is unknown")
    return [affine(np.eye(width), sign * np.broadcast_to(c, (width,)).copy())]


def _sub(node, pos, args, width):
    return _add(node, pos, args, width, sign=-1.0)


def _relu(node, pos, args, width):
    return [RELU]


def _skip(node, pos, args, width):
    return []


OP_READERS = {
    "Gemm": _gemm,
    "MatMul": _matmul,
    "Add": _add,
    "Sub": _sub,
    "Relu": _relu,
    "Flatten": _skip,
    "Identity": _skip,
    "Dropout": _skip,
}


def read_onnx(source, name: str | None = None, readers: dict | None = None) -> NetworkDefinition:
    """Read an ONNX model (a path or an ``onnx.ModelProto``) into a network description."""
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
    consts = {init.name: to_array(init).astype(np.float64) for init in graph.initializer}
    inputs = [i for i in graph.input if i.name not in consts]
    if len(inputs) != 1:
        raise InputError(
            f"the ONNX graph has {len(inputs)} inputs; nsmlib reads single-input models"
        )
    current = inputs[0].name
    dims = inputs[0].type.tensor_type.shape.dim
    width = int(dims[-1].dim_value) if dims and dims[-1].dim_value > 0 else None
    declared = width
    steps: list[Step] = []
    for idx, node in enumerate(graph.node):
        pos = f"node {idx} ({node.name or node.op_type})"
        if node.op_type == "Constant":
            value = _attr(node, "value", None)
            if value is None:
                raise UnsupportedLayerError("Constant", pos, "only tensor constants are read")
            consts[node.output[0]] = to_array(value).astype(np.float64)
            continue
        reader = table.get(node.op_type)
        if reader is None:
            raise UnsupportedLayerError(node.op_type, pos)
        ins = [i for i in node.input if i]
        if current not in ins:
            raise UnsupportedLayerError(
                node.op_type, pos, "it does not read the previous layer's output (a branch)"
            )
        others = [i for i in ins if i != current]
        if node.op_type in ("Add", "Sub", "MatMul") and ins[0] != current:
            if node.op_type != "Add":
                raise UnsupportedLayerError(node.op_type, pos, "the layer input must come first")
        if node.op_type == "Gemm" and ins[0] != current:
            raise UnsupportedLayerError("Gemm", pos, "the layer input must be its first operand")
        for o in others:
            if o not in consts:
                raise UnsupportedLayerError(
                    node.op_type,
                    pos,
                    f"operand {o!r} is computed, not constant (a residual branch)",
                )
        args = [consts.get(o) for o in others]
        new = reader(node, pos, args, width)
        for s in new:
            if s[0] == "affine":
                width = s[1].shape[0]
        steps += new
        current = node.output[0]
    outs = [o.name for o in graph.output]
    if current not in outs:
        raise UnsupportedLayerError(
            "graph", "the output", "the chain of nodes does not reach the output"
        )
    return assemble(steps, name or "onnx-model", input_size=declared)
