r"""Colorimetry of reflectance spectra sampled at 400, 410, ..., 700 nm, via ``colour``.

Every colour-science table (the CIE 1931 2° colour-matching functions, the illuminants' spectral
power distributions, the sRGB encoding, CIELAB, CIEDE2000) comes from the ``colour`` package
(colour-science); nothing is typed in here.  ``colour`` is imported lazily, on the first call
that needs it, with its "Matplotlib not available" warning silenced, so importing this module
(or :mod:`nsmlib.physics.halftone`) is cheap.

Tristimulus values follow ASTM E308 as implemented by ``colour.sd_to_XYZ``.  Because that
computation is linear in the reflectance, it is precomputed once per illuminant as a
:math:`31 \times 3` weighting matrix :math:`W` (the XYZ of the 31 unit impulses),

.. math::

    (X, Y, Z) = \sum_{j=1}^{31} R(\lambda_j)\, W_j,
    \qquad W_j = k\, S(\lambda_j)\, (\bar x, \bar y, \bar z)(\lambda_j)\,\Delta\lambda
    \ (\text{ASTM E308 weights}),

normalised so that the perfect white reflector :math:`R \equiv 1` has :math:`Y = 100` (colour's
scale: XYZ here are in :math:`[0, 100]`).  Applying :math:`W` is then a matrix product,
vectorised over any leading shape ``(..., 31)``.

The reference white of an illuminant is the XYZ of the perfect reflector computed with the same
weights (so the perfect reflector has :math:`L^* = 100,\ a^* = b^* = 0` exactly).  sRGB values
are for display: XYZ is adapted from the illuminant's white to D65 (CAT02, colour's default),
encoded with the sRGB transfer function and clipped to :math:`[0, 1]`.
"""

from __future__ import annotations

import sys
import warnings
from functools import cache
from types import ModuleType

import numpy as np

from nsmlib.errors import DimensionError, InputError

WAVELENGTHS = np.arange(400.0, 701.0, 10.0)
"""The 31 sample wavelengths (nm) of every spectrum in :mod:`nsmlib.physics`."""

OBSERVER = "CIE 1931 2 Degree Standard Observer"

ILLUMINANTS: dict[str, str] = {
    "D65": "D65",
    "D50": "D50",
    "A": "A",
    "F2": "FL2",
    "F11": "FL11",
}
"""Supported illuminants: our short name -> colour's ``SDS_ILLUMINANTS`` key (colour's own keys,
e.g. ``"FL11"``, are accepted too)."""


def _colour() -> ModuleType:
    """The ``colour`` module, imported on first use with its import-time warnings silenced.

    Without matplotlib installed, colour-science puts stand-ins (``MagicMock`` objects) for
    ``matplotlib`` and its submodules into ``sys.modules``.  Any later ``import matplotlib``
    then "succeeds", and Pyomo, which probes for matplotlib when ``pyomo.environ`` loads its
    plugins, fails to import at all.  The stand-ins are removed again here (colour's plotting,
    which nsmlib does not use, is the only thing that reads them).
    """
    if "colour" in sys.modules:
        return sys.modules["colour"]
    before = set(sys.modules)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour
    for name in set(sys.modules) - before:
        if name.split(".")[0] == "matplotlib" and not isinstance(sys.modules[name], ModuleType):
            del sys.modules[name]
    return colour


def _illuminant_key(illuminant: str) -> str:
    if illuminant in ILLUMINANTS:
        return ILLUMINANTS[illuminant]
    if illuminant in ILLUMINANTS.values():
        return illuminant
    raise InputError(f"unknown illuminant {illuminant!r}; choose one of {sorted(ILLUMINANTS)}")


def _spectra(spectra: np.ndarray) -> np.ndarray:
    r = np.asarray(spectra, dtype=np.float64)
    if r.ndim == 0 or r.shape[-1] != WAVELENGTHS.size:
        raise DimensionError(
            f"spectra must have {WAVELENGTHS.size} samples (400..700 nm) on the last axis, "
            f"got shape {r.shape}"
        )
    if not np.all(np.isfinite(r)):
        raise InputError("spectra contain NaN or infinite values")
    return r


