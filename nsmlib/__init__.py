"""nsmlib: mixed-integer neural inverse design of piecewise-linear (ReLU) surrogates.

The flow: a reader (:mod:`nsmlib.io`) makes a :class:`NetworkDefinition`; bounds
(:mod:`nsmlib.bounds`) mark stable and unstable ReLUs; the formulation
(:mod:`nsmlib.formulation`) writes the exact big-M MILP; HiGHS (:mod:`nsmlib.solvers`) solves
it from a gradient start; the answer comes back as an :class:`InversionResult`, re-simulated.
"""

from __future__ import annotations

from typing import Any

from nsmlib.bounds import BOUND_METHODS, NetworkBounds, compute_bounds
from nsmlib.errors import DimensionError, InputError, NsmlibError, UnsupportedLayerError
from nsmlib.network import AffineLayer, NetworkDefinition, mlp, random_mlp
from nsmlib.problem import InverseProblem, invert
from nsmlib.result import InversionResult, TracePoint
from nsmlib.shipped import read_network

__version__ = "0.1.0"

__all__ = [
    "AffineLayer",
    "BOUND_METHODS",
    "DimensionError",
    "InputError",
    "InverseProblem",
    "InversionResult",
    "NetworkBounds",
    "NetworkDefinition",
    "NsmlibError",
    "TracePoint",
    "UnsupportedLayerError",
    "compute_bounds",
    "invert",
    "invert_many",
    "mlp",
    "random_mlp",
    "read_network",
]

_LAZY = {"invert_many": "nsmlib.scaleout.batch"}
"""Public names whose modules load on first use (PEP 562)."""


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'nsmlib' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
