"""Write a network description as an ONNX file (Gemm and Relu nodes) with the ``onnx`` package."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def to_onnx(network, path: str | Path | None = None, opset: int = 17):
    """An ``onnx.ModelProto`` of ``network`` (input ``x``: (batch, n), output ``y``); saved if
    ``path`` is given."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    nodes, inits = [], []
    current = "x"
    for i, layer in enumerate(network.layers):
        w, b = f"W{i}", f"b{i}"
        inits.append(numpy_helper.from_array(layer.weight.astype(np.float32), w))
        inits.append(numpy_helper.from_array(layer.bias.astype(np.float32), b))
        out = "y" if i == len(network.layers) - 1 else f"a{i}"
        nodes.append(
            helper.make_node(
                "Gemm", [current, w, b], [out], alpha=1.0, beta=1.0, transB=1, name=f"gemm{i}"
            )
        )
        current = out
        if layer.activation == "relu":
            nodes.append(helper.make_node("Relu", [current], [f"h{i}"], name=f"relu{i}"))
            current = f"h{i}"
    graph = helper.make_graph(
        nodes,
        network.name,
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", network.input_size])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["batch", network.output_size])],
        initializer=inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    if path is not None:
        onnx.save(model, str(path))
    return model


def to_state_dict(network) -> dict:
    """``{"layers.<i>.weight": tensor, ...}`` in float32, the format of the paper's checkpoints."""
    import torch

    out = {}
    for i, layer in enumerate(network.layers):
        out[f"layers.{i}.weight"] = torch.as_tensor(layer.weight, dtype=torch.float32)
        out[f"layers.{i}.bias"] = torch.as_tensor(layer.bias, dtype=torch.float32)
    return out
