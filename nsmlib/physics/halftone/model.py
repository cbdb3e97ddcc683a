r"""The Yule-Nielsen modified spectral Neugebauer model, the ink library and the simulators.

A print is described by the area coverages :math:`a \in [0, 1]^K` of :math:`K` inks, halftoned
independently on top of each other on a paper of reflectance :math:`R_p(\lambda)`.  The output is
the reflectance spectrum at the 31 wavelengths :math:`\lambda = 400, 410, \dots, 700` nm
(:data:`WAVELENGTHS`).

**Neugebauer primaries.**  Each of the :math:`2^K` overprints :math:`S \subseteq \{1..K\}` (the
inks present at a point) is a *Neugebauer primary*.  Light passes through every ink of the
overprint twice (in and out), so with multiplicative (Beer-Lambert) inks of transmittance
:math:`T_i(\lambda)`

.. math::

    P_S(\lambda) = R_p(\lambda) \prod_{i \in S} T_i(\lambda)^2 .

**Demichel weights.**  With independently placed halftones, primary :math:`S` covers the fraction

.. math::

    w_S(a) = \prod_{i \in S} a_i \prod_{i \notin S} (1 - a_i), \qquad \sum_S w_S = 1 .

**Yule-Nielsen.**  Optical dot gain (light entering the paper at a bare spot and leaving through
ink, or the reverse) is modelled by averaging the primaries in the :math:`1/n` power domain:

.. math::

    R(\lambda)^{1/n} = \sum_{S} w_S(a)\, P_S(\lambda)^{1/n} .

Because both the weights and the primaries are products over inks, the :math:`2^K` terms
factorise exactly (expand the product),

.. math::

    R(\lambda)^{1/n} = R_p(\lambda)^{1/n} \prod_{i=1}^{K}
        \bigl(1 - a_i + a_i\, T_i(\lambda)^{2/n}\bigr),

which :func:`yule_nielsen_reflectance` evaluates in :math:`O(K)` per design;
:func:`neugebauer_reflectance` is the explicit :math:`2^K`-term sum, kept as a reference.  We use
:math:`n = 2` (:data:`YULE_NIELSEN_N`), a typical fitted value for inkjet and offset prints
(fitted values usually lie between 1.5 and 3); then :math:`T_i^{2/n} = T_i` and each ink acts
on :math:`\sqrt{R}` as a single-pass filter.  Consequences used below: zero coverage gives the
paper white, full coverage of ink :math:`i` alone its *masstone* :math:`R_p T_i^2`, and adding
coverage never increases the reflectance (each factor is non-increasing in :math:`a_i`), so the
full-coverage print of all inks is the pointwise darkest print.

This module holds

* the ink records read from :data:`INK_LIBRARY_PATH` (:class:`Ink`, :func:`ink_library`,
  :func:`paper_white`, :func:`ink_index`; the file is written by
  :mod:`nsmlib.physics.halftone.inks`);
* the forward model (:func:`yule_nielsen_reflectance`, :func:`neugebauer_primaries`,
  :func:`demichel_weights`, :func:`neugebauer_reflectance`);
* the registered simulators (:func:`halftone_simulator`, :func:`cmyk_simulator`,
  :func:`eight_ink_simulator`, :func:`library_simulator`);
* the paper's perfect gray ramp (:func:`gray_levels`, :func:`gray_ramp`): flat spectra from the
  darkest reachable gray to the paper white.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import Simulator

WAVELENGTHS = np.arange(400.0, 701.0, 10.0)
"""The 31 sample wavelengths (nm)."""

YULE_NIELSEN_N = 2.0
"""The Yule-Nielsen exponent :math:`n` of every simulator here."""

INK_LIBRARY_PATH = Path(__file__).resolve().parents[1] / "data" / "inks.json"
"""The generated ink library, ``nsmlib/physics/data/inks.json`` (see
:func:`~nsmlib.physics.halftone.inks.generate_ink_library`)."""

PROCESS_INKS = ("cyan", "magenta", "yellow", "black")
SPOT_INKS = ("orange", "green", "violet", "red")

_COVERAGE_TOLERANCE = 1e-6
_MAX_EXPLICIT_INKS = 16
# ---------------------------------------------------------------------------------------------
# Ink records and the library file
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Ink:
    """One ink of the library.

    Attributes
    ----------
    name
        Unique name, e.g. ``"cyan"`` or ``"teal 2"``.
    transmittance
        Read-only ``(31,)`` single-pass transmittance :math:`T(\\lambda) \\in (0, 1]`.
    color
        Display colour ``"#rrggbb"``: sRGB of the masstone (paper times :math:`T^2`) under D65.
    kind
        ``"process"`` (CMYK), ``"spot"``, ``"library"`` (seeded hues) or ``"neutral"``.
    lab
        CIELAB (D65) of the masstone.
    """

    name: str
    transmittance: np.ndarray
    color: str
    kind: str
    lab: tuple[float, float, float]

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The display colour as sRGB floats in ``[0, 1]``."""
        h = self.color.lstrip("#")
        return tuple(int(h[k : k + 2], 16) / 255.0 for k in (0, 2, 4))

    @property
    def hue(self) -> float:
        """CIELAB hue angle (degrees, D65) of the masstone."""
        return float(np.degrees(np.arctan2(self.lab[2], self.lab[1])) % 360.0)

    def masstone(self, paper: np.ndarray | None = None) -> np.ndarray:
        """Reflectance of full coverage of this ink alone, :math:`R_p T^2`, shape ``(31,)``."""
        p = paper_white() if paper is None else np.asarray(paper, dtype=np.float64)
        return p * self.transmittance**2


