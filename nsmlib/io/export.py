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


def module_to_onnx(model, input_size: int, path: str | Path | None = None, opset: int = 17):
    """An ``onnx.ModelProto`` of a ``torch.nn.Sequential`` of ``Linear``, ``BatchNorm1d``,
    ``ReLU``, ``Unflatten``, ``Conv1d``, ``ConvTranspose1d`` and ``Flatten`` modules (the
    convolutional surrogates), with the convolutions kept as ``Conv`` / ``ConvTranspose`` nodes,
    so the file holds their kernels rather than their matrices.  Input ``x``: (batch, n)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper
    from torch import nn

    from nsmlib.errors import UnsupportedLayerError

    nodes, inits = [], []
    current = "x"

    def const(name: str, value) -> str:
        arr = value.detach().cpu().numpy() if hasattr(value, "detach") else np.asarray(value)
        inits.append(
            numpy_helper.from_array(arr if arr.dtype.kind == "i" else arr.astype(np.float32), name)
        )
        return name

    for i, mod in enumerate(model):
        out = f"t{i}"
        if isinstance(mod, nn.Linear):
            args = [current, const(f"W{i}", mod.weight), const(f"b{i}", mod.bias)]
            nodes.append(helper.make_node("Gemm", args, [out], transB=1))
        elif isinstance(mod, nn.BatchNorm1d):
            args = [current] + [
                const(f"{k}{i}", getattr(mod, a))
                for k, a in (
                    ("g", "weight"),
                    ("be", "bias"),
                    ("mu", "running_mean"),
                    ("var", "running_var"),
                )
            ]
            nodes.append(helper.make_node("BatchNormalization", args, [out], epsilon=mod.eps))
        elif isinstance(mod, nn.ReLU):
            nodes.append(helper.make_node("Relu", [current], [out]))
        elif isinstance(mod, nn.Unflatten):
            shape = const(f"shape{i}", np.array([-1, *mod.unflattened_size], dtype=np.int64))
            nodes.append(helper.make_node("Reshape", [current, shape], [out]))
        elif isinstance(mod, (nn.Conv1d, nn.ConvTranspose1d)):
            op = "Conv" if isinstance(mod, nn.Conv1d) else "ConvTranspose"
            args = [current, const(f"W{i}", mod.weight)]
            if mod.bias is not None:
                args.append(const(f"b{i}", mod.bias))
            attrs = dict(
                kernel_shape=list(mod.kernel_size), strides=list(mod.stride),
                pads=list(mod.padding) * 2, dilations=list(mod.dilation), group=mod.groups,
            )  # fmt: skip
            if op == "ConvTranspose":
                attrs["output_padding"] = list(mod.output_padding)
            nodes.append(helper.make_node(op, args, [out], **attrs))
        elif isinstance(mod, nn.Flatten):
            nodes.append(helper.make_node("Flatten", [current], [out], axis=1))
        else:
            raise UnsupportedLayerError(type(mod).__name__, f"position {i}", "not exported")
        current = out
    nodes.append(helper.make_node("Identity", [current], ["y"]))
    graph = helper.make_graph(
        nodes,
        "surrogate",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", input_size])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["batch", None])],
        initializer=inits,
    )
    model_proto = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)])
    model_proto.ir_version = 8
    onnx.checker.check_model(model_proto)
    if path is not None:
        onnx.save(model_proto, str(path))
    return model_proto
