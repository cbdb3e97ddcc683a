r"""Reflectance of a contone stack: 30 printed layers drawn from 11 inks on a white base.

Ansari, Seidel and Babaei (ACM TOG 2022) invert a network for *contoning*: a colour is printed
as a stack of :math:`N = 30` thin, transparent ink layers, and the design is how many layers of
each of the 11 inks the stack holds, :math:`k \in \mathbb{Z}_{\ge 0}^{11}` with
:math:`\sum_i k_i = 30`.  This module is a synthetic stand-in for that printer: smooth, plausible
ink absorbances (made by a seeded function, stored in ``data/contoning_inks.json``) and a layered
optical model.

Model
-----
Each layer of ink :math:`i` absorbs without scattering and has the decadic absorbance
:math:`A_i(\lambda)` (per layer), so by Beer-Lambert one pass through the stack transmits

.. math::

    \tau(\lambda) = \prod_i T_i(\lambda)^{k_i} = 10^{-\sum_i k_i A_i(\lambda)} .

The layers are index-matched (no reflections between them); light crosses the stack, is
reflected diffusely by the base with intrinsic reflectance :math:`R_g(\lambda)`, and crosses it
again (double pass, :math:`\tau^2`).  The air/ink surface is handled with Saunderson's
correction (J. L. Saunderson, *J. Opt. Soc. Am.* 32, 727 (1942)): a fraction :math:`r_s` of the
incident light is reflected specularly at entry, a fraction :math:`r_i` of the diffuse light
inside is reflected back down at the surface, and the multiple reflections between surface and
base sum to a geometric series.  For a 45°/0° measurement, which excludes the specular
reflection (the print-industry geometry, ISO 13655),

.. math::

    R(\lambda) = \frac{(1 - r_s)(1 - r_i)\, R_g(\lambda)\, \tau(\lambda)^2}
                      {1 - r_i\, R_g(\lambda)\, \tau(\lambda)^2},
    \qquad r_s = 0.04,\ r_i = 0.6,

the values for a binder of refractive index about 1.5 (Fresnel at normal incidence and the
internal diffuse reflectance).

Why the order of the layers does not matter: with no scattering and no interfaces inside the
stack, light meets every layer on each pass and its attenuation is the product of the layers'
transmittances, which commutes; so :math:`R` depends on the counts :math:`k_i` only, through
:math:`\sum_i k_i A_i`.  (A Kubelka-Munk stack of scattering layers would depend on the order,
which is why this model keeps the inks purely absorbing; an opaque white ink would need
scattering and is left out, the ``clear`` ink is the near-transparent one.)

Properties used by the tests: :math:`R \in (0, 1)` since :math:`\tau > 0` and the constants are
below one; :math:`R` increases with :math:`R_g \tau^2`, so adding a layer of any ink with
:math:`A_i \ge 0` never increases it; 30 clear layers give the white of the base times the
clear ink's slight attenuation.

The output is :math:`R` at 31 wavelengths, 400-700 nm in 10 nm steps.  :func:`simulate` accepts
real-valued counts (the surrogate's continuous relaxation, any nonnegative reals); the strict
entry point is :func:`stack_spectrum`, which admits only integer counts that sum to 30 (see
:func:`check_counts`).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import Simulator, nonnegative_designs

WAVELENGTHS = np.arange(400.0, 701.0, 10.0)
"""The output axis: 31 wavelengths in nm, 400-700 nm in 10 nm steps."""

N_LAYERS = 30
"""Layers in a stack."""

R_S = 0.04
"""External specular reflectance of the air/ink surface (Saunderson's :math:`r_s`)."""
R_I = 0.6
"""Internal diffuse reflectance of the ink/air surface (Saunderson's :math:`r_i`)."""

INK_SEED = 2022
"""Seed of :func:`generate_inks`, the one that made the stored library."""

DATA_PATH = Path(__file__).resolve().parent / "data" / "contoning_inks.json"

# name, floor absorbance per layer, bands (peak absorbance per layer, centre nm, 1-sigma width nm)
_INK_RECIPES: list[tuple[str, float, list[tuple[float, float, float]]]] = [
    ("cyan", 0.002, [(0.055, 630.0, 55.0), (0.008, 430.0, 30.0)]),
    ("magenta", 0.002, [(0.055, 540.0, 38.0), (0.010, 420.0, 25.0)]),
    ("yellow", 0.001, [(0.065, 430.0, 35.0)]),
    ("black", 0.060, [(0.005, 420.0, 60.0)]),
    ("clear", 0.0003, [(0.001, 400.0, 25.0)]),
    ("orange", 0.002, [(0.060, 470.0, 45.0), (0.015, 530.0, 25.0)]),
    ("red", 0.002, [(0.050, 460.0, 45.0), (0.045, 545.0, 30.0)]),
    ("green", 0.002, [(0.045, 440.0, 40.0), (0.050, 650.0, 50.0)]),
    ("blue", 0.002, [(0.050, 600.0, 55.0), (0.025, 520.0, 30.0)]),
    ("violet", 0.002, [(0.055, 565.0, 45.0), (0.015, 650.0, 40.0)]),
    ("grey", 0.012, [(0.002, 420.0, 60.0)]),
]

INK_NAMES: list[str] = [name for name, _, _ in _INK_RECIPES]
"""The 11 inks, in design order."""


def generate_inks(seed: int = INK_SEED) -> dict:
    """The synthetic ink library: smooth per-layer absorbance spectra and the base's reflectance.

    Each ink's absorbance is a floor plus Gaussian bands,
    :math:`A(\\lambda) = a_0 + \\sum_b a_b \\exp(-\\tfrac12 (\\lambda - c_b)^2 / w_b^2)`, from the
    recipes above with seeded jitter (centres within ±8 nm, widths and heights within ±10 %).
    The base is a paper-like white, :math:`R_g = 0.90 - 0.12\\, e^{-(\\lambda - 400)/35}`.
    Only uniform draws are used, so the result is stable across NumPy versions.

    Parameters
    ----------
    seed
        Seed of the jitter.

    Returns
    -------
    dict
        ``names`` (11), ``wavelengths`` (31, nm), ``absorbance`` (11 x 31, decadic, per layer),
        ``base_reflectance`` (31), ``r_s``, ``r_i``, ``layers`` and ``seed``.
    """
    rng = np.random.default_rng(seed)
    wl = WAVELENGTHS
    absorbance = []
    for _, floor, bands in _INK_RECIPES:
        a = np.full(len(wl), floor * (0.9 + 0.2 * rng.random()))
        for height, centre, width in bands:
            c = centre + 16.0 * (rng.random() - 0.5)
            w = width * (0.9 + 0.2 * rng.random())
            h = height * (0.9 + 0.2 * rng.random())
            a += h * np.exp(-0.5 * ((wl - c) / w) ** 2)
        absorbance.append(np.round(a, 10))
    base = np.round(0.90 - 0.12 * np.exp(-(wl - 400.0) / 35.0), 10)
    return {
        "names": list(INK_NAMES),
        "wavelengths": wl.tolist(),
        "absorbance": [a.tolist() for a in absorbance],
        "base_reflectance": base.tolist(),
        "r_s": R_S,
        "r_i": R_I,
        "layers": N_LAYERS,
        "seed": seed,
    }


def write_inks(path: Path = DATA_PATH, seed: int = INK_SEED) -> Path:
    """Regenerate the stored library (``python -m nsmlib.physics.contoning``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(generate_inks(seed), indent=1) + "\n")
    return path


@cache
def _library() -> dict:
    if DATA_PATH.exists():
        lib = json.loads(DATA_PATH.read_text())
    else:  # an install without package data: the same library, made again
        lib = generate_inks(INK_SEED)
    return {
        "names": list(lib["names"]),
        "wavelengths": np.asarray(lib["wavelengths"], dtype=float),
        "absorbance": np.asarray(lib["absorbance"], dtype=float),
        "base_reflectance": np.asarray(lib["base_reflectance"], dtype=float),
        "r_s": float(lib["r_s"]),
        "r_i": float(lib["r_i"]),
        "layers": int(lib["layers"]),
        "seed": int(lib["seed"]),
    }


def ink_library() -> dict:
    """The ink library in use (a copy): see :func:`generate_inks` for the keys."""
    lib = _library()
    return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in lib.items()}


def reflectance(total_absorbance: np.ndarray) -> np.ndarray:
    """Saunderson-corrected double-pass reflectance for a stack's one-way absorbance.

    Parameters
    ----------
    total_absorbance
        ``(..., 31)`` :math:`\\sum_i k_i A_i(\\lambda)`, decadic, nonnegative.

    Returns
    -------
    numpy.ndarray
        ``(..., 31)`` reflectance :math:`R(\\lambda)` for the 45°/0° geometry.
    """
    lib = _library()
    u = lib["base_reflectance"] * 10.0 ** (-2.0 * np.asarray(total_absorbance, dtype=float))
    return (1.0 - lib["r_s"]) * (1.0 - lib["r_i"]) * u / (1.0 - lib["r_i"] * u)


def simulate(x: np.ndarray) -> np.ndarray:
    """Reflectance spectra of stacks with real-valued layer counts (the relaxed simulator).

    Parameters
    ----------
    x
        ``(m, 11)`` (or ``(11,)``) nonnegative layer counts in :data:`INK_NAMES` order; they need
        be neither integers nor sum to 30 (use :func:`stack_spectrum` for a printable stack).

    Returns
    -------
    numpy.ndarray
        ``(m, 31)`` float64 reflectance at :data:`WAVELENGTHS`.
    """
    x = nonnegative_designs(x, len(INK_NAMES), "layer counts")
    return reflectance(x @ _library()["absorbance"])


def check_counts(counts: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Check that ``counts`` is a printable stack and return it as integers.

    Parameters
    ----------
    counts
        11 layer counts in :data:`INK_NAMES` order.
    tol
        Tolerance on integrality (a float within ``tol`` of an integer counts as one).

    Returns
    -------
    numpy.ndarray
        ``(11,)`` int64 counts.

    Raises
    ------
    nsmlib.errors.InputError
        If a count is not finite, negative or not an integer, or they do not sum to 30 (also a
        :class:`ValueError`).
    nsmlib.errors.DimensionError
        If there are not 11 counts.
    """
    k = np.asarray(counts, dtype=float)
    n = len(INK_NAMES)
    if k.shape != (n,):
        raise DimensionError(f"a contoning stack has {n} layer counts, one per ink; got {k.shape}")
    if not np.all(np.isfinite(k)):
        raise InputError(f"layer counts must be finite; got {k.tolist()}")
    bad = [INK_NAMES[i] for i in np.flatnonzero(k < -tol)]
    if bad:
        raise InputError(f"layer counts must be nonnegative; negative for {', '.join(bad)}")
    bad = [INK_NAMES[i] for i in np.flatnonzero(np.abs(k - np.round(k)) > tol)]
    if bad:
        raise InputError(f"layer counts must be integers; not for {', '.join(bad)}")
    ki = np.round(k).astype(np.int64)
    total = int(ki.sum())
    if total != N_LAYERS:
        raise InputError(
            f"a contoning stack accepts only counts that sum to {N_LAYERS}; these sum to {total}"
        )
    return ki


def stack_spectrum(counts: np.ndarray) -> np.ndarray:
    """Reflectance of one printable stack (the strict entry point).

    Parameters
    ----------
    counts
        11 nonnegative integer layer counts summing to 30, in :data:`INK_NAMES` order.

    Returns
    -------
    numpy.ndarray
        ``(31,)`` reflectance at :data:`WAVELENGTHS`.

    Raises
    ------
    nsmlib.errors.InputError
        As :func:`check_counts`.
    """
    k = check_counts(counts)
    return simulate(k[None, :].astype(float))[0]


def sample_counts(m: int, rng: np.random.Generator) -> np.ndarray:
    """``m`` random printable stacks: multinomial counts with Dirichlet weights.

    Each stack draws a concentration :math:`\\alpha` log-uniform in [0.05, 5], weights
    :math:`w \\sim \\mathrm{Dirichlet}(\\alpha \\mathbf 1)` and counts
    :math:`k \\sim \\mathrm{Multinomial}(30, w)`; small :math:`\\alpha` gives sparse stacks of one
    or two inks, large :math:`\\alpha` even mixtures.

    Parameters
    ----------
    m
        How many stacks.
    rng
        The random generator.

    Returns
    -------
    numpy.ndarray
        ``(m, 11)`` float64 integer counts, each row summing to 30.
    """
    n = len(INK_NAMES)
    alpha = np.exp(rng.uniform(np.log(0.05), np.log(5.0), size=m))
    out = np.empty((m, n))
    for j in range(m):
        w = rng.dirichlet(np.full(n, alpha[j]))
        w = np.nan_to_num(w, nan=0.0)
        if not w.sum() > 0.0:  # tiny alpha can underflow every weight
            w = np.eye(n)[rng.integers(n)]
        out[j] = rng.multinomial(N_LAYERS, w / w.sum())
    return out


def simulator() -> Simulator:
    """The registry's ``contoning-11ink``: 11 layer counts summing to 30 -> 31-point reflectance."""
    n = len(INK_NAMES)
    lib = ink_library()
    return Simulator(
        name="contoning-11ink",
        simulate=simulate,
        input_names=[f"{name} layers" for name in INK_NAMES],
        input_units=["layers"] * n,
        lower=np.zeros(n),
        upper=np.full(n, float(N_LAYERS)),
        output_axis=WAVELENGTHS.copy(),
        output_axis_name="wavelength (nm)",
        output_name="reflectance",
        description=(
            "Reflectance of a stack of 30 transparent printed layers from 11 synthetic inks on a "
            "white base (the contoning experiment of Ansari et al., ACM TOG 2022): Beer-Lambert "
            "attenuation with a double pass and Saunderson's surface correction (45/0 geometry), "
            "so it depends on the layer counts only, not their order; 31 wavelengths 400-700 nm."
        ),
        constraints={"sum": N_LAYERS, "integer": True},
        extras={
            "sampler": sample_counts,
            "inks": list(INK_NAMES),
            "absorbance": lib["absorbance"],
            "base_reflectance": lib["base_reflectance"],
            "r_s": lib["r_s"],
            "r_i": lib["r_i"],
            "layers": N_LAYERS,
            "check_counts": check_counts,
            "stack_spectrum": stack_spectrum,
        },
    )


if __name__ == "__main__":
    print(write_inks())
