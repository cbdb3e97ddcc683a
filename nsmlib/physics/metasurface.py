r"""Absorptance of an all-dielectric metasurface of four cylinders: a coupled-resonance model.

The robustness experiment of "Mixed Integer Neural Inverse Design" (§4.5) inverts a network
trained on the metasurface of C. C. Nadell, B. Huang, J. M. Malof and W. J. Padilla, "Deep
learning for accelerated all-dielectric metasurface design", *Optics Express* 27, 27523 (2019):
a square unit cell holding four dielectric cylinders, eight design inputs (the height and radius
of each cylinder) and a spectrum at 300 frequencies.  Nadell et al. computed their spectra with a
full-wave solver.  This module is a **resonance model standing in for that solve**: a
full-wave RCWA solve of the cell needs about 220 Fourier harmonics to come within 0.02-0.04 in
reflectance of a 437-harmonic solve, 3.6-4 s per frequency on one core (nannos, inkstone), so a
training set of 2000-5000 designs at 300 frequencies would take 12 to 35 days on two cores
(``benchmarks/results/metasurface-solvers-2026-12-15.md``), while this model computes 10 000
spectra in under a second.  Its resonance frequencies, widths and couplings are estimates, not
a fit to full-wave spectra.

Geometry and material
---------------------
The design is :math:`x = (h_1, h_2, h_3, h_4, r_1, r_2, r_3, r_4)` in µm, each
:math:`h_j \in [30, 52]` and :math:`r_j \in [42, 52]` (the geometry bounds in public code for the
dataset of Nadell et al.; the pitch and the material below are this model's choices).
Cylinder :math:`j` stands at the centre of one quarter of the square supercell,
:math:`(\tfrac12, \tfrac12) a`, :math:`(\tfrac32, \tfrac12) a`, :math:`(\tfrac12, \tfrac32) a`,
:math:`(\tfrac32, \tfrac32) a` for :math:`j = 1..4`, pitch
:math:`a = 120` µm (supercell period :math:`P = 2a`), in air, no substrate.  The material is a
lossy silicon-like dielectric, :math:`\varepsilon = 11.7 + 0.3i`, :math:`n = \sqrt{11.7}`.
The wave is x-polarised and incident along the cylinders' axes.  The output is the absorptance
:math:`A(f)` at 300 frequencies, 0.8-1.5 THz.

Resonances of one cylinder
--------------------------
Each cylinder supports an in-plane electric dipole (ED) and an in-plane magnetic dipole (MD)
resonance, the lowest Mie-like modes of a dielectric cylinder.  Their frequencies follow a
cavity estimate with effective lengths :math:`h + \ell` and :math:`r + \ell` (the field leaks
:math:`\ell = 8` µm out of the cylinder), with :math:`c = 299.792458` µm THz:

.. math::

    f^\mathrm{MD}_j = \frac{c}{2\pi n}
        \sqrt{\left(\frac{\pi}{h_j + \ell}\right)^2 + \left(\frac{\chi_M}{r_j + \ell}\right)^2},
    \qquad
    f^\mathrm{ED}_j = \frac{c}{2\pi n}
        \sqrt{\left(\frac{\chi_E}{r_j + \ell}\right)^2
              + \zeta \left(\frac{\pi}{h_j + \ell}\right)^2},

:math:`\chi_M = 1.841`, :math:`\chi_E = 4.6`, :math:`\zeta = 1/4`: the MD's circulating field
has a half wavelength across the height and across the diameter, so it tunes with both; the
ED's field is nearly uniform along the axis, so it tunes mostly with the radius.  Over the box
the MD lies at 0.85-1.26 THz and the ED at 1.13-1.41 THz; the two cross where cylinders are
short and wide (the ED-MD degeneracy that makes all-dielectric absorbers near perfect).

Widths: the radiative rate (half width at half maximum, in THz) of a cylinder's mode in the
supercell grows with its volume :math:`V_j = \pi r_j^2 h_j` (the dipole strength) and
frequency,

.. math::

    \gamma^{r}_{X,j} = \frac{g_X}{4} \frac{V_j}{V_0} \frac{f_{X,j}}{f_0} f_{X,j},
    \qquad g_\mathrm{MD} = 0.03,\ g_\mathrm{ED} = 0.06,

with :math:`V_0 = \pi\,47^2\,41` µm³, :math:`f_0 = 1.15` THz; the factor :math:`1/4` makes
:math:`g_X f` the width of the bright mode of four identical cylinders.  The material loss rate
at frequency :math:`f` is :math:`\gamma^a_X(f) = F_X \frac{\varepsilon''}{2 \varepsilon'} f`,
with :math:`F_\mathrm{MD} = 0.85` and :math:`F_\mathrm{ED} = 0.6` the fractions of the mode's
electric energy inside the dielectric.

Coupling
--------
Neighbouring cylinders couple weakly through their near fields, like point dipoles: with the
dipoles along x (ED) or y (MD) and the images of the periodic supercell,

.. math::

    \kappa^X_{jk} = -\eta \sqrt{f_{X,j} f_{X,k}} \frac{\sqrt{V_j V_k}}{a^3} G^X_{jk},
    \qquad
    G^X_{jk} = \sum_\text{images} \frac{3 \cos^2\theta - 1}{(d / a)^3},

:math:`\eta = 0.01`, :math:`\theta` the angle between the dipole and the separation :math:`d`,
summed over the nearest images (:math:`G = 4` end to end, :math:`-2` side by side,
:math:`0.707` diagonal).  This shifts and splits the resonances by up to about 0.01 THz.

Response (temporal coupled-mode theory)
---------------------------------------
The mirror plane through the cylinders' mid-height splits the two ports (above, below) into an
even channel, to which the four ED modes couple, and an odd one, for the four MD modes; the
background (air) has :math:`r = 0`, :math:`t = 1`.  For each channel :math:`X`, with the
couplings :math:`w_j = \sqrt{2 \gamma^r_{X,j}}` and the eigen-decomposition
:math:`\operatorname{diag}(f_X) + \kappa^X = U \operatorname{diag}(\mu) U^\mathsf{T}`
(real symmetric),

.. math::

    q_X(f) = w^\mathsf{T} \left(f - \operatorname{diag}(f_X) - \kappa^X
             + i \gamma^a_X(f)\right)^{-1} w
           = \sum_k \frac{c_k}{f - \mu_k + i \gamma^a_X(f)},
    \qquad c_k = \left(\sum_j w_j U_{jk}\right)^2,

and the channel's reflection is the Cayley transform of the coupled-Lorentzian sum (the
multimode coupled-mode result with radiative coupling :math:`-\tfrac{i}{2} w w^\mathsf{T}`,
which mixes all modes of a channel):

.. math::

    S_E = \frac{1 - i q_E / 2}{1 + i q_E / 2}, \quad
    S_M = -\frac{1 - i q_M / 2}{1 + i q_M / 2}, \quad
    r = \frac{S_E + S_M}{2}, \quad t = \frac{S_E - S_M}{2}.

For one isolated mode this is the Lorentzian
:math:`r = \mp \gamma^r / (\gamma^r + \gamma^a - i (f - f_j))` (minus for an ED, plus for an
MD).  Energy is conserved by
construction: with :math:`b_X = -\operatorname{Im} q_X
= \sum_k c_k \gamma^a_X / |f - \mu_k + i \gamma^a_X|^2 \ge 0`,

.. math::

    A = 1 - |r|^2 - |t|^2 = \tfrac12 (a_E + a_M),
    \qquad a_X = 1 - |S_X|^2 = \frac{2 b_X}{|1 + i q_X / 2|^2} \in [0, 1].

One mode absorbs at most 1/2 (critical coupling, :math:`\gamma^r = \gamma^a`); an ED and an MD
at the same frequency can absorb everything.  Identical cylinders have one bright mode per
channel and three dark ones; unequal cylinders brighten the dark modes into narrow peaks.

Not modelled: diffraction (the supercell diffracts above :math:`c / P \approx 1.25` THz, where a
full-wave spectrum shows Rayleigh anomalies), higher multipoles, cross-polarisation, and the
dispersion of :math:`\varepsilon`.
"""