def _readonly(values: Sequence[float]) -> np.ndarray:
    a = np.array(values, dtype=np.float64)
    a.setflags(write=False)
    return a


@cache
def read_ink_library(path: str) -> tuple[tuple[Ink, ...], np.ndarray]:
    """The inks and the paper reflectance of the ink library at ``path`` (read once, cached)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"ink library {p} is missing; run `python -m nsmlib.physics.halftone`")
    data = json.loads(p.read_text())
    if not np.allclose(data["wavelengths"], WAVELENGTHS):
        raise InputError(f"ink library {p} is not sampled at 400..700 nm in 10 nm steps")
    inks = tuple(
        Ink(
            name=r["name"],
            transmittance=_readonly(r["transmittance"]),
            color=r["color"],
            kind=r["kind"],
            lab=tuple(float(v) for v in r["lab"]),
        )
        for r in data["inks"]
    )
    return inks, _readonly(data["paper"]["reflectance"])


def ink_library(path: str | Path | None = None) -> tuple[Ink, ...]:
    """All inks of the library file (default :data:`INK_LIBRARY_PATH`), in library order:
    CMYK, the four spot colours, the seeded hues by hue angle, the neutrals."""
    return read_ink_library(str(path or INK_LIBRARY_PATH))[0]


def paper_white(path: str | Path | None = None) -> np.ndarray:
    """The paper's reflectance :math:`R_p(\\lambda)`, read-only ``(31,)``."""
    return read_ink_library(str(path or INK_LIBRARY_PATH))[1]


def ink_index(name: str) -> int:
    """Position of the ink called ``name`` in :func:`ink_library`."""
    for i, ink in enumerate(ink_library()):
        if ink.name == name:
            return i
    raise InputError(f"no ink called {name!r} in the library")


# ---------------------------------------------------------------------------------------------
# The forward model
# ---------------------------------------------------------------------------------------------


def _coverages(coverages: np.ndarray, k: int) -> tuple[np.ndarray, bool]:
    a = np.asarray(coverages, dtype=np.float64)
    single = a.ndim == 1
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != k:
        raise DimensionError(f"coverages must have shape (m, {k}), got {np.shape(coverages)}")
    if not np.all(np.isfinite(a)):
        raise InputError("coverages contain NaN or infinite values")
    if a.size and (a.min() < -_COVERAGE_TOLERANCE or a.max() > 1.0 + _COVERAGE_TOLERANCE):
        raise InputError(
            f"coverages must lie in [0, 1], got values in [{a.min():.6g}, {a.max():.6g}]"
        )
    return np.clip(a, 0.0, 1.0), single


