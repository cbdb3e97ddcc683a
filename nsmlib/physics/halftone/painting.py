"""Synthetic spectral paintings: seeded images painted with exactly two library inks.

:func:`synthetic_painting` draws two chromatic inks of a halftone simulator whose hues differ by
at least 60 degrees, gives each a smooth painterly coverage map (a tilted gradient plus elliptic
Gaussian blobs) and prints every pixel with the simulator, every other ink at zero; the
:class:`Painting` keeps the image with its ground truth (the two inks and their coverages).
:func:`sample_targets` draws distinct pixels of it as targets for material selection.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import Simulator
from nsmlib.physics.halftone.model import library_simulator as _whole_library


class Painting(NamedTuple):
    """A spectral image painted with two known inks.

    Attributes
    ----------
    image
        ``(h, w, 31)`` reflectances.
    inks
        The two ink indices into the simulator's inputs.
    coverages
        ``(h, w, 2)`` per-pixel coverages of ``inks[0]`` and ``inks[1]``.
    ink_names
        Their names.
    """

    image: np.ndarray
    inks: tuple[int, int]
    coverages: np.ndarray
    ink_names: tuple[str, str]


def _coverage_field(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A smooth painterly field in [0, 1]: a tilted gradient plus elliptic Gaussian blobs."""
    y, x = np.meshgrid(np.linspace(0, 1, h), np.linspace(0, w / h, w), indexing="ij")
    angle = rng.uniform(0, 2 * np.pi)
    field = 0.6 * (np.cos(angle) * x + np.sin(angle) * y)
    for _ in range(int(rng.integers(4, 8))):
        cy, cx = rng.uniform(0, 1), rng.uniform(0, w / h)
        theta = rng.uniform(0, np.pi)
        ru, rv = rng.uniform(0.08, 0.35), rng.uniform(0.05, 0.2)
        u = np.cos(theta) * (x - cx) + np.sin(theta) * (y - cy)
        v = -np.sin(theta) * (x - cx) + np.cos(theta) * (y - cy)
        field += rng.uniform(-0.6, 1.0) * np.exp(-0.5 * ((u / ru) ** 2 + (v / rv) ** 2))
    field = (field - field.min()) / (field.max() - field.min())
    field = field * field * (3.0 - 2.0 * field)  # smoothstep: flat areas, soft edges
    return rng.uniform(0.85, 1.0) * field


def synthetic_painting(
    library_simulator: Simulator | None = None,
    shape: tuple[int, int] = (48, 64),
    seed: int = 0,
) -> Painting:
    """A seeded spectral "painting" made with exactly two inks of the library simulator.

    Two chromatic inks (not black, not neutrals) whose hues differ by at least 60 degrees are
    drawn; each gets a smooth coverage map (a gradient plus blobs); every pixel is the
    simulator's spectrum at those two coverages with every other ink at zero.

    Parameters
    ----------
    library_simulator
        A halftone simulator (default
        :func:`~nsmlib.physics.halftone.model.library_simulator`).
    shape
        ``(h, w)`` in pixels.
    seed
        Seed of the ink choice and the coverage maps.

    Returns
    -------
    Painting
        The image, the two ink indices, their coverages and names (the ground truth).
    """
    sim = library_simulator if library_simulator is not None else _whole_library()
    h, w = (int(s) for s in shape)
    if h < 1 or w < 1:
        raise InputError(f"painting shape must be positive, got {shape}")
    records = sim.extras["inks"]
    candidates = [i for i, ink in enumerate(records) if ink.kind in ("process", "spot", "library")]
    candidates = [i for i in candidates if records[i].name != "black"]
    if len(candidates) < 2:
        raise InputError("the simulator needs at least two chromatic inks to paint with")
    rng = np.random.default_rng(seed)
    for _ in range(1000):
        i, j = (int(v) for v in rng.choice(candidates, size=2, replace=False))
        gap = abs(records[i].hue - records[j].hue) % 360.0
        if min(gap, 360.0 - gap) >= 60.0:
            break
    cov = np.stack([_coverage_field(rng, h, w), _coverage_field(rng, h, w)], axis=-1)
    x = np.zeros((h * w, sim.input_size))
    x[:, i] = cov[..., 0].ravel()
    x[:, j] = cov[..., 1].ravel()
    image = np.asarray(sim.simulate(x)).reshape(h, w, sim.output_size)
    return Painting(image, (i, j), cov, (records[i].name, records[j].name))


def sample_targets(
    painting: Painting | np.ndarray, k: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """``k`` distinct pixels of a painting, drawn with a seed.

    Parameters
    ----------
    painting
        A :class:`Painting` or an ``(h, w, L)`` image.
    k
        Number of pixels (at most ``h * w``).
    seed
        Seed.

    Returns
    -------
    spectra : numpy.ndarray
        ``(k, L)``.
    positions : numpy.ndarray
        ``(k, 2)`` integer ``(row, column)`` of each pixel.
    """
    image = painting.image if isinstance(painting, Painting) else np.asarray(painting)
    if image.ndim != 3:
        raise DimensionError(f"a painting image has shape (h, w, L), got {image.shape}")
    h, w, _ = image.shape
    if not 0 <= k <= h * w:
        raise InputError(f"cannot sample {k} distinct pixels from a {h} x {w} image")
    flat = np.random.default_rng(seed).choice(h * w, size=k, replace=False)
    positions = np.stack(np.unravel_index(flat, (h, w)), axis=1).astype(np.int64)
    return image[positions[:, 0], positions[:, 1]].copy(), positions