from __future__ import annotations

import numpy as np

from nsmlib.physics import Simulator, nonnegative_designs

C_UM_THZ = 299.792458
"""Speed of light in µm THz."""

FREQUENCIES = np.linspace(0.8, 1.5, 300)
"""The output axis: 300 frequencies in THz, 0.8-1.5 THz."""

N_CYLINDERS = 4
H_BOUNDS = (30.0, 52.0)
"""Height range of each cylinder, µm."""
R_BOUNDS = (42.0, 52.0)
"""Radius range of each cylinder, µm."""

PITCH = 120.0
"""Distance between neighbouring cylinders, µm (supercell period ``2 * PITCH``)."""
EPSILON = 11.7 + 0.3j
"""Relative permittivity of the cylinders."""
N_INDEX = float(np.sqrt(EPSILON.real))

LEAK = 8.0
"""Effective field leakage length :math:`\\ell` added to height and radius, µm."""
CHI_MD, CHI_ED, ZETA_ED = 1.841, 4.6, 0.25
G_MD, G_ED = 0.03, 0.06
"""Radiative widths of the bright mode of four identical reference cylinders, per frequency."""
F_MD, F_ED = 0.85, 0.6
"""Fractions of the modes' electric energy inside the dielectric."""
ETA = 0.01
"""Strength of the near-field coupling between neighbouring cylinders."""
V_REF = float(np.pi * 47.0**2 * 41.0)
F_REF = 1.15

