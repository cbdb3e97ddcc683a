"""Colorimetry via colour-science: white points, sRGB, CIELAB, CIEDE2000, vectorisation."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import colorimetry as cm
from nsmlib.physics import halftone as ht

WHITE = np.ones(31)


def test_perfect_white_under_d65() -> None:
    xyz = cm.spectra_to_xyz(WHITE)
    assert xyz[1] == pytest.approx(100.0, abs=1e-9)  # colour's scale: Y of white is 100
    np.testing.assert_allclose(xyz, [95.047, 100.0, 108.883], atol=5e-3)
    np.testing.assert_allclose(cm.spectra_to_srgb(WHITE), [1.0, 1.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(cm.spectra_to_lab(WHITE), [100.0, 0.0, 0.0], atol=1e-9)
    assert cm.spectra_to_hex(WHITE) == "#ffffff"


@pytest.mark.parametrize("illuminant", sorted(cm.ILLUMINANTS))
def test_illuminants(illuminant: str) -> None:
    colour = cm._colour()
    white = cm.white_point(illuminant)
    assert white[1] == pytest.approx(100.0, abs=1e-9)
    key = cm.ILLUMINANTS[illuminant]
    expected = colour.CCS_ILLUMINANTS[cm.OBSERVER][key]
    np.testing.assert_allclose(colour.XYZ_to_xy(white / 100.0), expected, atol=2e-3)
    np.testing.assert_allclose(cm.spectra_to_lab(WHITE, illuminant), [100, 0, 0], atol=1e-9)
    np.testing.assert_allclose(cm.spectra_to_srgb(WHITE, illuminant), 1.0, atol=2e-3)
    assert cm.illuminant_spectrum(illuminant).shape == (31,)


def test_weights_match_colour_sd_to_xyz() -> None:
    colour = cm._colour()
    r = np.random.default_rng(3).uniform(0.05, 0.95, 31)
    for name in ("D65", "A", "F11"):
        sd = colour.SpectralDistribution(r, cm.WAVELENGTHS)
        with warnings.catch_warnings():  # colour notes that it trims the CMFs to 400..700 nm
            warnings.simplefilter("ignore")
            expected = colour.sd_to_XYZ(
                sd, colour.MSDS_CMFS[cm.OBSERVER], colour.SDS_ILLUMINANTS[cm.ILLUMINANTS[name]]
            )
        np.testing.assert_allclose(cm.spectra_to_xyz(r, name), expected, rtol=1e-10)


def test_black_and_vectorisation() -> None:
    np.testing.assert_allclose(cm.spectra_to_xyz(np.zeros(31)), 0.0, atol=1e-12)
    assert cm.spectra_to_hex(np.zeros(31)) == "#000000"
    spectra = np.random.default_rng(0).uniform(0.0, 1.0, (2, 3, 31))
    assert cm.spectra_to_xyz(spectra).shape == (2, 3, 3)
    lab = cm.spectra_to_lab(spectra, "D50")
    assert lab.shape == (2, 3, 3)
    np.testing.assert_allclose(lab[1, 2], cm.spectra_to_lab(spectra[1, 2], "D50"))
    rgb = cm.spectra_to_srgb(spectra)
    assert rgb.shape == (2, 3, 3) and rgb.min() >= 0.0 and rgb.max() <= 1.0
    hexes = cm.spectra_to_hex(spectra[0])
    assert isinstance(hexes, list) and len(hexes) == 3 and all(len(h) == 7 for h in hexes)


def test_ciede2000() -> None:
    spectra = np.random.default_rng(1).uniform(0.05, 0.9, (5, 31))
    np.testing.assert_allclose(cm.delta_e_2000(spectra, spectra), 0.0, atol=1e-12)
    shifted = np.clip(spectra * 0.9, 0, 1)
    d = cm.delta_e_2000(spectra, shifted)
    assert d.shape == (5,) and np.all(d > 0)
    np.testing.assert_allclose(d, cm.delta_e_2000(shifted, spectra), rtol=1e-10)
    one = cm.delta_e_2000(WHITE, 0.5 * WHITE, "A")
    assert np.ndim(one) == 0 and float(one) > 10.0
    # broadcasting: many candidates against one target
    assert cm.delta_e_2000(spectra, spectra[0]).shape == (5,)
    assert cm.delta_e_2000(spectra, spectra[0])[0] == pytest.approx(0.0, abs=1e-12)


def test_cmyk_masstones_have_the_expected_channels() -> None:
    inks = {ink.name: ink for ink in ht.ink_library()}
    rgb = {name: cm.spectra_to_srgb(inks[name].masstone()) for name in ht.PROCESS_INKS}
    r, g, b = rgb["cyan"]
    assert r < 0.2 and g > 0.5 and b > 0.6
    r, g, b = rgb["magenta"]
    assert g < 0.2 and r > 0.6 and b > 0.4
    r, g, b = rgb["yellow"]
    assert b < 0.2 and r > 0.7 and g > 0.7
    assert np.all(rgb["black"] < 0.25)
    for name in ht.PROCESS_INKS:
        assert inks[name].color == cm.spectra_to_hex(inks[name].masstone())


def test_paper_is_bluish_white() -> None:
    lab = cm.spectra_to_lab(ht.paper_white())
    assert lab[0] > 90 and abs(lab[1]) < 2 and -6 < lab[2] < 0


def test_errors() -> None:
    with pytest.raises(DimensionError):
        cm.spectra_to_xyz(np.ones(30))
    with pytest.raises(InputError):
        cm.spectra_to_xyz(np.full(31, np.nan))
    with pytest.raises(InputError):
        cm.spectra_to_xyz(WHITE, "D93")


def test_import_is_lazy() -> None:
    code = "import sys, nsmlib.physics.halftone; print('colour' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pyomo_still_imports_after_colour() -> None:
    """colour-science, without matplotlib, leaves stand-ins for it in ``sys.modules``, and
    ``pyomo.environ`` then failed to import (a Pyomo model built after any colour was shown);
    a fresh interpreter checks the order colour, then Pyomo."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from nsmlib.physics import colorimetry\n"
        "colorimetry.spectra_to_xyz(np.ones(colorimetry.WAVELENGTHS.size))\n"
        "import pyomo.environ as pyo\n"
        "m = pyo.ConcreteModel(); m.x = pyo.Var(bounds=(0, 1))\n"
        "print('ok')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
