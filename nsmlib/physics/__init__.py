"""Forward simulators of the paper's physical processes, in a registry.

Each simulator is a :class:`Simulator`: a vectorised ``simulate(x) -> y`` for designs ``x`` of
shape ``(m, n)`` with everything a surrogate, a notebook or an app needs to know about its inputs
and outputs.  :data:`SIMULATORS` maps a name to ``"module:factory"``; modules load on first use, so
``import nsmlib`` never imports ``scattnlay`` or ``colour``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from nsmlib.errors import DimensionError, InputError


@dataclass(frozen=True)
class Simulator:
    """A forward process ``x -> y`` with its design space and output axis.

    Attributes
    ----------
    name
        Registry name.
    simulate
        ``(m, n) -> (m, K)`` float64, vectorised over designs.
    input_names, input_units
        One per design input.
    lower, upper
        The design box.
    output_axis, output_axis_name, output_name
        The K sample points of the output (e.g. wavelengths in nm) and labels.
    description
        One paragraph: the physics and its source.
    constraints
        Extra structure of the design space, e.g. ``{"sum": 30}`` or ``{"grid_step": ...}``.
    extras
        Domain objects (ink library, materials, ...) for notebooks and apps.
    """

    name: str
    simulate: Callable[[np.ndarray], np.ndarray]
    input_names: list[str]
    input_units: list[str]
    lower: np.ndarray
    upper: np.ndarray
    output_axis: np.ndarray
    output_axis_name: str
    output_name: str
    description: str = ""
    constraints: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def input_size(self) -> int:
        return len(self.input_names)

    @property
    def output_size(self) -> int:
        return int(len(self.output_axis))

    def sample(self, m: int, seed: int = 0) -> np.ndarray:
        """``m`` seeded designs, uniform in the box (simulators with structure override this
        through ``extras["sampler"]``: a function ``(m, rng) -> x``)."""
        rng = np.random.default_rng(seed)
        sampler = self.extras.get("sampler")
        if sampler is not None:
            return sampler(m, rng)
        return self.lower + (self.upper - self.lower) * rng.random((m, self.input_size))


def nonnegative_designs(x: np.ndarray, n: int, what: str) -> np.ndarray:
    """``x`` as an ``(m, n)`` float64 array of finite, nonnegative design values.

    Parameters
    ----------
    x
        ``(m, n)`` designs, or one design ``(n,)`` (returned as ``(1, n)``).
    n
        Inputs per design.
    what
        What the values are, for the messages (e.g. ``"layer counts"``).

    Raises
    ------
    nsmlib.errors.DimensionError
        When ``x`` is not ``(m, n)`` or ``(n,)``.
    nsmlib.errors.InputError
        When a value is NaN, infinite or negative.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != n:
        raise DimensionError(f"designs must have shape (m, {n}); got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{what} hold NaN or infinite values")
    if np.any(x < 0.0):
        raise InputError(f"{what} must be nonnegative")
    return x


SIMULATORS: dict[str, str] = {
    "peaks-2": "nsmlib.physics.peaks:peaks_2",
    "peaks-4": "nsmlib.physics.peaks:peaks_4",
    "halftone-cmyk": "nsmlib.physics.halftone:cmyk_simulator",
    "halftone-8ink": "nsmlib.physics.halftone:eight_ink_simulator",
    "halftone-44ink": "nsmlib.physics.halftone:library_simulator",
    "nanosphere-4shell": "nsmlib.physics.nanosphere:simulator",
    "metasurface-4cyl": "nsmlib.physics.metasurface:simulator",
    "contoning-11ink": "nsmlib.physics.contoning:simulator",
}


def names() -> list[str]:
    return sorted(SIMULATORS)


@cache
def get(name: str) -> Simulator:
    """The simulator registered under ``name``."""
    spec = SIMULATORS.get(name)
    if spec is None:
        raise InputError(f"no simulator {name!r}; choose one of {names()}")
    module, factory = spec.split(":")
    return getattr(importlib.import_module(module), factory)()
