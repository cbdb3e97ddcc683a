"""Read a state dict of consecutive ``Linear`` layers (a ``.pt`` / ``.ckpt`` file or a dict).

Keys look like ``<prefix>.<i>.weight`` and ``<prefix>.<i>.bias``; layers are ordered by ``i`` and
read as a multilayer perceptron with ReLU after every layer but the last (the format of the
paper's published checkpoints).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from nsmlib.errors import InputError, UnsupportedLayerError
from nsmlib.network import NetworkDefinition, mlp

_KEY = re.compile(r"^(?P<prefix>.*?)(?P<idx>\d+)\.(?P<kind>weight|bias)$")


def load_state_dict(path: str | Path) -> dict:
    """``torch.load`` with ``weights_only=True`` and ``map_location="cpu"``, with clear errors."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(f"model file not found: {path}")
    try:
        obj = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # torch raises many kinds here
        raise InputError(
            f"{path.name} is not a readable torch state dict ({exc.__class__.__name__})"
        ) from None
    if isinstance(obj, dict) and "state_dict" in obj and isinstance(obj["state_dict"], dict):
        obj = obj["state_dict"]
    if not isinstance(obj, dict):
        raise InputError(f"{path.name} holds a {type(obj).__name__}, not a state dict")
    return obj


def read_state_dict(state: dict | str | Path, name: str | None = None) -> NetworkDefinition:
    """Read consecutive Linear layers from a state dict (or a file holding one)."""
    if not isinstance(state, dict):
        name = name or Path(state).stem
        state = load_state_dict(state)
    layers: dict[int, dict[str, np.ndarray]] = {}
    prefixes = set()
    for key, value in state.items():
        m = _KEY.match(key)
        if m is None:
            raise UnsupportedLayerError(
                key, "the state dict", "only <prefix>.<i>.weight / .bias of Linear layers are read"
            )
        prefixes.add(m["prefix"])
        arr = (
            value.detach().cpu().double().numpy() if hasattr(value, "detach") else np.asarray(value)
        )
        layers.setdefault(int(m["idx"]), {})[m["kind"]] = arr
    if not layers:
        raise InputError("the state dict holds no layers")
    if len(prefixes) > 1:
        raise InputError(f"the state dict mixes several modules: {sorted(prefixes)}")
    ws, bs = [], []
    for idx in sorted(layers):
        entry = layers[idx]
        if "weight" not in entry:
            raise InputError(f"layer {idx} has a bias but no weight")
        w = entry["weight"]
        if w.ndim != 2:
            raise UnsupportedLayerError(
                f"weight of shape {tuple(w.shape)}", f"layer {idx}", "only Linear layers are read"
            )
        ws.append(w)
        bs.append(entry.get("bias", np.zeros(w.shape[0])))
    return mlp(ws, bs, name=name or "state-dict")
