"""The halftone model (:mod:`nsmlib.physics.halftone.model`): the registered simulators, the
Yule-Nielsen Neugebauer model against its explicit sum, the samplers, the gray ramp."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import get
from nsmlib.physics import halftone as ht

WL = np.arange(400.0, 701.0, 10.0)


@pytest.mark.parametrize(
    ("name", "k"), [("halftone-cmyk", 4), ("halftone-8ink", 8), ("halftone-44ink", 44)]
)
def test_registry_and_metadata(name: str, k: int) -> None:
    sim = get(name)
    assert sim.name == name and sim.input_size == k and sim.output_size == 31
    np.testing.assert_array_equal(sim.output_axis, WL)
    assert sim.output_axis_name == "wavelength (nm)" and sim.output_name == "reflectance"
    assert sim.input_units == ["coverage"] * k
    np.testing.assert_array_equal(sim.lower, 0.0)
    np.testing.assert_array_equal(sim.upper, 1.0)
    assert [ink.name for ink in sim.extras["inks"]] == sim.input_names
    assert sim.extras["n"] == ht.YULE_NIELSEN_N
    assert sim.extras["transmittances"].shape == (k, 31)
    x = sim.sample(7, seed=1)
    assert x.shape == (7, k) and x.min() >= 0.0 and x.max() <= 1.0
    y = sim.simulate(x)
    assert y.shape == (7, 31) and np.all(y > 0) and np.all(y <= 1)
    assert sim.simulate(x[0]).shape == (31,)


def test_input_names() -> None:
    assert ht.cmyk_simulator().input_names == ["cyan", "magenta", "yellow", "black"]
    assert ht.eight_ink_simulator().input_names == [
        "cyan",
        "magenta",
        "yellow",
        "black",
        "orange",
        "green",
        "violet",
        "red",
    ]


def test_zero_coverage_is_paper(cmyk, library) -> None:
    for sim in (cmyk, ht.eight_ink_simulator(), library):
        np.testing.assert_allclose(
            sim.simulate(np.zeros((1, sim.input_size)))[0], ht.paper_white(), rtol=1e-14
        )


def test_full_single_ink_is_masstone(library) -> None:
    paper = ht.paper_white()
    x = np.eye(library.input_size)
    r = library.simulate(x)
    for i, ink in enumerate(library.extras["inks"]):
        np.testing.assert_allclose(r[i], paper * ink.transmittance**2, rtol=1e-12)
        np.testing.assert_allclose(r[i], ink.masstone(), rtol=1e-12)


@pytest.mark.parametrize("n", [1.0, ht.YULE_NIELSEN_N, 3.3])
def test_factorisation_equals_explicit_neugebauer_sum(cmyk, n: float) -> None:
    a = np.random.default_rng(0).random((50, 4))
    t, paper = cmyk.extras["transmittances"], cmyk.extras["paper"]
    fast = ht.yule_nielsen_reflectance(a, t, paper, n)
    slow = ht.neugebauer_reflectance(a, t, paper, n)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
    if n == ht.YULE_NIELSEN_N:
        np.testing.assert_allclose(cmyk.simulate(a), cmyk.extras["reference"](a), atol=1e-12)


def test_explicit_sum_for_eight_inks() -> None:
    sim = ht.eight_ink_simulator()
    a = np.random.default_rng(5).random((10, 8))
    np.testing.assert_allclose(sim.simulate(a), sim.extras["reference"](a), atol=1e-12)


def test_demichel_weights_and_primaries(cmyk) -> None:
    subsets, primaries = ht.neugebauer_primaries(cmyk.extras["transmittances"], ht.paper_white())
    assert subsets.shape == (16, 4) and primaries.shape == (16, 31)
    a = np.random.default_rng(2).random((6, 4))
    w = ht.demichel_weights(a, subsets)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-14)
    assert np.all(w >= 0)
    # the corners of the cube are the primaries themselves
    np.testing.assert_allclose(cmyk.simulate(subsets.astype(float)), primaries, rtol=1e-12)


def test_more_coverage_never_increases_reflectance(library) -> None:
    rng = np.random.default_rng(4)
    for sim in (ht.cmyk_simulator(), library):
        a = rng.random((200, sim.input_size)) * 0.5
        b = np.clip(a + rng.random(a.shape) * (rng.random(a.shape) < 0.3), 0, 1)
        assert np.all(sim.simulate(b) <= sim.simulate(a) * (1 + 1e-12))


def test_input_checks(cmyk) -> None:
    with pytest.raises(DimensionError):
        cmyk.simulate(np.zeros((2, 5)))
    with pytest.raises(InputError):
        cmyk.simulate(np.full((1, 4), 1.1))
    with pytest.raises(InputError):
        cmyk.simulate(np.full((1, 4), np.nan))
    np.testing.assert_allclose(  # solver round-off at the bounds is clipped
        cmyk.simulate(np.full((1, 4), 1 + 1e-9)), cmyk.simulate(np.ones((1, 4)))
    )
    with pytest.raises(InputError):
        ht.halftone_simulator(["cyan", "cyan"])
    with pytest.raises(InputError):
        ht.halftone_simulator(["no such ink"])


def test_gray_ramp(cmyk, library) -> None:
    for sim in (cmyk, ht.eight_ink_simulator(), library):
        ramp = ht.gray_ramp(sim)
        assert ramp.shape == (901, 31)
        np.testing.assert_array_equal(ramp, ramp[:, :1].repeat(31, axis=1))  # flat
        assert np.all(np.diff(ramp[:, 0]) > 0)
        darkest = sim.simulate(sim.upper[None])[0]
        assert ramp[0, 0] == pytest.approx(darkest.max(), rel=1e-12)
        assert np.all(ramp[0] >= darkest)
        assert ramp[-1, 0] == pytest.approx(ht.paper_white().min(), rel=1e-12)
        assert np.all(ramp[-1] <= ht.paper_white())
    assert ht.gray_ramp(cmyk, count=11).shape == (11, 31)
    assert ht.gray_levels(cmyk)[0] < 0.01


def test_library_sampler_is_sparse(library) -> None:
    x = library.sample(2000, seed=0)
    active = (x > 0).sum(axis=1)
    assert active.max() <= 12 and np.mean(active >= 1) > 0.95
    assert set(range(1, 13)) <= set(np.unique(active))
    assert np.any(x == 1.0)  # some samples are snapped to solid coverage


def test_cmyk_sampler_visits_the_faces_of_the_box() -> None:
    x = ht.cmyk_simulator().sample(2000, seed=0)
    assert np.all((x >= 0) & (x <= 1))
    assert np.mean(np.any(x == 0.0, axis=1)) > 0.15 and np.mean(np.any(x == 1.0, axis=1)) > 0.05
    assert np.mean(np.all((x > 0) & (x < 1), axis=1)) > 0.6
