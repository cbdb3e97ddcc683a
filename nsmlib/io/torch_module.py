"""Read an in-memory ``torch.nn.Sequential`` into a network description.

Supported modules (a registry: :data:`MODULE_READERS` maps a module class to a reader):
``Linear`` (on the last axis), ``ReLU``, ``LeakyReLU``, ``Identity``, ``Dropout`` (ignored: it
is the identity in eval mode), ``Flatten`` and ``Unflatten`` of the per-sample axes,
``Conv1d`` / ``Conv2d`` and ``ConvTranspose1d`` / ``ConvTranspose2d`` (any stride, padding,
output padding, dilation and groups; zero padding), ``MaxPool1d`` / ``MaxPool2d``,
``AvgPool1d`` / ``AvgPool2d`` and ``BatchNorm1d`` / ``BatchNorm2d`` in eval mode, folded into
the affine map

.. math::

    \\mathrm{BN}(a) = \\gamma \\odot \\frac{a - \\mu}{\\sqrt{\\sigma^2 + \\epsilon}} + \\beta,

and nested ``Sequential`` containers (:mod:`nsmlib.io.structured` turns convolutions and pooling
into affine maps, :mod:`nsmlib.io._assemble` rewrites leaky ReLUs and max pooling as ReLUs).
Anything else, a 3-D kernel or a padding mode other than zeros is rejected by name and position.
So are parameters that are not finite or beyond :data:`nsmlib.io.limits.MAX_ABS_WEIGHT`, a
negative running variance, and a map over the caps of :mod:`nsmlib.io.limits` (checked from the
shapes before the map is built).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np

import nsmlib.io.limits as _limits
import nsmlib.io.structured as structured
from nsmlib.errors import DimensionError, InputError, UnsupportedLayerError
from nsmlib.io._assemble import RELU, Step, affine, assemble, step_shape
from nsmlib.network import NetworkDefinition

Shape = tuple[int, ...]


def _np(t, what: str = "a parameter") -> np.ndarray:
    """A parameter or buffer as float64, refused unless dense, real, finite and within
    :data:`nsmlib.io.limits.MAX_ABS_WEIGHT`."""
    import torch

    if t.layout != torch.strided or t.is_complex():
        raise InputError(
            f"{what} is a {'sparse' if t.layout != torch.strided else 'complex'} tensor"
        )
    _limits.check_entries(t.numel(), what)
    return _limits.check_values(t.detach().cpu().to(dtype=torch.float64).numpy(), what)


def _linear(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    w = _np(mod.weight, "its weight")
    b = _np(mod.bias, "its bias") if mod.bias is not None else np.zeros(w.shape[0])
    if shape is None or len(shape) == 1:
        return [affine(w, b)]
    if shape[-1] != w.shape[1]:
        raise UnsupportedLayerError(
            "Linear", pos, f"it takes {w.shape[1]} features but the last axis of {shape} differs"
        )
    rep = _limits.size(shape[:-1])  # a Linear acts on the last axis of every position
    _limits.check_matrix(rep * w.shape[0], rep * w.shape[1], "its map of every position")
    return [affine(np.kron(np.eye(rep), w), np.tile(b, rep), "dense", (*shape[:-1], w.shape[0]))]


def _batchnorm(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    kind = type(mod).__name__
    if mod.training:
        raise UnsupportedLayerError(
            kind, pos, "it is in training mode; call model.eval() before reading"
        )
    if mod.running_mean is None or mod.running_var is None:
        raise UnsupportedLayerError(kind, pos, "it keeps no running statistics")
    var = _np(mod.running_var, "its running variance")
    if np.any(var < 0) or np.any(var + mod.eps <= 0):
        raise InputError(f"{kind} at {pos}: its running variance is negative (or zero, eps=0)")
    with np.errstate(all="ignore"):
        scale = 1.0 / np.sqrt(var + mod.eps)
    gamma = _np(mod.weight, "its weight") if mod.weight is not None else np.ones_like(scale)
    beta = _np(mod.bias, "its bias") if mod.bias is not None else np.zeros_like(scale)
    with np.errstate(all="ignore"):
        d = gamma * scale
        shift = beta - d * _np(mod.running_mean, "its running mean")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(shift))):
        raise InputError(f"{kind} at {pos}: its folded scale overflows")
    shape = shape or (len(d),)
    w, b = structured.channel_affine(d, shift, shape, diagonal=True)
    return [affine(w, b, "batchnorm", shape)]


def _check_padding_mode(mod, pos: str) -> None:
    if getattr(mod, "padding_mode", "zeros") != "zeros":
        raise UnsupportedLayerError(
            type(mod).__name__, pos, f"padding_mode={mod.padding_mode!r} (only zero padding)"
        )


def _spatial(mod, pos: str, shape: Shape | None, d: int) -> Shape:
    if shape is None or len(shape) != d + 1:
        raise UnsupportedLayerError(
            type(mod).__name__,
            pos,
            f"it needs a (channels, {'length' if d == 1 else 'height, width'}) input but gets "
            f"{'an unknown shape (pass input_shape=)' if shape is None else shape}",
        )
    return shape


def _pads(mod, d: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    if isinstance(mod.padding, str):
        if mod.padding == "valid":
            return (0,) * d, (0,) * d
        total = [mod.dilation[a] * (mod.kernel_size[a] - 1) for a in range(d)]  # "same"
        return tuple(t // 2 for t in total), tuple(t - t // 2 for t in total)
    p = structured.per_axis(mod.padding, d)
    return p, p


def _conv(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    d = mod.weight.ndim - 2
    _check_padding_mode(mod, pos)
    shape = _spatial(mod, pos, shape, d)
    M, out = structured.conv_matrix(
        _np(mod.weight, "its weight"), shape, mod.stride, _pads(mod, d), mod.dilation, mod.groups
    )
    return [affine(M, _bias(mod, out), f"conv{d}d", out)]


def _bias(mod, out: Shape) -> np.ndarray:
    per = int(np.prod(out[1:]))
    return (
        np.repeat(_np(mod.bias, "its bias"), per)
        if mod.bias is not None
        else np.zeros(out[0] * per)
    )


def _conv_transpose(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    d = mod.weight.ndim - 2
    _check_padding_mode(mod, pos)
    shape = _spatial(mod, pos, shape, d)
    p = structured.per_axis(mod.padding, d)
    M, out = structured.conv_transpose_matrix(
        _np(mod.weight, "its weight"),
        shape,
        mod.stride,
        (p, p),
        mod.output_padding,
        mod.dilation,
        mod.groups,
    )
    return [affine(M, _bias(mod, out), f"convtranspose{d}d", out)]


def _pool_args(mod, d: int):
    k = structured.per_axis(mod.kernel_size, d)
    s = structured.per_axis(mod.stride if mod.stride is not None else k, d)
    p = structured.per_axis(mod.padding, d)
    return k, s, (p, p)


def _maxpool(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    d = 1 if "1d" in type(mod).__name__ else 2
    if mod.return_indices:
        raise UnsupportedLayerError(type(mod).__name__, pos, "return_indices=True")
    shape = _spatial(mod, pos, shape, d)
    k, s, pads = _pool_args(mod, d)
    windows, _, out = structured.pool_windows(shape, k, s, pads, mod.dilation, mod.ceil_mode)
    return [("maxpool", windows, out)]


def _avgpool(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    d = 1 if "1d" in type(mod).__name__ else 2
    shape = _spatial(mod, pos, shape, d)
    k, s, pads = _pool_args(mod, d)
    windows, counts, out = structured.pool_windows(shape, k, s, pads, 1, mod.ceil_mode)
    if getattr(mod, "divisor_override", None):
        div = np.full(len(windows), float(mod.divisor_override))
    elif mod.count_include_pad:
        div = counts
    else:
        div = np.array([len(w) for w in windows])
    M = structured.average_matrix(windows, div, _limits.size(shape))
    return [affine(M, np.zeros(M.shape[0]), "avgpool", out)]


def _flatten(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    if shape is None:
        return []
    full = (1, *shape)
    start, end = mod.start_dim % len(full), mod.end_dim % len(full)
    if start == 0:
        raise UnsupportedLayerError("Flatten", pos, "it flattens the batch dimension")
    new = (*full[1:start], int(np.prod(full[start : end + 1])), *full[end + 1 :])
    return [("reshape", new)]


def _unflatten(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    if shape is None:
        raise UnsupportedLayerError("Unflatten", pos, "the shape before it is unknown")
    full = (1, *shape)
    dim = mod.dim % len(full)
    if dim == 0:
        raise UnsupportedLayerError("Unflatten", pos, "it unflattens the batch dimension")
    sizes = [int(v) for v in mod.unflattened_size]
    if -1 in sizes:
        known = int(np.prod([v for v in sizes if v != -1]))
        sizes[sizes.index(-1)] = full[dim] // known
    if int(np.prod(sizes)) != full[dim]:
        raise UnsupportedLayerError("Unflatten", pos, f"{tuple(sizes)} does not hold {full[dim]}")
    return [("reshape", (*full[1:dim], *sizes, *full[dim + 1 :]))]


def _skip(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    return []


def _relu(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    return [RELU]


def _leaky(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    return [("leaky", float(mod.negative_slope))]


def _three_d(mod, pos: str, shape: Shape | None = None) -> list[Step]:
    raise UnsupportedLayerError(type(mod).__name__, pos, "3-D kernels are not supported")


def _module_readers() -> dict[type, Callable]:
    from torch import nn

    return {
        nn.Linear: _linear,
        nn.ReLU: _relu,
        nn.LeakyReLU: _leaky,
        nn.Identity: _skip,
        nn.Dropout: _skip,
        nn.Dropout1d: _skip,
        nn.Dropout2d: _skip,
        nn.Flatten: _flatten,
        nn.Unflatten: _unflatten,
        nn.BatchNorm1d: _batchnorm,
        nn.BatchNorm2d: _batchnorm,
        nn.Conv1d: _conv,
        nn.Conv2d: _conv,
        nn.ConvTranspose1d: _conv_transpose,
        nn.ConvTranspose2d: _conv_transpose,
        nn.MaxPool1d: _maxpool,
        nn.MaxPool2d: _maxpool,
        nn.AvgPool1d: _avgpool,
        nn.AvgPool2d: _avgpool,
        nn.Conv3d: _three_d,
        nn.ConvTranspose3d: _three_d,
        nn.MaxPool3d: _three_d,
        nn.AvgPool3d: _three_d,
        nn.BatchNorm3d: _three_d,
    }


def _call(reader: Callable, mod, pos: str, shape: Shape | None) -> list[Step]:
    # readers given by users may take (module, position) only
    if len(inspect.signature(reader).parameters) >= 3:
        return reader(mod, pos, shape)
    return reader(mod, pos)


def _steps(seq, prefix: str, readers: dict, shape: Shape | None) -> tuple[list[Step], Shape | None]:
    from torch import nn

    steps: list[Step] = []
    for idx, (child_name, mod) in enumerate(seq.named_children()):
        pos = (
            f"position {prefix}{idx} ({child_name!s})" if not prefix else f"position {prefix}{idx}"
        )
        if isinstance(mod, nn.Sequential):
            inner, shape = _steps(mod, f"{prefix}{idx}.", readers, shape)
            steps += inner
            continue
        reader = readers.get(type(mod))
        if reader is None:
            raise UnsupportedLayerError(type(mod).__name__, pos)
        if shape is None and isinstance(mod, nn.Linear):
            shape = (mod.in_features,)
        try:
            produced = _call(reader, mod, pos, shape)
        except (DimensionError, InputError) as exc:
            msg = " ".join(str(exc).split())
            kind = type(mod).__name__
            raise _limits.reworded(exc, "" if pos in msg else f"{kind} at {pos}: ") from None
        for step in produced:
            shape = step_shape(step, shape)
            steps.append(step)
    return steps, shape


def read_torch_module(
    module,
    name: str = "torch-model",
    readers: dict | None = None,
    input_shape: tuple[int, ...] | None = None,
    limits: _limits.ReadLimits | None = None,
) -> NetworkDefinition:
    """Read a ``torch.nn.Sequential`` (or a module whose ``layers`` is one).

    Parameters
    ----------
    module
        The model.  A module that is not a ``Sequential`` is read through its ``layers``
        attribute if that is one, else rejected.
    readers
        Entries that override or extend :data:`MODULE_READERS` (class -> function of the module,
        its position and, if it takes a third argument, the shape of one input sample, returning
        steps).
    input_shape
        The shape of one input sample, channels first, e.g. ``(1, 7, 7)``; needed when the model
        starts with a convolution or pooling (a model starting with ``Linear`` gives its own).
        The network's input is that tensor flattened in C order.
    limits
        Caps on what reading may allocate (default: those of :mod:`nsmlib.io.limits`).
    """
    with _limits.using(limits):
        return _read_torch_module(module, name, readers, input_shape)


def _read_torch_module(module, name, readers, input_shape) -> NetworkDefinition:
    from torch import nn

    table = _module_readers()
    table.update(readers or {})
    if not isinstance(module, nn.Sequential):
        inner = getattr(module, "layers", None)
        if isinstance(inner, nn.Sequential) and all(
            isinstance(m, nn.Linear) for m in inner.children()
        ):
            # The paper authors' MLP: Linear layers with ReLU between them in forward().
            steps: list[Step] = []
            children = list(inner.children())
            for i, lin in enumerate(children):
                steps += _linear(lin, f"layers.{i}")
                if i < len(children) - 1:
                    steps.append(RELU)
            return assemble(steps, name)
        raise UnsupportedLayerError(
            type(module).__name__, "the top level", "nsmlib reads torch.nn.Sequential models"
        )
    shape = tuple(int(v) for v in input_shape) if input_shape is not None else None
    steps, _ = _steps(module, "", table, shape)
    if not steps:
        raise InputError("the model holds no affine layer")
    first = next((s for s in steps if s[0] == "affine"), None)
    if shape is None and first is not None:
        shape = (first[1].shape[1],)
    return assemble(steps, name, input_shape=shape)
