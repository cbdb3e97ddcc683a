"""Readers: torch modules, state dicts and ONNX files -> :class:`~nsmlib.network.NetworkDefinition`.

:func:`read_network` picks a reader from a registry keyed by file suffix or object kind.
Every reader checks the size of what it builds against the caps of :mod:`nsmlib.io.limits`
(:class:`ReadLimits`) before allocating it.
"""

from __future__ import annotations

from pathlib import Path

from nsmlib.errors import InputError
from nsmlib.io.limits import ReadLimits, using
from nsmlib.io.onnx_graph import read_onnx
from nsmlib.io.state_dict import read_state_dict
from nsmlib.io.torch_module import read_torch_module
from nsmlib.network import NetworkDefinition
from nsmlib.registry import Registry

FILE_READERS = Registry("reader")
"""The model-file readers: suffix (lower case, with its dot) -> ``reader(path, name=...)``,
each with a label and a one-line description; :func:`read_network` picks one by a path's
suffix, and the command line's help and App 1's upload accept-list are built from it."""
FILE_READERS.add(
    ".onnx",
    read_onnx,
    "ONNX",
    "an ONNX graph, parsed as protocol buffers (external data refused)",
)
for _suffix in (".pt", ".pth", ".ckpt"):
    FILE_READERS.add(
        _suffix,
        read_state_dict,
        f"state dict ({_suffix})",
        "a torch state dict of Linear layers, read with torch.load(weights_only=True): tensors "
        "only, no pickled code",
    )
del _suffix


def read_network(
    source, name: str | None = None, limits: ReadLimits | None = None
) -> NetworkDefinition:
    """Read a network from a path (``.onnx``, ``.pt``, ``.pth``, ``.ckpt``), a torch module, a
    state dict, an ``onnx.ModelProto`` or a :class:`NetworkDefinition` (returned as is).

    Shipped surrogates' names are resolved above the readers, at the entry points:
    :func:`nsmlib.read_network` (:func:`nsmlib.shipped.read_network`) takes them too.

    ``limits`` replaces the caps on what reading may allocate (default:
    :func:`nsmlib.io.limits.default_limits`); a model over them raises
    :class:`~nsmlib.errors.InputError` before the large arrays exist."""
    with using(limits):
        return _read(source, name)


def _read(source, name: str | None) -> NetworkDefinition:
    if isinstance(source, NetworkDefinition):
        return source
    if isinstance(source, (str, Path)):
        path = Path(source)
        reader = FILE_READERS.get(path.suffix.lower())
        if reader is None:
            raise InputError(
                f"cannot read {path.name}: expected one of {', '.join(sorted(FILE_READERS))}"
            )
        if not path.is_file():
            raise InputError(f"model file not found: {path}")
        return reader(path, name=name or path.stem)
    if isinstance(source, dict):
        return read_state_dict(source, name=name)
    if type(source).__name__ == "ModelProto":
        return read_onnx(source, name=name)
    try:
        from torch import nn
    except ImportError:  # pragma: no cover
        nn = None
    if nn is not None and isinstance(source, nn.Module):
        return read_torch_module(source, name=name or type(source).__name__)
    raise InputError(f"cannot read a network from a {type(source).__name__}")


__all__ = [
    "read_network",
    "read_onnx",
    "read_state_dict",
    "read_torch_module",
    "FILE_READERS",
    "ReadLimits",
]
