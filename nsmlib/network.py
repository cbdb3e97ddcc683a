r"""The plain description of a piecewise-linear network that every formulation reads.

A piecewise-linear neural surrogate model (PL-NSM) is

.. math::

    F(x) = f^L \circ g^{L-1} \circ f^{L-1} \circ \dots \circ g^1 \circ f^1 (x),
    \qquad f^l(v) = W^l v + b^l, \qquad g^l(a) = \max(a, 0),

an alternation of affine maps :math:`f^l` and element-wise ReLUs :math:`g^l`; the last affine map
has no activation.  :class:`NetworkDefinition` holds exactly the weights :math:`W^l`, biases
:math:`b^l` and the activation after each affine map, as ``float64`` numpy arrays.  Readers
(:mod:`nsmlib.io`) make one from torch or ONNX; formulations (:mod:`nsmlib.formulation`)
turn one into a mixed-integer program and never import torch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from nsmlib.errors import DimensionError, InputError

ACTIVATIONS = ("relu", "linear")


@dataclass(frozen=True)
class AffineLayer:
    r"""One affine map :math:`a = W v + b` followed by an activation.

    Parameters
    ----------
    weight
        :math:`W`, shape ``(out, in)``.
    bias
        :math:`b`, shape ``(out,)``.
    activation
        ``"relu"`` or ``"linear"`` (no activation).
    kind
        What the map was read from: ``"dense"``, ``"conv1d"``, ``"convtranspose2d"``,
        ``"maxpool"``, ... joined by ``+`` where readers composed several (``"conv1d+batchnorm"``).
        Formulations ignore it; pictures use it with ``shape``.
    shape
        The shape of one sample of the layer's output, channels first (``(C, L)`` or
        ``(C, H, W)``); ``None`` for a plain vector.  The output is that tensor in C order.
    """

    weight: np.ndarray
    bias: np.ndarray
    activation: str = "relu"
    kind: str = field(default="dense", compare=False)
    shape: tuple[int, ...] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        w = np.asarray(self.weight, dtype=np.float64)
        b = np.asarray(self.bias, dtype=np.float64).reshape(-1)
        if w.ndim != 2:
            raise DimensionError(f"a layer's weight must be a matrix, got shape {w.shape}")
        if b.shape[0] != w.shape[0]:
            raise DimensionError(
                f"bias has {b.shape[0]} entries but the weight has {w.shape[0]} rows"
            )
        if self.activation not in ACTIVATIONS:
            raise InputError(f"activation must be one of {ACTIVATIONS}, got {self.activation!r}")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise InputError("a layer holds NaN or infinite weights")
        object.__setattr__(self, "weight", w)
        object.__setattr__(self, "bias", b)
        if self.shape is not None:
            shape = tuple(int(n) for n in self.shape)
            if int(np.prod(shape)) != w.shape[0]:
                raise DimensionError(f"layer shape {shape} does not hold {w.shape[0]} outputs")
            object.__setattr__(self, "shape", shape)

    @property
    def in_features(self) -> int:
        return int(self.weight.shape[1])

    @property
    def out_features(self) -> int:
        return int(self.weight.shape[0])


@dataclass(frozen=True)
class NetworkDefinition:
    """An ordered list of affine layers with ReLU or no activation after each.

    Parameters
    ----------
    layers
        The affine layers in order.  Every layer but the last must be ``"relu"``; the last is
        ``"linear"``.  Consecutive layers must chain (``out`` of one is ``in`` of the next).
    name
        A label used in results and plots.
    """

    layers: tuple[AffineLayer, ...]
    name: str = "network"
    metadata: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        layers = tuple(self.layers)
        if not layers:
            raise DimensionError("a network needs at least one affine layer")
        for i in range(1, len(layers)):
            if layers[i].in_features != layers[i - 1].out_features:
                raise DimensionError(
                    f"layer {i} expects {layers[i].in_features} inputs but layer {i - 1} "
                    f"gives {layers[i - 1].out_features}"
                )
        for i, layer in enumerate(layers[:-1]):
            if layer.activation != "relu":
                raise InputError(f"layer {i} has no ReLU; fold consecutive affine maps first")
        if layers[-1].activation != "linear":
            raise InputError("the last layer must be affine with no activation")
        object.__setattr__(self, "layers", layers)

    # -- shape -----------------------------------------------------------------------------
    @property
    def input_size(self) -> int:
        return self.layers[0].in_features

    @property
    def output_size(self) -> int:
        return self.layers[-1].out_features

    @property
    def hidden_sizes(self) -> list[int]:
        """Widths of the layers followed by a ReLU."""
        return [layer.out_features for layer in self.layers if layer.activation == "relu"]

    @property
    def num_relus(self) -> int:
        return int(sum(self.hidden_sizes))

    def describe(self) -> str:
        """``"4 -> [100, 100] -> 201"`` style summary."""
        return f"{self.input_size} -> {self.hidden_sizes} -> {self.output_size}"

    def summary(self) -> list[dict]:
        """One row per layer: index, kind, output shape, width, activation and nonzero weights
        (a convolution's matrix is mostly zeros)."""
        return [
            {
                "layer": i,
                "kind": layer.kind,
                "shape": layer.shape or (layer.out_features,),
                "outputs": layer.out_features,
                "activation": layer.activation,
                "nonzeros": int(np.count_nonzero(layer.weight)),
            }
            for i, layer in enumerate(self.layers)
        ]

    # -- evaluation ------------------------------------------------------------------------
    def _as_batch(self, x: np.ndarray | Sequence[float]) -> tuple[np.ndarray, bool]:
        arr = np.asarray(x, dtype=np.float64)
        single = arr.ndim == 1
        arr = np.atleast_2d(arr)
        if arr.ndim != 2 or arr.shape[1] != self.input_size:
            raise DimensionError(
                f"design has shape {np.shape(x)} but the network takes {self.input_size} inputs"
            )
        return arr, single

    def forward(self, x: np.ndarray | Sequence[float]) -> np.ndarray:
        """Evaluate :math:`F(x)` in float64 for one design ``(n,)`` or a batch ``(m, n)``."""
        v, single = self._as_batch(x)
        for layer in self.layers:
            v = v @ layer.weight.T + layer.bias
            if layer.activation == "relu":
                v = np.maximum(v, 0.0)
        return v[0] if single else v

    def pre_activations(self, x: np.ndarray | Sequence[float]) -> list[np.ndarray]:
        """Pre-activations :math:`W^l v^{l-1} + b^l` of every layer, each ``(m, out_l)``."""
        v, _ = self._as_batch(x)
        out = []
        for layer in self.layers:
            a = v @ layer.weight.T + layer.bias
            out.append(a)
            v = np.maximum(a, 0.0) if layer.activation == "relu" else a
        return out

    def activation_pattern(self, x: np.ndarray | Sequence[float]) -> list[np.ndarray]:
        """Boolean on/off pattern of every ReLU layer at a single design."""
        pre = self.pre_activations(np.asarray(x, dtype=np.float64).reshape(1, -1))
        return [
            a[0] > 0
            for a, layer in zip(pre, self.layers, strict=True)
            if layer.activation == "relu"
        ]

    def to_torch(self, dtype=None):
        """An equivalent ``torch.nn.Sequential`` (imports torch on demand)."""
        import torch
        from torch import nn

        dtype = dtype or torch.float64
        mods: list[nn.Module] = []
        for layer in self.layers:
            lin = nn.Linear(layer.in_features, layer.out_features, dtype=dtype)
            with torch.no_grad():
                lin.weight.copy_(torch.as_tensor(layer.weight, dtype=dtype))
                lin.bias.copy_(torch.as_tensor(layer.bias, dtype=dtype))
            mods.append(lin)
            if layer.activation == "relu":
                mods.append(nn.ReLU())
        net = nn.Sequential(*mods)
        net.requires_grad_(False)
        return net.eval()


def mlp(weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], name: str = "network"):
    """Build a :class:`NetworkDefinition` with ReLU after every layer but the last."""
    if len(weights) != len(biases):
        raise DimensionError(f"{len(weights)} weight matrices but {len(biases)} bias vectors")
    n = len(weights)
    layers = tuple(
        AffineLayer(w, b, "relu" if i < n - 1 else "linear")
        for i, (w, b) in enumerate(zip(weights, biases, strict=True))
    )
    return NetworkDefinition(layers, name=name)


def random_mlp(sizes: Sequence[int], seed: int = 0, name: str | None = None) -> NetworkDefinition:
    """A seeded random ReLU network with He-scaled weights, for tests and teaching.

    Parameters
    ----------
    sizes
        ``[inputs, hidden..., outputs]``.
    seed
        Seed of numpy's generator.
    """
    rng = np.random.default_rng(seed)
    ws, bs = [], []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        ws.append(rng.normal(0.0, np.sqrt(2.0 / fan_in), size=(fan_out, fan_in)))
        bs.append(rng.normal(0.0, 0.3, size=fan_out))
    return mlp(ws, bs, name=name or f"random{list(sizes)}")
