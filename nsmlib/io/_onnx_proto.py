"""ONNX messages without ``import onnx``: its generated protobuf module, loaded on its own.

``import onnx`` takes about 0.6 s (almost all of it ``ml_dtypes``), many times what reading and
solving a small network costs.  The messages themselves are ``onnx/onnx_ml_pb2.py``, plain
protobuf code: :func:`proto_module` executes that file without the package around it (0.02 to
0.05 s, protobuf's import included), so that :func:`load` parses a file with protobuf and
onnx's own schema, into the very classes ``onnx`` uses (``onnx.ModelProto is
proto_module().ModelProto`` once both are loaded).  :func:`to_array` and
:func:`attribute_value` are ``onnx.numpy_helper.to_array`` and
``onnx.helper.get_attribute_value`` for the common cases (tensors of numpy's native types,
scalar and list attributes) and hand everything else to those functions.

:func:`load` is ``onnx.load`` for a binary file: it calls ``onnx.load`` itself whenever the bytes
do not parse (so the error is onnx's), a tensor may live in external data (or the model holds
subgraphs or functions, which are not searched for it), or the generated module cannot be
found.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from functools import cache
from pathlib import Path

import numpy as np

# TensorProto.DataType -> numpy dtype, for the types numpy holds natively
DTYPES = {
    1: np.float32, 2: np.uint8, 3: np.int8, 4: np.uint16, 5: np.int16, 6: np.int32,
    7: np.int64, 9: np.bool_, 10: np.float16, 11: np.float64, 12: np.uint32, 13: np.uint64,
}  # fmt: skip
_EXTERNAL = 1  # TensorProto.DataLocation.EXTERNAL
# AttributeProto.AttributeType
_FLOAT, _INT, _STRING, _TENSOR, _GRAPH = 1, 2, 3, 4, 5
_FLOATS, _INTS, _STRINGS, _GRAPHS = 6, 7, 8, 10


@cache
def proto_module():
    """``onnx.onnx_ml_pb2`` (onnx's messages), without importing ``onnx``; ``None`` when it
    cannot be loaded that way."""
    loaded = sys.modules.get("onnx.onnx_ml_pb2")
    if loaded is not None:
        return loaded
    try:
        spec = importlib.util.find_spec("onnx")  # finds the package without running it
        if spec is None or not spec.submodule_search_locations:
            return None
        path = os.path.join(list(spec.submodule_search_locations)[0], "onnx_ml_pb2.py")
        if not os.path.isfile(path):
            return None
        pb2_spec = importlib.util.spec_from_file_location("nsmlib.io._onnx_ml_pb2", path)
        module = importlib.util.module_from_spec(pb2_spec)
        pb2_spec.loader.exec_module(module)
        return module
    except Exception:  # a protobuf or onnx layout this does not know: use onnx itself
        return None


def onnx_load(path: str | Path):
    """``onnx.load`` itself."""
    import onnx

    return onnx.load(str(path))


def load(path: str | Path):
    """``onnx.load(path)`` of a binary ONNX file, as an ``onnx.ModelProto``."""
    path = Path(path)
    pb2 = proto_module()
    if pb2 is None:
        return onnx_load(path)
    data = path.read_bytes()
    model = pb2.ModelProto()
    try:
        decoded = model.ParseFromString(data)
    except Exception:  # onnx.load raises its error
        return onnx_load(path)
    if decoded is not None and decoded != len(data):
        return onnx_load(path)
    if may_use_external_data(model):
        return onnx_load(path)  # onnx.load reads the external files
    return model


def may_use_external_data(model) -> bool:
    """Whether ``onnx.load`` would load external data into ``model``: a tensor of the graph
    stores its data outside, or the model holds subgraphs or functions (not looked into)."""
    if len(model.functions):
        return True
    for t in model.graph.initializer:
        if t.HasField("data_location") and t.data_location == _EXTERNAL:
            return True
    for node in model.graph.node:
        for a in node.attribute:
            if a.type in (_GRAPH, _GRAPHS):
                return True
            tensors = [a.t] if a.HasField("t") else []
            for t in [*tensors, *a.tensors]:
                if t.HasField("data_location") and t.data_location == _EXTERNAL:
                    return True
    return False


def to_array(t) -> np.ndarray:
    """``onnx.numpy_helper.to_array(t)`` of a ``TensorProto``."""
    dtype = DTYPES.get(t.data_type)
    external = t.HasField("data_location") and t.data_location == _EXTERNAL
    if dtype is None or external or t.HasField("segment") or sys.byteorder != "little":
        from onnx import numpy_helper

        return numpy_helper.to_array(t)
    dims = t.dims
    if t.HasField("raw_data"):
        return np.frombuffer(t.raw_data, dtype=dtype).reshape(dims)
    if t.data_type in (4, 5, 10):  # uint16, int16, float16: bit patterns in int32_data
        bits = np.array(t.int32_data, dtype=np.int32).view(np.uint32).astype(np.uint16)
        return bits.reshape(dims).view(dtype)
    if t.data_type == 9:  # bool
        bits = np.array(t.int32_data, dtype=np.int32).view(np.uint32).astype(np.uint8)
        return bits.view(dtype).reshape(dims)
    if t.data_type == 1:
        data, storage = t.float_data, np.float32
    elif t.data_type == 11:
        data, storage = t.double_data, np.float64
    elif t.data_type == 7:
        data, storage = t.int64_data, np.int64
    elif t.data_type in (12, 13):
        data, storage = t.uint64_data, np.uint64
    else:  # int32, int8, uint8
        data, storage = t.int32_data, np.int32
    return np.asarray(data, dtype=storage).astype(dtype).reshape(dims)


def attribute_value(a):
    """``onnx.helper.get_attribute_value(a)`` of an ``AttributeProto``."""
    if not a.ref_attr_name:
        if a.type == _FLOAT:
            return a.f
        if a.type == _INT:
            return a.i
        if a.type == _STRING:
            return a.s
        if a.type == _TENSOR:
            return a.t
        if a.type == _FLOATS:
            return list(a.floats)
        if a.type == _INTS:
            return list(a.ints)
        if a.type == _STRINGS:
            return list(a.strings)
    from onnx import helper

    return helper.get_attribute_value(a)
