"""An on-disk cache of computed bounds, keyed by everything they depend on.

The key hashes the network's weights and biases, the box, the design constraints, the method and
its options (a time budget or ``t_max`` is part of the key: a longer budget may give tighter
bounds).  Entries are ``.npz`` files in ``$NSMLIB_CACHE`` (default ``~/.cache/nsmlib/bounds``);
delete the folder to clear it.
Writes are atomic and a damaged entry is recomputed.  Set ``NSMLIB_CACHE=off`` to disable caching.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from nsmlib.bounds.base import NetworkBounds, check_box


def cache_dir() -> Path | None:
    env = os.environ.get("NSMLIB_CACHE", "")
    if env.lower() in ("off", "0", "no"):
        return None
    return Path(env) if env else Path.home() / ".cache" / "nsmlib" / "bounds"


def _space_key(space) -> dict:
    if space is None:
        return {}
    out = {}
    for k in ("select", "total"):
        out[k] = getattr(space, k)
    for k in ("lower", "upper", "grid", "A_ub", "b_ub", "A_eq", "b_eq"):
        v = getattr(space, k)
        out[k] = None if v is None else np.asarray(v, float).tolist()
    out["fixed"] = sorted((int(i), float(v)) for i, v in space.fixed.items())
    return out


def bounds_key(network, lower, upper, method: str, options: dict) -> str:
    h = hashlib.sha256()
    for layer in network.layers:
        h.update(np.ascontiguousarray(layer.weight).tobytes())
        h.update(np.ascontiguousarray(layer.bias).tobytes())
    lo, up = check_box(network, lower, upper)
    h.update(lo.tobytes())
    h.update(up.tobytes())
    opts = {k: v for k, v in options.items() if k not in ("space", "progress", "client", "stop")}
    meta = {"method": method, "options": opts, "space": _space_key(options.get("space"))}
    h.update(json.dumps(meta, sort_keys=True, default=str).encode())
    return h.hexdigest()[:32]


def _load(path: Path, method: str) -> NetworkBounds:
    with np.load(path, allow_pickle=False) as data:
        n = int(data["layers"])
        b = NetworkBounds(
            [data[f"lo{i}"] for i in range(n)],
            [data[f"up{i}"] for i in range(n)],
            data["input_lower"],
            data["input_upper"],
            method=method,
            seconds=float(data["seconds"]),
            info=json.loads(str(data["info"])),
        )
    b.info["cached"] = True
    return b


def _store(path: Path, b: NetworkBounds) -> None:
    """Write ``b`` to a temporary file of its own in the same folder, then move it into place
    with :func:`os.replace` (atomic on one file system): a reader sees the old entry, the new
    one or none, never a half-written file, however many processes write the same key."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"lo{i}": v for i, v in enumerate(b.lower)}
    arrays.update({f"up{i}": v for i, v in enumerate(b.upper)})
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".tmp.npz", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(
                fh,
                layers=len(b.lower),
                input_lower=b.input_lower,
                input_upper=b.input_upper,
                seconds=b.seconds,
                info=json.dumps(b.info, default=str),
                **arrays,
            )
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def cached(fn, network, lower, upper, method: str, options: dict) -> NetworkBounds:
    """``fn(network, lower, upper, **options)``, through the cache.

    An entry that cannot be read, for whatever reason (truncated, not a zip file, missing
    arrays, wrong shapes), is deleted and recomputed: a damaged cache heals itself.
    """
    folder = cache_dir()
    if folder is None:
        return fn(network, lower, upper, **options)
    key = bounds_key(network, lower, upper, method, options)
    path = folder / f"{method}-{key}.npz"
    if path.is_file():
        try:
            b = _load(path, method)
            if len(b.lower) == len(network.layers) and all(
                lo.shape == (layer.out_features,)
                for lo, layer in zip(b.lower, network.layers, strict=True)
            ):
                return b
        except Exception:  # any damage means: recompute
            pass
        try:
            path.unlink()
        except OSError:
            pass
    b = fn(network, lower, upper, **options)
    if not b.info.get("complete", True):
        return b  # cut short by a budget: do not store
    try:
        _store(path, b)
    except OSError:
        pass  # a read-only or full disk only costs the cache
    return b
