"""Synthetic paintings (:mod:`nsmlib.physics.halftone.painting`): two known inks, smooth coverage
maps, seeded targets."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.errors import InputError
from nsmlib.physics import halftone as ht


def test_synthetic_painting(library) -> None:
    p = ht.synthetic_painting(library, shape=(48, 64), seed=0)
    assert p.image.shape == (48, 64, 31) and p.coverages.shape == (48, 64, 2)
    i, j = p.inks
    assert i != j and p.ink_names == (library.input_names[i], library.input_names[j])
    assert p.coverages.min() >= 0 and p.coverages.max() <= 1
    assert np.ptp(p.coverages[..., 0]) > 0.5 and np.ptp(p.coverages[..., 1]) > 0.5
    # smooth: neighbouring pixels differ little
    assert np.abs(np.diff(p.coverages, axis=0)).max() < 0.3
    assert np.abs(np.diff(p.coverages, axis=1)).max() < 0.3
    # exactly these two inks: each pixel is the simulator at the stored coverages
    x = np.zeros((48 * 64, library.input_size))
    x[:, i] = p.coverages[..., 0].ravel()
    x[:, j] = p.coverages[..., 1].ravel()
    np.testing.assert_allclose(p.image.reshape(-1, 31), library.simulate(x), rtol=1e-12)
    two = ht.halftone_simulator([i, j])
    np.testing.assert_allclose(
        p.image.reshape(-1, 31), two.simulate(p.coverages.reshape(-1, 2)), rtol=1e-12
    )
    again = ht.synthetic_painting(library, seed=0)
    np.testing.assert_array_equal(again.image, p.image)
    assert ht.synthetic_painting(library, seed=1).inks != p.inks or not np.array_equal(
        ht.synthetic_painting(library, seed=1).coverages, p.coverages
    )
    assert ht.synthetic_painting(shape=(8, 10)).image.shape == (8, 10, 31)


def test_sample_targets(library) -> None:
    p = ht.synthetic_painting(library, shape=(20, 30), seed=2)
    spectra, pos = ht.sample_targets(p, 25, seed=3)
    assert spectra.shape == (25, 31) and pos.shape == (25, 2)
    assert len({tuple(r) for r in pos}) == 25
    np.testing.assert_array_equal(spectra, p.image[pos[:, 0], pos[:, 1]])
    again, pos2 = ht.sample_targets(p.image, 25, seed=3)
    np.testing.assert_array_equal(pos, pos2)
    with pytest.raises(InputError):
        ht.sample_targets(p, 20 * 30 + 1)
