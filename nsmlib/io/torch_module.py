"""Read an in-memory ``torch.nn.Sequential`` into a network description.

Supported modules (a registry: :data:`MODULE_READERS` maps a module class to a reader):
``Linear``, ``ReLU``, ``Identity``, ``Dropout`` (ignored: it is the identity in eval mode),
``Flatten`` of a batch of vectors, ``BatchNorm1d`` in eval mode, folded into the affine map

.. math::

    \\mathrm{BN}(a) = \\gamma \\odot \\frac{a - \\mu}{\\sqrt{\\sigma^2 + \\epsilon}} + \\beta,

and nested ``Sequential`` containers.  Anything else is rejected by name and position.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from nsmlib.errors import UnsupportedLayerError
from nsmlib.io._assemble import RELU, Step, affine, assemble
from nsmlib.network import NetworkDefinition


def _np(t) -> np.ndarray:
    return t.detach().cpu().to(dtype=__import__("torch").float64).numpy()


def _linear(mod, pos: str) -> list[Step]:
    w = _np(mod.weight)
    b = _np(mod.bias) if mod.bias is not None else np.zeros(w.shape[0])
    return [affine(w, b)]


def _batchnorm(mod, pos: str) -> list[Step]:
    if mod.training:
        raise UnsupportedLayerError(
            "BatchNorm1d", pos, "it is in training mode; call model.eval() before reading"
        )
    if mod.running_mean is None or mod.running_var is None:
        raise UnsupportedLayerError("BatchNorm1d", pos, "it keeps no running statistics")
    scale = 1.0 / np.sqrt(_np(mod.running_var) + mod.eps)
    gamma = _np(mod.weight) if mod.weight is not None else np.ones_like(scale)
    beta = _np(mod.bias) if mod.bias is not None else np.zeros_like(scale)
    d = gamma * scale
    return [affine(np.diag(d), beta - d * _np(mod.running_mean))]


def _skip(mod, pos: str) -> list[Step]:
    return []


def _relu(mod, pos: str) -> list[Step]:
    return [RELU]


def _module_readers() -> dict[type, Callable]:
    from torch import nn

    return {
        nn.Linear: _linear,
        nn.ReLU: _relu,
        nn.Identity: _skip,
        nn.Dropout: _skip,
        nn.Flatten: _skip,
        nn.BatchNorm1d: _batchnorm,
    }


def _steps(seq, prefix: str, readers: dict) -> list[Step]:
    from torch import nn

    steps: list[Step] = []
    for idx, (child_name, mod) in enumerate(seq.named_children()):
        pos = (
            f"position {prefix}{idx} ({child_name!s})" if not prefix else f"position {prefix}{idx}"
        )
        if isinstance(mod, nn.Sequential):
            steps += _steps(mod, f"{prefix}{idx}.", readers)
            continue
        reader = readers.get(type(mod))
        if reader is None:
            raise UnsupportedLayerError(type(mod).__name__, pos)
        steps += reader(mod, pos)
    return steps


def read_torch_module(
    module, name: str = "torch-model", readers: dict | None = None
) -> NetworkDefinition:
    """Read a ``torch.nn.Sequential`` (or a module whose ``layers`` is one).

    Parameters
    ----------
    module
        The model.  A module that is not a ``Sequential`` is read through its ``layers``
        attribute if that is one, else rejected.
    readers
        Entries that override or extend :data:`MODULE_READERS` (class -> function returning steps).
    """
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
    return assemble(_steps(module, "", table), name)
