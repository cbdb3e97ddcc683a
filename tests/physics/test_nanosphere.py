"""The multilayer nanosphere simulator: Mie limits, zero layers, shapes, targets."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("scattnlay")

from nsmlib.errors import DimensionError, InputError  # noqa: E402
from nsmlib.physics import get  # noqa: E402
from nsmlib.physics import nanosphere as ns  # noqa: E402

WL = np.linspace(400.0, 800.0, 21)


def test_registry_and_metadata() -> None:
    sim = get("nanosphere-4shell")
    assert sim.input_size == 4 and sim.output_size == 201
    assert sim.input_units == ["nm"] * 4
    np.testing.assert_array_equal(sim.lower, 0.0)
    np.testing.assert_array_equal(sim.upper, 70.0)
    np.testing.assert_allclose(sim.output_axis, np.arange(400.0, 801.0, 2.0))
    assert sim.constraints == {"grid_step": 10.0}
    assert sim.extras["materials"] == ["SiO2", "TiO2", "SiO2", "TiO2"]


def test_index_models() -> None:
    n = ns.layer_indices(np.array([400.0, 600.0, 800.0]))
    assert n.shape == (3, 4)
    np.testing.assert_allclose(n[:, 0].real, np.sqrt(2.04))
    tio2 = n[:, 1].real
    assert 2.95 < tio2[0] < 3.05 and 2.5 < tio2[2] < 2.55 and np.all(np.diff(tio2) < 0)
    np.testing.assert_array_equal(n.imag, 0.0)


@pytest.mark.parametrize("index", [1.45, 2.2 + 0.1j])
def test_identical_layers_match_homogeneous_sphere(index: complex) -> None:
    t = np.array([30.0, 20.0, 45.0, 15.0])
    multi = ns.cross_section(t, WL, indices=np.full(4, index))
    single = ns.cross_section(np.array([t.sum()]), WL, indices=np.array([index]))
    np.testing.assert_allclose(multi, single, rtol=1e-9)


def test_zero_layers_are_removed() -> None:
    n = ns.layer_indices(WL)
    with_zero = ns.cross_section(np.array([40.0, 0.0, 25.0, 30.0]), WL, indices=n)
    removed = ns.cross_section(np.array([40.0, 25.0, 30.0]), WL, indices=n[:, [0, 2, 3]])
    np.testing.assert_allclose(with_zero, removed, rtol=1e-12)
    # a zero layer is the limit of a thin one
    thin = ns.cross_section(np.array([40.0, 1e-6, 25.0, 30.0]), WL, indices=n)
    np.testing.assert_allclose(thin, with_zero, rtol=1e-6)
    assert np.all(ns.cross_section(np.zeros(4), WL) == 0.0)
    assert np.all(ns.simulate(np.zeros((2, 4))) == 0.0)


def test_rayleigh_limit() -> None:
    m, radius = 1.5, 5.0
    q = ns.cross_section(np.array([radius]), WL, indices=np.array([m * ns.N_HOST]), normalised=True)
    x = 2.0 * np.pi * ns.N_HOST * radius / WL
    rayleigh = 8.0 / 3.0 * x**4 * abs((m**2 - 1) / (m**2 + 2)) ** 2
    np.testing.assert_allclose(q, rayleigh, rtol=0.02)


def test_simulate_shapes_positive_finite() -> None:
    sim = ns.simulator()
    x = sim.sample(6, seed=3)
    y = sim.simulate(x)
    assert y.shape == (6, 201) and y.dtype == np.float64
    assert np.all(np.isfinite(y)) and np.all(y > 0.0)
    # O(1) in the chosen unit, and the unit is what it says
    assert 0.01 < np.median(y) < 50.0
    np.testing.assert_allclose(y[0] * ns.UNIT_NM2, ns.cross_section(x[0]), rtol=1e-12)
    np.testing.assert_allclose(sim.simulate(x[0]), y[:1])


def test_cross_section_is_efficiency_times_area() -> None:
    t = np.array([20.0, 30.0, 10.0, 40.0])
    q = ns.cross_section(t, WL, normalised=True)
    np.testing.assert_allclose(ns.cross_section(t, WL), q * np.pi * t.sum() ** 2, rtol=1e-12)


@pytest.mark.slow
def test_on_a_dask_client_matches_serial() -> None:
    from nsmlib.scaleout import client_for

    x = ns.simulator().sample(6, seed=5)
    with client_for(workers=2) as client:  # a real LocalCluster on 127.0.0.1
        np.testing.assert_allclose(ns.simulate(x, client=client), ns.simulate(x), rtol=1e-12)


def test_targets_off_grid() -> None:
    designs, spectra = ns.targets()
    assert designs.shape == (16, 4) and spectra.shape == (16, 201)
    off = np.abs(designs - ns.GRID_STEP * np.round(designs / ns.GRID_STEP))
    assert np.all(off >= 2.0 - 1e-12)
    assert np.all((designs >= 0.0) & (designs <= 70.0))
    np.testing.assert_allclose(spectra, ns.simulate(designs))
    again, _ = ns.targets(seed=0)
    np.testing.assert_array_equal(designs, again)
    assert not np.allclose(ns.targets(count=2, seed=1)[0], designs[:2])


def test_bad_inputs() -> None:
    with pytest.raises(InputError, match="nonnegative"):
        ns.simulate(np.array([[10.0, -1.0, 10.0, 10.0]]))
    with pytest.raises(InputError, match="NaN"):
        ns.simulate(np.array([[10.0, np.nan, 10.0, 10.0]]))
    with pytest.raises(DimensionError):
        ns.simulate(np.ones((2, 3)))
