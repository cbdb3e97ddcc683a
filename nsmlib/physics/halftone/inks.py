r"""The seeded generator of the ink library file ``nsmlib/physics/data/inks.json``.

The library holds 49 synthetic inks and the paper, generated deterministically by
:func:`generate_ink_library` (run ``python -m nsmlib.physics.halftone`` to rewrite
:data:`~nsmlib.physics.halftone.model.INK_LIBRARY_PATH`).  Each transmittance is a smooth sum of
absorption bands in single-pass optical density,

.. math::

    D_i(\lambda) = d_0 + \sum_b d_b\, \beta_b(\lambda), \qquad T_i = 10^{-D_i},

where the bands :math:`\beta_b` are logistic edges (:math:`1/(1 + e^{-(\lambda - \lambda_0)/s})`
with softness :math:`s \ge 10` nm), flat-topped bands (a product of a rising and a falling
edge) or Gaussians.  The first eight are named recipes: the process set cyan, magenta, yellow,
black, then the spot colours orange, green, violet, red.  36 more come from a seeded draw whose
flat-topped absorption band moves around a *spectral circle* (400..700 nm closed by a 150 nm
purple gap, so a band centred in the gap absorbs both ends and gives greens): band centres are
stratified around that circle so the hues spread around the hue circle.  Each is named after
the CIELAB hue of its masstone under D65 (``"teal 2"``).  Five dark or neutral inks close the
list.  The paper is a smooth, slightly bluish white, :math:`R_p \approx 0.84..0.89`.

The colours are computed with :mod:`nsmlib.physics.colorimetry`, imported only when the library
is generated, so reading the library never imports ``colour``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nsmlib.physics.halftone.model import (
    INK_LIBRARY_PATH,
    WAVELENGTHS,
    YULE_NIELSEN_N,
    ink_library,
    read_ink_library,
)

LIBRARY_SEED = 2022
"""Seed of the random part of the ink library."""

_GAP = 150.0
"""Width (nm) of the purple gap that closes 400..700 nm into the spectral circle."""

_HUE_NAMES = (
    (20.0, "crimson"),
    (45.0, "red"),
    (70.0, "orange"),
    (85.0, "amber"),
    (105.0, "yellow"),
    (125.0, "lime"),
    (165.0, "green"),
    (200.0, "teal"),
    (245.0, "cyan"),
    (295.0, "blue"),
    (312.0, "violet"),
    (335.0, "purple"),
    (355.0, "magenta"),
    (360.0, "crimson"),
)
"""Upper CIELAB hue bounds (degrees) of the colour names given to the seeded inks."""


def _rise(lam: np.ndarray, at: float, soft: float) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-(lam - at) / soft))


def _fall(lam: np.ndarray, at: float, soft: float) -> np.ndarray:
    return 1.0 - _rise(lam, at, soft)


def _band(lam: np.ndarray, lo: float, hi: float, soft: float) -> np.ndarray:
    return _rise(lam, lo, soft) * _fall(lam, hi, soft)


def _gauss(lam: np.ndarray, centre: float, width: float) -> np.ndarray:
    return np.exp(-0.5 * ((lam - centre) / width) ** 2)


def _circular_band(lam: np.ndarray, centre: float, half: float, soft: float) -> np.ndarray:
    """A flat-topped band on the spectral circle (400..700 nm plus the purple gap)."""
    period = WAVELENGTHS[-1] - WAVELENGTHS[0] + _GAP
    return sum(_band(lam, centre + s - half, centre + s + half, soft) for s in (-period, 0, period))


def _named_densities(lam: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """Optical densities of the named inks: process, spot, then the neutrals."""
    process = [
        ("cyan", 0.04 + 0.78 * _rise(lam, 585, 16) + 0.10 * _gauss(lam, 400, 22)),
        ("magenta", 0.04 + 0.72 * _band(lam, 492, 584, 12) + 0.14 * _gauss(lam, 440, 30)),
        ("yellow", 0.03 + 0.62 * _fall(lam, 492, 11) + 0.02 * _rise(lam, 600, 30)),
        ("black", 0.86 + 0.05 * _gauss(lam, 430, 40) - 0.03 * _rise(lam, 620, 40)),
    ]
    spot = [
        ("orange", 0.04 + 0.70 * _fall(lam, 562, 12) + 0.05 * _gauss(lam, 540, 30)),
        ("green", 0.04 + 0.62 * _fall(lam, 478, 12) + 0.74 * _rise(lam, 588, 13)),
        ("violet", 0.05 + 0.70 * _band(lam, 505, 640, 14) + 0.06 * _gauss(lam, 420, 20)),
        ("red", 0.04 + 0.80 * _fall(lam, 588, 11)),
    ]
    neutral = [
        ("light gray", 0.16 + 0.02 * _fall(lam, 480, 40)),
        ("warm gray", 0.38 + 0.16 * _fall(lam, 500, 35)),
        ("cool gray", 0.36 + 0.14 * _rise(lam, 580, 35)),
        ("sepia", 0.30 + 0.50 * _fall(lam, 520, 25) + 0.20 * _fall(lam, 610, 25)),
        ("navy", 0.45 + 0.55 * _rise(lam, 505, 18)),
    ]
    return (
        [("process", nm, d) for nm, d in process]
        + [("spot", nm, d) for nm, d in spot]
        + [("neutral", nm, d) for nm, d in neutral]
    )


def _seeded_densities(lam: np.ndarray, count: int, seed: int) -> list[np.ndarray]:
    """``count`` seeded optical densities whose main band is stratified around the circle."""
    rng = np.random.default_rng(seed)
    period = WAVELENGTHS[-1] - WAVELENGTHS[0] + _GAP
    start = WAVELENGTHS[0] - _GAP / 2.0
    out = []
    for j in range(count):
        centre = start + period * (j + rng.uniform(0.2, 0.8)) / count
        soft = rng.uniform(10.0, 18.0)
        while True:  # absorb between a quarter and two thirds of the visible range
            half = rng.uniform(40.0, 175.0)
            band = _circular_band(lam, centre, half, soft)
            if 0.25 <= band.mean() <= 0.65:
                break
        d = rng.uniform(0.02, 0.07) + rng.uniform(0.45, 0.9) * band
        if rng.random() < 0.35:  # a weak secondary absorption
            d = d + rng.uniform(0.05, 0.2) * _gauss(
                lam, rng.uniform(400.0, 700.0), rng.uniform(25.0, 45.0)
            )
        out.append(d)
    return out


def _hue_name(hue: float) -> str:
    for bound, label in _HUE_NAMES:
        if hue < bound:
            return label
    return _HUE_NAMES[-1][1]


def _six(values: np.ndarray) -> list[float]:
    return [float(f"{v:.6g}") for v in np.asarray(values, dtype=np.float64)]


def _paper_reflectance(lam: np.ndarray) -> np.ndarray:
    """Smooth bluish-white paper: a gentle downward slope to the red, an optical-brightener
    bump near 450 nm and a slight absorption edge in the violet."""
    return (
        0.865
        - 0.025 * (lam - 400.0) / 300.0
        + 0.03 * _gauss(lam, 450.0, 22.0)
        - 0.04 * _fall(lam, 412.0, 7.0)
    )


def generate_ink_library(seed: int = LIBRARY_SEED, seeded_count: int = 36) -> dict:
    """The ink library as a JSON-ready dict (deterministic for a given seed).

    Parameters
    ----------
    seed
        Seed of the seeded hues.
    seeded_count
        How many seeded hues (the library has ``13 + seeded_count`` inks).

    Returns
    -------
    dict
        ``{"format", "version", "seed", "yule_nielsen_n", "wavelengths", "paper", "inks"}``;
        each ink has ``name``, ``kind``, ``color``, ``lab`` and ``transmittance`` (6 significant
        digits; colours are computed from the rounded values).
    """
    from nsmlib.physics import colorimetry

    lam = WAVELENGTHS
    paper = np.array(_six(_paper_reflectance(lam)))
    named = _named_densities(lam)
    seeded = [("library", "", d) for d in _seeded_densities(lam, seeded_count, seed)]
    rows = []
    for kind, name, density in named + seeded:
        t = np.array(_six(10.0 ** (-density)))
        lab = colorimetry.spectra_to_lab(paper * t**2)
        rows.append(
            {
                "name": name,
                "kind": kind,
                "color": colorimetry.spectra_to_hex(paper * t**2),
                "lab": [round(float(v), 4) for v in lab],
                "transmittance": [float(v) for v in t],
            }
        )

    def hue(row: dict) -> float:
        return float(np.degrees(np.arctan2(row["lab"][2], row["lab"][1])) % 360.0)

    library = sorted((r for r in rows if r["kind"] == "library"), key=hue)
    counts: dict[str, int] = {}
    for row in library:
        label = _hue_name(hue(row))
        counts[label] = counts.get(label, 0) + 1
        row["name"] = f"{label} {counts[label]}"
    ordered = (
        [r for r in rows if r["kind"] == "process"]
        + [r for r in rows if r["kind"] == "spot"]
        + library
        + [r for r in rows if r["kind"] == "neutral"]
    )
    return {
        "format": "nsmlib ink library",
        "version": 1,
        "generator": "nsmlib.physics.halftone.generate_ink_library",
        "seed": seed,
        "yule_nielsen_n": YULE_NIELSEN_N,
        "wavelengths": [float(v) for v in lam],
        "paper": {
            "name": "paper white",
            "color": colorimetry.spectra_to_hex(paper),
            "reflectance": [float(v) for v in paper],
        },
        "inks": ordered,
    }


def ink_library_text(library: dict | None = None) -> str:
    """The text of ``inks.json`` for ``library`` (default: freshly generated), one ink a line."""
    lib = generate_ink_library() if library is None else library
    head = {k: v for k, v in lib.items() if k != "inks"}
    lines = ["{"]
    for key, value in head.items():
        lines.append(f"  {json.dumps(key)}: {json.dumps(value)},")
    lines.append('  "inks": [')
    lines.append(",\n".join("    " + json.dumps(ink) for ink in lib["inks"]))
    lines.append("  ]")
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_ink_library(path: str | Path | None = None) -> Path:
    """Regenerate the library and write it to ``path``.

    The default is :data:`~nsmlib.physics.halftone.model.INK_LIBRARY_PATH`; the library cache is
    cleared, so :func:`~nsmlib.physics.halftone.model.ink_library` reads the new file.
    """
    target = Path(path) if path is not None else INK_LIBRARY_PATH
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(ink_library_text())
    read_ink_library.cache_clear()
    return target


def main() -> None:
    """``python -m nsmlib.physics.halftone``: regenerate and write the library, say where."""
    written = write_ink_library()
    print(f"wrote {len(ink_library())} inks to {written}")