CENTRES = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [1.5, 1.5]]) * PITCH
"""Cylinder centres in the supercell, µm (cylinder 1 first)."""


def _dipole_sums(axis: int) -> np.ndarray:
    r"""``(4, 4)`` :math:`G_{jk}`: nearest-image sums of :math:`(3\cos^2\theta - 1)/(d/a)^3` for
    dipoles along ``axis`` (0: x, 1: y) in the periodic supercell (zero diagonal)."""
    period = 2.0 * PITCH
    g = np.zeros((N_CYLINDERS, N_CYLINDERS))
    shifts = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=float) * period
    for j in range(N_CYLINDERS):
        for k in range(N_CYLINDERS):
            if j == k:
                continue
            d = CENTRES[k] + shifts - CENTRES[j]
            dist = np.hypot(d[:, 0], d[:, 1])
            near = dist <= np.sqrt(2.0) * PITCH + 1e-9
            cos2 = (d[near, axis] / dist[near]) ** 2
            g[j, k] = np.sum((3.0 * cos2 - 1.0) / (dist[near] / PITCH) ** 3)
    return g


G_ED_SUMS = _dipole_sums(0)
"""Dipole sums of the ED modes (dipoles along x, the incident field)."""
G_MD_SUMS = _dipole_sums(1)
"""Dipole sums of the MD modes (dipoles along y, the incident magnetic field)."""


def _split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = nonnegative_designs(x, 2 * N_CYLINDERS, "cylinder heights and radii")
    return x[:, :N_CYLINDERS], x[:, N_CYLINDERS:]


