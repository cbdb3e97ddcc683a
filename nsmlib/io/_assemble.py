"""Turn a flat list of read operations into a :class:`~nsmlib.network.NetworkDefinition`.

Readers emit ``("affine", W, b)`` and ``("relu",)`` steps; consecutive affine steps (a Linear
followed by a folded BatchNorm, MatMul then Add, ...) are composed into one, exactly.
"""

from __future__ import annotations

import numpy as np

from nsmlib.errors import InputError
from nsmlib.network import AffineLayer, NetworkDefinition

Step = tuple


def affine(weight: np.ndarray, bias: np.ndarray) -> Step:
    return ("affine", np.asarray(weight, dtype=np.float64), np.asarray(bias, dtype=np.float64))


RELU: Step = ("relu",)


def assemble(steps: list[Step], name: str, input_size: int | None = None) -> NetworkDefinition:
    """Compose consecutive affine maps and pair each with the ReLU that follows it.

    A ReLU that ends the model gets an identity output layer after it, so the description
    always ends in an affine layer without activation.
    """
    layers: list[AffineLayer] = []
    w: np.ndarray | None = None
    b: np.ndarray | None = None
    for step in steps:
        if step[0] == "affine":
            sw, sb = step[1], step[2]
            if w is None:
                w, b = sw, sb
            else:
                if sw.shape[1] != w.shape[0]:
                    raise InputError(
                        f"an affine map takes {sw.shape[1]} inputs after one giving {w.shape[0]}"
                    )
                w, b = sw @ w, sw @ b + sb
        elif step[0] == "relu":
            if w is None:
                if not layers:
                    raise InputError(
                        "the model starts with a ReLU; nsmlib needs an affine map first"
                    )
                continue  # ReLU after ReLU is the same ReLU
            layers.append(AffineLayer(w, b, "relu"))
            w = b = None
    if w is None:
        if not layers:
            raise InputError("the model holds no affine layer")
        n = layers[-1].out_features
        w, b = np.eye(n), np.zeros(n)
    layers.append(AffineLayer(w, b, "linear"))
    net = NetworkDefinition(tuple(layers), name=name)
    if input_size is not None and net.input_size != input_size:
        raise InputError(
            f"model declares {input_size} inputs but its first layer takes {net.input_size}"
        )
    return net