def _system(transmittances: np.ndarray, paper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.atleast_2d(np.asarray(transmittances, dtype=np.float64))
    p = np.asarray(paper, dtype=np.float64)
    if t.shape[1] != p.shape[-1] or p.ndim != 1:
        raise DimensionError(
            f"transmittances {t.shape} and paper {p.shape} need the same number of wavelengths"
        )
    return t, p


def yule_nielsen_reflectance(
    coverages: np.ndarray,
    transmittances: np.ndarray,
    paper: np.ndarray,
    n: float = YULE_NIELSEN_N,
) -> np.ndarray:
    r"""Reflectance of halftone prints, factorised Yule-Nielsen spectral Neugebauer model.

    .. math::

        R^{1/n} = R_p^{1/n} \prod_i \bigl(1 - a_i + a_i T_i^{2/n}\bigr)

    Parameters
    ----------
    coverages
        ``(m, K)`` ink coverages in ``[0, 1]`` (or one design ``(K,)``).
    transmittances
        ``(K, L)`` single-pass ink transmittances.
    paper
        ``(L,)`` paper reflectance.
    n
        Yule-Nielsen exponent (``n >= 1``).

    Returns
    -------
    numpy.ndarray
        ``(m, L)`` reflectances (``(L,)`` for one design).
    """
    t, p = _system(transmittances, paper)
    a, single = _coverages(coverages, t.shape[0])
    if not n >= 1.0:
        raise InputError(f"the Yule-Nielsen n must be at least 1, got {n}")
    t_n = t ** (2.0 / n)
    root = np.broadcast_to(p ** (1.0 / n), (a.shape[0], p.size)).copy()
    for i in range(t.shape[0]):
        root *= 1.0 - a[:, i : i + 1] * (1.0 - t_n[i])
    r = root**n
    return r[0] if single else r


def neugebauer_primaries(
    transmittances: np.ndarray, paper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""All :math:`2^K` Neugebauer primaries :math:`P_S = R_p \prod_{i \in S} T_i^2`.

    Returns
    -------
    subsets : numpy.ndarray
        ``(2^K, K)`` booleans, row ``j`` is the overprint :math:`S_j`.
    primaries : numpy.ndarray
        ``(2^K, L)`` reflectances.
    """
    t, p = _system(transmittances, paper)
    k = t.shape[0]
    if k > _MAX_EXPLICIT_INKS:
        raise InputError(f"2^{k} Neugebauer primaries are too many; use at most 16 inks")
    subsets = np.array(list(itertools.product([False, True], repeat=k)), dtype=bool)
    subsets = subsets.reshape(2**k, k)
    primaries = np.empty((subsets.shape[0], p.size))
    for j, s in enumerate(subsets):
        primaries[j] = p * np.prod(t[s] ** 2, axis=0)
    return subsets, primaries


def demichel_weights(coverages: np.ndarray, subsets: np.ndarray) -> np.ndarray:
    r"""Demichel weights :math:`w_S = \prod_{i \in S} a_i \prod_{i \notin S} (1 - a_i)`.

    Parameters
    ----------
    coverages
        ``(m, K)``.
    subsets
        ``(J, K)`` booleans (see :func:`neugebauer_primaries`).

    Returns
    -------
    numpy.ndarray
        ``(m, J)``; each row sums to 1 over all :math:`2^K` subsets.
    """
    a, _ = _coverages(coverages, subsets.shape[1])
    s = np.asarray(subsets, dtype=bool)
    factors = np.where(s[None, :, :], a[:, None, :], 1.0 - a[:, None, :])
    return np.prod(factors, axis=2)


def neugebauer_reflectance(
    coverages: np.ndarray,
    transmittances: np.ndarray,
    paper: np.ndarray,
    n: float = YULE_NIELSEN_N,
) -> np.ndarray:
    r"""Reference implementation: the explicit sum over all :math:`2^K` primaries,
    :math:`R = \bigl(\sum_S w_S(a) P_S^{1/n}\bigr)^n`.  Slow; for ``K <= 16``.

    Same parameters and result as :func:`yule_nielsen_reflectance`.
    """
    t, p = _system(transmittances, paper)
    a, single = _coverages(coverages, t.shape[0])
    subsets, primaries = neugebauer_primaries(t, p)
    r = (demichel_weights(a, subsets) @ primaries ** (1.0 / n)) ** n
    return r[0] if single else r


# ---------------------------------------------------------------------------------------------
# Simulators
# ---------------------------------------------------------------------------------------------


EDGE_FRACTION = 0.3
"""Share of training designs with coverages snapped to the box's faces (see ``edges``)."""


def _sampler(
    k: int, max_active: int | None, edges: bool
) -> Callable[[int, np.random.Generator], np.ndarray]:
    """Designs for training data.

    Sparse (``max_active``): 1..``max_active`` inks, coverage ``u^(1 + active / 4)`` with
    ``u`` uniform (prints of many inks at low coverage stay light enough to matter), others
    bare; else uniform coverages.  With ``edges``, a share :data:`EDGE_FRACTION` of designs has
    each coverage snapped to 0 (probability 0.25) or to 1 (0.1): an optimiser goes to the faces
    and corners of the box (bare paper, solid inks), which uniform sampling almost never visits.
    """

    def sample(m: int, rng: np.random.Generator) -> np.ndarray:
        if max_active is None:
            x = rng.random((m, k))
        else:
            active = rng.integers(1, max_active + 1, size=m)
            ranks = np.argsort(np.argsort(rng.random((m, k)), axis=1), axis=1)
            cov = rng.random((m, k)) ** (1.0 + active[:, None] / 4.0)
            x = np.where(ranks < active[:, None], cov, 0.0)
        if edges:
            snap = rng.random((m, k))
            faced = np.where(snap < 0.25, 0.0, np.where(snap > 0.9, 1.0, x))
            if max_active is not None:
                faced = np.where(x > 0, faced, 0.0)
            pick = rng.random(m) < EDGE_FRACTION
            x[pick] = faced[pick]
        return x

    return sample


def halftone_simulator(
    inks: Sequence[str | int] | None = None,
    n: float = YULE_NIELSEN_N,
    name: str | None = None,
    max_active: int | None = None,
    edges: bool = False,
) -> Simulator:
    """A halftone simulator for a subset of the ink library.

    Parameters
    ----------
    inks
        Ink names or library indices, in input order; ``None`` for the whole library.
    n
        Yule-Nielsen exponent.
    name
        Registry name (default ``"halftone-<K>ink"``).
    max_active
        If given, :meth:`Simulator.sample` draws sparse designs: 1..``max_active`` inks, the
        others at zero.  Otherwise coverages are uniform in the box.
    edges
        Also snap a share of the samples' coverages to 0 or 1 (see :func:`_sampler`).

    Returns
    -------
    Simulator
        Inputs: coverages in ``[0, 1]^K``; output: reflectance at 400..700 nm.  ``extras`` holds
        ``inks`` (the :class:`Ink` records), ``library_indices``, ``transmittances`` ``(K, 31)``,
        ``paper`` ``(31,)``, ``n``, ``colors`` (display hex per ink) and ``reference`` (the
        explicit Neugebauer sum as a function of coverages, for ``K <= 16``).
    """
    library = ink_library()
    if inks is None:
        chosen = list(range(len(library)))
    else:
        chosen = [i if isinstance(i, int | np.integer) else ink_index(i) for i in inks]
        if any(not 0 <= i < len(library) for i in chosen):
            raise InputError(f"ink indices must lie in 0..{len(library) - 1}")
    if len(set(chosen)) != len(chosen):
        raise InputError("each ink may appear only once")
    records = [library[i] for i in chosen]
    t = np.stack([ink.transmittance for ink in records])
    t.setflags(write=False)
    paper = paper_white()
    k = len(records)

    def simulate(x: np.ndarray) -> np.ndarray:
        return yule_nielsen_reflectance(x, t, paper, n)

    def reference(x: np.ndarray) -> np.ndarray:
        return neugebauer_reflectance(x, t, paper, n)

    extras: dict = {
        "inks": records,
        "library_indices": chosen,
        "transmittances": t,
        "paper": paper,
        "n": n,
        "colors": [ink.color for ink in records],
        "reference": reference,
    }
    sampling = "uniform coverages"
    if max_active is not None or edges:
        extras["sampler"] = _sampler(k, max_active, edges)
        sampling = (
            f"sparse samples (1 to {max_active} inks, others bare)"
            if max_active is not None
            else "uniform coverages"
        )
        if edges:
            sampling += f", {EDGE_FRACTION:.0%} of them snapped to bare or solid coverages"
    return Simulator(
        name=name or f"halftone-{k}ink",
        simulate=simulate,
        input_names=[ink.name for ink in records],
        input_units=["coverage"] * k,
        lower=np.zeros(k),
        upper=np.ones(k),
        output_axis=WAVELENGTHS.copy(),
        output_axis_name="wavelength (nm)",
        output_name="reflectance",
        description=(
            f"Spectral halftone print with {k} inks ({', '.join(ink.name for ink in records[:8])}"
            f"{', ...' if k > 8 else ''}): the Yule-Nielsen modified spectral Neugebauer model "
            f"(n = {n:g}) with Demichel weights and multiplicative primaries, "
            "R^(1/n) = R_paper^(1/n) prod_i (1 - a_i + a_i T_i^(2/n)), on synthetic smooth ink "
            "transmittances and a bluish-white paper; inputs are ink area coverages in [0, 1], "
            f"the output the reflectance at 400..700 nm; {sampling} (cf. Ansari, Seidel, "
            "Babaei, Mixed Integer Neural Inverse Design, ACM TOG 2022)."
        ),
        extras=extras,
    )


def cmyk_simulator() -> Simulator:
    """The four process inks cyan, magenta, yellow, black."""
    return halftone_simulator(PROCESS_INKS, name="halftone-cmyk", edges=True)


def eight_ink_simulator() -> Simulator:
    """CMYK plus the spot colours orange, green, violet, red (the paper's 8-ink printer)."""
    return halftone_simulator(PROCESS_INKS + SPOT_INKS, name="halftone-8ink")


LIBRARY_SIZE = 44


def library_simulator() -> Simulator:
    """The paper's 44-ink library: the 8 process and spot inks, the first 31 seeded hues and the
    5 neutrals of the stored library.  Samples are sparse (1 to 12 inks per design), since uniform
    coverage of dozens of inks prints nearly black."""
    names = [ink.name for ink in ink_library()]
    hues = LIBRARY_SIZE - 8 - 5
    chosen = names[: 8 + hues] + names[-5:]
    return halftone_simulator(chosen, name="halftone-44ink", max_active=12, edges=True)


# ---------------------------------------------------------------------------------------------
# The perfect gray ramp
# ---------------------------------------------------------------------------------------------


def gray_levels(simulator: Simulator) -> tuple[float, float]:
    r"""The flat reflectance levels that bound :func:`gray_ramp`.

    The darkest print is full coverage of every ink (reflectance is non-increasing in each
    coverage) and the lightest is bare paper, so every reachable spectrum lies pointwise between
    :math:`R_{\min}` = ``simulate(upper)`` and :math:`R_p` = ``simulate(lower)``.  A flat gray
    :math:`g` satisfies that necessary condition exactly when
    :math:`\max_\lambda R_{\min}(\lambda) \le g \le \min_\lambda R_p(\lambda)`: the darkest
    reachable gray is the maximum of the darkest print's spectrum, the paper white's level the
    minimum of the paper's spectrum.

    Returns
    -------
    (float, float)
        ``(darkest, paper)`` levels.
    """
    white = np.asarray(simulator.simulate(simulator.lower[None, :]))[0]
    dark = np.asarray(simulator.simulate(simulator.upper[None, :]))[0]
    return float(dark.max()), float(white.min())


def gray_ramp(simulator: Simulator, count: int = 901) -> np.ndarray:
    """The perfect gray ramp: ``count`` flat spectra from the darkest reachable gray to the paper
    white (levels from :func:`gray_levels`, evenly spaced, increasing).

    Returns
    -------
    numpy.ndarray
        ``(count, 31)``; row ``j`` is constant.
    """
    if count < 2:
        raise InputError(f"a gray ramp needs at least 2 levels, got {count}")
    low, high = gray_levels(simulator)
    levels = np.linspace(low, high, count)
    return np.repeat(levels[:, None], simulator.output_size, axis=1)