def resonances(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Uncoupled ED and MD resonance frequencies of each cylinder, in THz.

    Parameters
    ----------
    x
        ``(m, 8)`` (or ``(8,)``) designs :math:`(h_1..h_4, r_1..r_4)` in µm.

    Returns
    -------
    f_ed, f_md
        ``(m, 4)`` each: :math:`f^\mathrm{ED}_j` and :math:`f^\mathrm{MD}_j` of the module's
        cavity estimate.
    """
    h, r = _split(x)
    scale = C_UM_THZ / (2.0 * np.pi * N_INDEX)
    axial = (np.pi / (h + LEAK)) ** 2
    f_md = scale * np.sqrt(axial + (CHI_MD / (r + LEAK)) ** 2)
    f_ed = scale * np.sqrt((CHI_ED / (r + LEAK)) ** 2 + ZETA_ED * axial)
    return f_ed, f_md


def _channel(
    f_modes: np.ndarray,
    volume: np.ndarray,
    g_rad: float,
    fill: float,
    sums: np.ndarray,
    freqs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``q`` and ``b = -Im q`` of one channel, ``(m, K)`` each (see the module docstring)."""
    gamma_r = 0.25 * g_rad * (volume / V_REF) * (f_modes / F_REF) * f_modes
    w = np.sqrt(2.0 * gamma_r)
    kappa = (
        -ETA
        * np.sqrt(f_modes[:, :, None] * f_modes[:, None, :])
        * np.sqrt(volume[:, :, None] * volume[:, None, :])
        / PITCH**3
        * sums[None]
    )
    h = kappa + f_modes[:, :, None] * np.eye(N_CYLINDERS)[None]
    mu, u = np.linalg.eigh(h)
    c = np.einsum("mj,mjk->mk", w, u) ** 2
    gamma_a = fill * EPSILON.imag / (2.0 * EPSILON.real) * freqs
    q = np.zeros((len(f_modes), len(freqs)), dtype=complex)
    for k in range(N_CYLINDERS):
        q += c[:, k : k + 1] / (freqs - mu[:, k : k + 1] + 1j * gamma_a)
    b = np.maximum(-q.imag, 0.0)  # a sum of terms c_k gamma_a / |...|^2 >= 0
    return q, b


def _response(
    x: np.ndarray, frequencies: np.ndarray, chunk: int, with_rt: bool
) -> dict[str, np.ndarray]:
    h, r = _split(x)
    freqs = np.asarray(frequencies, dtype=float)
    f_ed, f_md = resonances(np.concatenate([h, r], axis=1))
    volume = np.pi * r**2 * h
    m, k = len(h), len(freqs)
    out = {key: np.empty((m, k)) for key in (("R", "T", "A") if with_rt else ("A",))}
    for s in range(0, m, chunk):
        sl = slice(s, s + chunk)
        q_e, b_e = _channel(f_ed[sl], volume[sl], G_ED, F_ED, G_ED_SUMS, freqs)
        q_m, b_m = _channel(f_md[sl], volume[sl], G_MD, F_MD, G_MD_SUMS, freqs)
        den_e = 1.0 + 0.5j * q_e
        den_m = 1.0 + 0.5j * q_m
        a = b_e / (den_e.real**2 + den_e.imag**2) + b_m / (den_m.real**2 + den_m.imag**2)
        out["A"][sl] = np.clip(a, 0.0, 1.0)  # (a_E + a_M) / 2
        if with_rt:
            s_e = (1.0 - 0.5j * q_e) / den_e
            s_m = -(1.0 - 0.5j * q_m) / den_m
            out["R"][sl] = np.abs(0.5 * (s_e + s_m)) ** 2
            out["T"][sl] = np.abs(0.5 * (s_e - s_m)) ** 2
    return out


def spectra(
    x: np.ndarray, frequencies: np.ndarray = FREQUENCIES, chunk: int = 2048
) -> dict[str, np.ndarray]:
    r"""Reflectance, transmittance and absorptance of designs.

    Parameters
    ----------
    x
        ``(m, 8)`` (or ``(8,)``) designs :math:`(h_1..h_4, r_1..r_4)` in µm (nonnegative; values
        outside the box are evaluated too).
    frequencies
        ``(K,)`` frequencies in THz.
    chunk
        Designs per batch (bounds the memory, about ``chunk * K * 100`` bytes).

    Returns
    -------
    dict
        ``"R"``, ``"T"``, ``"A"``: ``(m, K)`` float64 :math:`|r|^2`, :math:`|t|^2` and
        :math:`A = 1 - |r|^2 - |t|^2`, each in [0, 1].
    """
    return _response(x, frequencies, chunk, with_rt=True)


def simulate(x: np.ndarray) -> np.ndarray:
    r"""Absorptance spectra of designs.

    Parameters
    ----------
    x
        ``(m, 8)`` (or ``(8,)``) designs :math:`(h_1..h_4, r_1..r_4)` in µm.

    Returns
    -------
    numpy.ndarray
        ``(m, 300)`` float64 :math:`A(f)` at :data:`FREQUENCIES`, in [0, 1].
    """
    return _response(x, FREQUENCIES, 2048, with_rt=False)["A"]


def simulator() -> Simulator:
    """The registry's ``metasurface-4cyl``: four dielectric cylinders, absorptance 0.8-1.5 THz."""
    lower = np.array([H_BOUNDS[0]] * N_CYLINDERS + [R_BOUNDS[0]] * N_CYLINDERS)
    upper = np.array([H_BOUNDS[1]] * N_CYLINDERS + [R_BOUNDS[1]] * N_CYLINDERS)
    return Simulator(
        name="metasurface-4cyl",
        simulate=simulate,
        input_names=[f"height {j + 1}" for j in range(N_CYLINDERS)]
        + [f"radius {j + 1}" for j in range(N_CYLINDERS)],
        input_units=["um"] * (2 * N_CYLINDERS),
        lower=lower,
        upper=upper,
        output_axis=FREQUENCIES.copy(),
        output_axis_name="frequency (THz)",
        output_name="absorptance",
        description=(
            "Absorptance at 300 frequencies (0.8-1.5 THz) of an all-dielectric metasurface whose "
            "square unit cell holds four lossy dielectric cylinders (eps = 11.7 + 0.3i, pitch "
            "120 um, in air), designed by each cylinder's height (30-52 um) and radius (42-52 um), "
            "after Nadell, Huang, Malof and Padilla, Optics Express 27, 27523 (2019). This is a "
            "resonance model standing in for a full-wave (RCWA) solve: electric- and "
            "magnetic-dipole resonances of each cylinder, weakly coupled, combined by temporal "
            "coupled-mode theory (energy-conserving). It stands in because an RCWA solve of the "
            "cell (nannos, inkstone) needs about 220 harmonics, 3.6-4 s per frequency on one core, "
            "to come within 0.02-0.04 of a 437-harmonic solve: about 300 hours on 2 cores for "
            "2000 designs at 300 frequencies."
        ),
        extras={
            "frequencies_thz": FREQUENCIES.copy(),
            "epsilon": EPSILON,
            "pitch_um": PITCH,
            "spectra": spectra,
            "resonances": resonances,
        },
    )
