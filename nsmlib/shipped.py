"""The shipped surrogates' catalogue, and the reader that also takes their names.

The files live in ``nsmlib/surrogates/data/`` (see :mod:`nsmlib.surrogates`, which re-exports
:func:`names`, :func:`load`, :class:`Surrogate` and :func:`catalogue` from here).  This module sits
just above the readers (:mod:`nsmlib.io`): the readers read files and objects, and the entry
points (:func:`read_network` here, :class:`nsmlib.InverseProblem`, the command line, the apps)
resolve a shipped name before they read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from nsmlib.errors import InputError
from nsmlib.io import FILE_READERS
from nsmlib.io import read_network as read_file_or_object
from nsmlib.io.limits import ReadLimits
from nsmlib.network import NetworkDefinition

DATA = Path(__file__).resolve().parent / "surrogates" / "data"


@dataclass(frozen=True)
class Surrogate:
    """A shipped network with what it means."""

    name: str
    network: NetworkDefinition
    metadata: dict

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.metadata["input_lower"], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.metadata["input_upper"], dtype=float)

    @property
    def input_names(self) -> list[str]:
        return list(self.metadata["input_names"])

    @property
    def output_axis(self) -> np.ndarray:
        return np.asarray(self.metadata["output_axis"], dtype=float)

    def design_constraints(self) -> dict:
        """The domain's design constraints as keywords of :class:`nsmlib.InverseProblem`:
        ``total`` for a fixed sum (contoning: 30 layers), ``grid`` for integer or gridded inputs
        (contoning's layer counts, the nanosphere's 10 nm shells)."""
        c = self.metadata.get("constraints", {}) or {}
        out: dict = {}
        span = self.upper - self.lower
        if "sum" in c:
            out["total"] = float(c["sum"])
        if "grid_step" in c:
            out["grid"] = np.round(span / float(c["grid_step"])).astype(int)
        elif c.get("integer"):
            out["grid"] = np.round(span).astype(int)
        return out

    @property
    def onnx_path(self) -> Path:
        return DATA / f"{self.name}.onnx"

    @property
    def simulator(self):
        """The :class:`nsmlib.physics.Simulator` the surrogate was trained on."""
        from nsmlib.physics import get

        return get(self.metadata["simulator"])

    def simulate(self, x: np.ndarray) -> np.ndarray:
        """The process the surrogate was trained on, at designs ``x``."""
        return self.simulator.simulate(np.atleast_2d(np.asarray(x, dtype=np.float64)))


def names() -> list[str]:
    """Names of every shipped surrogate, sorted."""
    return sorted(p.stem for p in DATA.glob("*.json"))


@cache
def load(name: str) -> Surrogate:
    """Load a shipped surrogate by name."""
    meta_path = DATA / f"{name}.json"
    if not meta_path.is_file():
        raise InputError(f"no shipped surrogate {name!r}; choose one of {names()}")
    meta = json.loads(meta_path.read_text())
    onnx_path = DATA / f"{name}.onnx"
    if onnx_path.is_file():  # the same weights as any .pt, read without importing torch
        from nsmlib.io.onnx_graph import read_onnx

        net = read_onnx(onnx_path, name=name)
    else:
        from nsmlib.io.state_dict import read_state_dict

        net = read_state_dict(DATA / f"{name}.pt", name=name)
    return Surrogate(name, net, meta)


def catalogue() -> list[dict]:
    """One row per surrogate: name, domain, sizes, hidden widths, ONNX path, validation error."""
    rows = []
    for n in names():
        s = load(n)
        rows.append(
            {
                "name": n,
                "domain": s.metadata.get("domain", ""),
                "inputs": s.network.input_size,
                "outputs": s.network.output_size,
                "hidden": s.network.hidden_sizes,
                "onnx": str(s.onnx_path),
                "val_rmse": s.metadata.get("val_rmse"),
                "output_std": s.metadata.get("output_std"),
                "variant": s.metadata.get("variant", "plain"),
                "description": s.metadata.get("description", ""),
            }
        )
    return rows


def read_network(
    source, name: str | None = None, limits: ReadLimits | None = None
) -> NetworkDefinition:
    """Read a network from a shipped surrogate's name (``"spectral-4ink"``, as
    ``nsmlib invert NAME`` takes it) or from anything :func:`nsmlib.io.read_network` reads: a path
    (``.onnx``, ``.pt``, ``.pth``, ``.ckpt``), a torch module, a state dict, an
    ``onnx.ModelProto`` or a :class:`~nsmlib.network.NetworkDefinition` (returned as is).

    A string with no suffix that names no file is a shipped name; one that names no shipped
    surrogate either raises :class:`~nsmlib.errors.InputError` listing both kinds.
    """
    if isinstance(source, str) and not Path(source).suffix and not Path(source).is_file():
        if source in names():
            return load(source).network
        raise InputError(
            f"{source!r} is neither a model file ({', '.join(sorted(FILE_READERS))}) nor a "
            f"shipped surrogate ({', '.join(names())})"
        )
    return read_file_or_object(source, name=name, limits=limits)