@cache
def _weights(key: str) -> np.ndarray:
    colour = _colour()
    cmfs = colour.MSDS_CMFS[OBSERVER]
    sd_illuminant = colour.SDS_ILLUMINANTS[key]
    impulses = colour.MultiSpectralDistributions(np.eye(WAVELENGTHS.size), WAVELENGTHS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        w = colour.msds_to_XYZ(impulses, cmfs, sd_illuminant, method="ASTM E308")
    w = np.asarray(w, dtype=np.float64).reshape(WAVELENGTHS.size, 3)
    w.setflags(write=False)
    return w


def xyz_weights(illuminant: str = "D65") -> np.ndarray:
    """The ``(31, 3)`` ASTM E308 weighting matrix of ``illuminant`` (CIE 1931 2° observer).

    Parameters
    ----------
    illuminant
        One of :data:`ILLUMINANTS` (``"D65"``, ``"D50"``, ``"A"``, ``"F2"``, ``"F11"``).

    Returns
    -------
    numpy.ndarray
        Read-only ``(31, 3)``; ``spectra @ W`` is XYZ on the 0..100 scale.
    """
    return _weights(_illuminant_key(illuminant))


def illuminant_spectrum(illuminant: str = "D65") -> np.ndarray:
    """The relative spectral power of ``illuminant`` at :data:`WAVELENGTHS`, shape ``(31,)``."""
    colour = _colour()
    sd = colour.SDS_ILLUMINANTS[_illuminant_key(illuminant)]
    return np.asarray(sd[WAVELENGTHS], dtype=np.float64)


def white_point(illuminant: str = "D65") -> np.ndarray:
    """XYZ (0..100) of the perfect white reflector under ``illuminant``; ``Y`` is 100."""
    return xyz_weights(illuminant).sum(axis=0)


def spectra_to_xyz(spectra: np.ndarray, illuminant: str = "D65") -> np.ndarray:
    """CIE XYZ (0..100 scale) of reflectance spectra.

    Parameters
    ----------
    spectra
        ``(..., 31)`` reflectances at 400..700 nm.
    illuminant
        Illuminant name, see :data:`ILLUMINANTS`.

    Returns
    -------
    numpy.ndarray
        ``(..., 3)``.
    """
    return _spectra(spectra) @ xyz_weights(illuminant)


def xyz_to_lab(xyz: np.ndarray, illuminant: str = "D65") -> np.ndarray:
    """CIELAB of XYZ (0..100) relative to the perfect reflector's white under ``illuminant``."""
    colour = _colour()
    white_xy = colour.XYZ_to_xy(white_point(illuminant) / 100.0)
    return np.asarray(
        colour.XYZ_to_Lab(np.asarray(xyz, dtype=np.float64) / 100.0, white_xy), dtype=np.float64
    )


def spectra_to_lab(spectra: np.ndarray, illuminant: str = "D65") -> np.ndarray:
    """CIELAB ``(..., 3)`` of reflectance spectra ``(..., 31)`` under ``illuminant``."""
    return xyz_to_lab(spectra_to_xyz(spectra, illuminant), illuminant)


def xyz_to_srgb(xyz: np.ndarray, illuminant: str = "D65", clip: bool = True) -> np.ndarray:
    """Gamma-encoded sRGB in ``[0, 1]`` of XYZ (0..100) seen under ``illuminant``.

    Parameters
    ----------
    xyz
        ``(..., 3)`` on the 0..100 scale.
    illuminant
        The scene illuminant; its white is adapted to sRGB's D65 white (CAT02).
    clip
        Clip to ``[0, 1]`` after encoding (for display).

    Returns
    -------
    numpy.ndarray
        ``(..., 3)``.
    """
    colour = _colour()
    white_xy = colour.XYZ_to_xy(white_point(illuminant) / 100.0)
    rgb = np.asarray(
        colour.XYZ_to_sRGB(np.asarray(xyz, dtype=np.float64) / 100.0, illuminant=white_xy),
        dtype=np.float64,
    )
    return np.clip(rgb, 0.0, 1.0) if clip else rgb


def spectra_to_srgb(spectra: np.ndarray, illuminant: str = "D65", clip: bool = True) -> np.ndarray:
    """Display sRGB ``(..., 3)`` in ``[0, 1]`` of reflectance spectra ``(..., 31)``."""
    return xyz_to_srgb(spectra_to_xyz(spectra, illuminant), illuminant, clip=clip)


def srgb_to_hex(rgb: np.ndarray) -> str | list[str]:
    """``"#rrggbb"`` strings of sRGB values in ``[0, 1]`` (clipped).

    Parameters
    ----------
    rgb
        ``(3,)`` or ``(m, 3)``.

    Returns
    -------
    str or list of str
        One string for a single colour, a list for ``(m, 3)``.
    """
    rgb = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
    if rgb.shape[-1] != 3:
        raise DimensionError(f"sRGB values need 3 channels on the last axis, got {rgb.shape}")
    codes = np.rint(rgb * 255.0).astype(np.int64)
    if codes.ndim == 1:
        return "#{:02x}{:02x}{:02x}".format(*codes)
    return ["#{:02x}{:02x}{:02x}".format(*c) for c in codes.reshape(-1, 3)]


def spectra_to_hex(spectra: np.ndarray, illuminant: str = "D65") -> str | list[str]:
    """Display ``"#rrggbb"`` colour(s) of spectra ``(31,)`` or ``(m, 31)``."""
    return srgb_to_hex(spectra_to_srgb(spectra, illuminant))


def delta_e_2000_lab(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    """CIEDE2000 colour difference between CIELAB arrays (broadcast over leading axes)."""
    colour = _colour()
    return np.asarray(
        colour.delta_E(
            np.asarray(lab_a, dtype=np.float64), np.asarray(lab_b, dtype=np.float64), "CIE 2000"
        ),
        dtype=np.float64,
    )


def delta_e_2000(
    spectra_a: np.ndarray, spectra_b: np.ndarray, illuminant: str = "D65"
) -> np.ndarray:
    """CIEDE2000 between reflectance spectra ``(..., 31)`` seen under ``illuminant``.

    Parameters
    ----------
    spectra_a, spectra_b
        Broadcastable ``(..., 31)`` arrays.
    illuminant
        Illuminant name, see :data:`ILLUMINANTS`.

    Returns
    -------
    numpy.ndarray
        ``(...)``, one difference per pair (a float array of shape ``()`` for two spectra).
    """
    return delta_e_2000_lab(
        spectra_to_lab(spectra_a, illuminant), spectra_to_lab(spectra_b, illuminant)
    )
