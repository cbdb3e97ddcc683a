"""The four-cylinder metasurface resonance model: shapes, bounds, energy, sensitivity, shifts."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import get
from nsmlib.physics import metasurface as ms

# an asymmetric design inside the box: heights, then radii (um)
BASE = np.array([34.0, 39.0, 44.0, 49.0, 43.5, 46.0, 48.5, 51.0])


def _first_peak(a: np.ndarray, f: np.ndarray) -> float:
    """Frequency of the lowest-frequency local maximum of a spectrum."""
    i = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]))[0] + 1
    return float(f[i])


def test_registry_and_metadata() -> None:
    sim = get("metasurface-4cyl")
    assert sim.name == "metasurface-4cyl"
    assert sim.input_size == 8 and sim.output_size == 300
    assert sim.input_units == ["um"] * 8
    np.testing.assert_array_equal(sim.lower, [30.0] * 4 + [42.0] * 4)
    np.testing.assert_array_equal(sim.upper, [52.0] * 4 + [52.0] * 4)
    np.testing.assert_allclose(sim.output_axis, np.linspace(0.8, 1.5, 300))
    assert "Nadell" in sim.description and "RCWA" in sim.description


def test_shape_dtype_and_single_design() -> None:
    sim = get("metasurface-4cyl")
    y = sim.simulate(sim.sample(5, seed=3))
    assert y.shape == (5, 300) and y.dtype == np.float64
    one = sim.simulate(BASE)
    assert one.shape == (1, 300)
    np.testing.assert_array_equal(one[0], sim.simulate(BASE[None, :])[0])


def test_bounds_and_energy_conservation() -> None:
    sim = get("metasurface-4cyl")
    x = sim.sample(300, seed=7)
    s = ms.spectra(x)
    for key in ("R", "T", "A"):
        assert np.all(s[key] >= 0.0) and np.all(s[key] <= 1.0), key
    np.testing.assert_allclose(s["R"] + s["T"] + s["A"], 1.0, atol=1e-12)
    np.testing.assert_array_equal(s["A"], sim.simulate(x))
    # the spectra are substantial: absorption peaks well above the background
    assert np.median(s["A"].max(axis=1)) > 0.4 and np.median(s["A"].min(axis=1)) < 0.1


def test_no_cylinders_transmit_everything() -> None:
    x = BASE.copy()
    x[4:] = 0.0  # zero radii: nothing scatters
    s = ms.spectra(x)
    np.testing.assert_allclose(s["T"], 1.0, atol=1e-12)
    np.testing.assert_allclose(s["A"], 0.0, atol=1e-12)


def test_deterministic_and_seeded_sampling() -> None:
    sim = get("metasurface-4cyl")
    a, b = sim.sample(400, seed=11), sim.sample(400, seed=11)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, sim.sample(400, seed=12))
    assert np.all(a >= sim.lower) and np.all(a <= sim.upper)
    # it fills the box
    assert np.all(a.min(axis=0) < sim.lower + 1.0) and np.all(a.max(axis=0) > sim.upper - 1.0)
    np.testing.assert_array_equal(sim.simulate(a[:20]), sim.simulate(a[:20]))


@pytest.mark.parametrize("i", range(8))
def test_every_input_changes_the_spectrum(i: int) -> None:
    y0 = ms.simulate(BASE)[0]
    x = BASE.copy()
    x[i] += 1.0
    y1 = ms.simulate(x)[0]
    assert np.max(np.abs(y1 - y0)) > 0.02
    # and smoothly: a small step changes it little
    x[i] = BASE[i] + 1e-4
    assert np.max(np.abs(ms.simulate(x)[0] - y0)) < 1e-3


def test_resonances_red_shift_as_cylinders_grow() -> None:
    f_ed, f_md = ms.resonances(np.array([[30.0] * 4 + [42.0] * 4, [52.0] * 4 + [52.0] * 4]))
    assert np.all(f_md[1] < f_md[0]) and np.all(f_ed[1] < f_ed[0])
    # inside the band over the box
    for f in (f_ed, f_md):
        assert np.all((f > 0.8) & (f < 1.5))
    # a spectral peak moves down when a cylinder grows: cylinder 1 large, the others small, so
    # its magnetic dipole is the lowest resonance
    f = ms.FREQUENCIES
    x = np.array([44.0, 30.0, 30.0, 30.0, 49.0, 42.0, 42.0, 42.0])
    peaks = []
    for dh, dr in [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]:
        xi = x.copy()
        xi[0] += dh
        xi[4] += dr
        peaks.append(_first_peak(ms.simulate(xi)[0], f))
    assert peaks[0] > peaks[1] > peaks[2]


def test_bad_designs_are_refused() -> None:
    with pytest.raises(DimensionError):
        ms.simulate(np.zeros((2, 7)))
    bad = BASE.copy()
    bad[2] = -1.0
    with pytest.raises(InputError):
        ms.simulate(bad)
    bad[2] = np.nan
    with pytest.raises(InputError):
        ms.simulate(bad)
