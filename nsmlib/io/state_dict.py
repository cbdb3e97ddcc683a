"""Read a state dict of consecutive ``Linear`` layers (a ``.pt`` / ``.ckpt`` file or a dict).

Keys look like ``<prefix>.<i>.weight`` and ``<prefix>.<i>.bias``; layers are ordered by ``i`` and
read as a multilayer perceptron with ReLU after every layer but the last (the format of the
paper's published checkpoints).

Every value must be a dense tensor of real numbers (complex, sparse, quantized and meta tensors,
and anything that is not a tensor, are refused by key), finite and within
:data:`nsmlib.io.limits.MAX_ABS_WEIGHT`; each bias must match its weight's rows and each weight
the previous layer's outputs; sizes are checked against :mod:`nsmlib.io.limits` before the
float64 copies are made.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import nsmlib.io.limits as _limits
from nsmlib.errors import DimensionError, InputError, UnsupportedLayerError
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


def _array(key: str, value) -> np.ndarray:
    """One entry as a float64 array, refused by key unless it is a dense real tensor (or
    array) of finite values within the caps."""
    what = f"state-dict entry {key!r}"
    if hasattr(value, "detach") and hasattr(value, "layout"):  # a torch tensor
        import torch

        if value.layout != torch.strided:
            raise InputError(f"{what} is a sparse tensor ({value.layout}); store it dense")
        if value.is_complex():
            raise InputError(f"{what} holds complex values; a network's weights are real")
        if getattr(value, "is_quantized", False) or getattr(value, "is_meta", False):
            kind = "quantized" if value.is_quantized else "meta (it holds no data)"
            raise InputError(f"{what} is a {kind} tensor")
        _limits.check_entries(value.numel(), what)
        try:
            arr = value.detach().cpu().double().numpy()
        except Exception as exc:  # a tensor kind torch cannot hand to numpy
            raise InputError(f"{what} cannot be read ({type(exc).__name__})") from None
    else:
        arr = None
        if isinstance(value, (np.ndarray, list, tuple, int, float)):
            try:
                arr = np.asarray(value)
            except (ValueError, TypeError):  # ragged or mixed lists
                arr = None
        if arr is None or arr.dtype.kind not in "biuf":
            raise InputError(f"{what} is a {type(value).__name__}, not a tensor of numbers")
        _limits.check_entries(arr.size, what)
    return _limits.check_values(arr, what)


def read_state_dict(
    state: dict | str | Path,
    name: str | None = None,
    limits: _limits.ReadLimits | None = None,
) -> NetworkDefinition:
    """Read consecutive Linear layers from a state dict (or a file holding one); ``limits``
    replaces the caps of :mod:`nsmlib.io.limits` for this read."""
    with _limits.using(limits):
        return _read_state_dict(state, name)


def _read_state_dict(state: dict | str | Path, name: str | None) -> NetworkDefinition:
    if not isinstance(state, dict):
        name = name or Path(state).stem
        state = load_state_dict(state)
    layers: dict[int, dict[str, np.ndarray]] = {}
    keys: dict[tuple[int, str], str] = {}
    prefixes = set()
    for key, value in state.items():
        m = _KEY.match(str(key))
        if m is None:
            raise UnsupportedLayerError(
                str(key),
                "the state dict",
                "only <prefix>.<i>.weight / .bias of Linear layers are read",
            )
        prefixes.add(m["prefix"])
        arr = _array(str(key), value)
        layers.setdefault(int(m["idx"]), {})[m["kind"]] = arr
        keys[int(m["idx"]), m["kind"]] = str(key)
    if not layers:
        raise InputError("the state dict holds no layers")
    if len(prefixes) > 1:
        raise InputError(f"the state dict mixes several modules: {sorted(prefixes)}")
    ws, bs = [], []
    total = 0
    for idx in sorted(layers):
        entry = layers[idx]
        if "weight" not in entry:
            raise InputError(f"layer {idx} has a bias but no weight")
        w = entry["weight"]
        if w.ndim != 2:
            raise UnsupportedLayerError(
                f"weight of shape {tuple(w.shape)}", f"layer {idx}", "only Linear layers are read"
            )
        wkey = keys[idx, "weight"]
        if ws and w.shape[1] != ws[-1].shape[0]:
            raise DimensionError(
                f"state-dict entry {wkey!r} takes {w.shape[1]} inputs but the layer before it "
                f"gives {ws[-1].shape[0]}"
            )
        b = entry.get("bias", np.zeros(w.shape[0]))
        if b.size != w.shape[0]:
            raise DimensionError(
                f"state-dict entry {keys[idx, 'bias']!r} has {b.size} values for the "
                f"{w.shape[0]} rows of {wkey!r}"
            )
        _limits.check_matrix(*w.shape, f"state-dict entry {wkey!r}")
        total += w.size + b.size
        _limits.check_total(total, f"state-dict entry {wkey!r}")
        ws.append(w)
        bs.append(b)
    return mlp(ws, bs, name=name or "state-dict")
