r"""Scattering cross-section of a four-layer nanosphere (the paper's nano-photonics experiment).

Ansari, Seidel and Babaei (ACM TOG 2022) invert a network that predicts the scattering spectrum
of a multilayer nanoparticle after Peurifoy et al., "Nanophotonic particle simulation and inverse
design using artificial neural networks", *Science Advances* 4, eaar4206 (2018): a silica core
with alternating titanium-dioxide / silica shells, four layers here, each
:math:`t_j \in [0, 70]` nm thick (the paper's integer experiment puts them on a 10 nm grid).

Geometry and materials
----------------------
The design is :math:`x = (t_1, t_2, t_3, t_4)` in nm, the core first.  Layer :math:`j` occupies
:math:`r_{j-1} < r < r_j` with :math:`r_j = \sum_{i \le j} t_i` and :math:`r_0 = 0`; materials
alternate as in Peurifoy's generator, core silica:

.. math::

    \text{SiO}_2,\ \text{TiO}_2,\ \text{SiO}_2,\ \text{TiO}_2 \quad \text{(inside out)},

embedded in water.  The index models are Peurifoy's (all lossless, so
:math:`\sigma_\mathrm{abs} = 0` and extinction equals scattering):

* silica, **constant**: :math:`\varepsilon = 2.04`, :math:`n = \sqrt{2.04} \approx 1.4283`;
* titanium dioxide (rutile, ordinary ray), **dispersive**, the one-term Sellmeier fit of
  J. R. DeVore, "Refractive indices of rutile and sphalerite", *J. Opt. Soc. Am.* 41, 416
  (1951), with :math:`\lambda` in micrometres:

  .. math::

      n_\mathrm{TiO_2}^2(\lambda) = 5.913 + \frac{0.2441}{\lambda^2 - 0.0803},

  which gives :math:`n \approx 3.00` at 400 nm and :math:`2.52` at 800 nm;
* host water, **constant**: :math:`\varepsilon = 1.77`, :math:`n_h = \sqrt{1.77} \approx 1.3304`.

Mie theory
----------
With the host wavenumber :math:`k = 2\pi n_h / \lambda`, size parameters :math:`x_j = k r_j` and
relative indices :math:`m_j = n_j / n_h`, the multilayer Mie coefficients :math:`a_\ell, b_\ell`
(computed by ``scattnlay``, O. Peña and U. Pal, *Comput. Phys. Commun.* 180, 2348 (2009); the
recursive algorithm of W. Yang, *Appl. Opt.* 42, 1710 (2003)) give

.. math::

    Q_\mathrm{sca} = \frac{2}{x_L^2} \sum_{\ell \ge 1} (2\ell + 1)
        \left(|a_\ell|^2 + |b_\ell|^2\right),
    \qquad
    \sigma_\mathrm{sca} = Q_\mathrm{sca}\, \pi r_L^2 .

Layers of zero thickness are removed before the call (the limit :math:`t_j \to 0` is
continuous); a particle with no layer left has :math:`\sigma_\mathrm{sca} = 0`.

Output
------
:math:`\sigma_\mathrm{sca}(\lambda)` at 201 wavelengths, 400-800 nm in 2 nm steps (Peurifoy's
range; the paper's networks have 201 outputs), in units of :data:`UNIT_NM2` =
:math:`10^5\ \mathrm{nm}^2` (0.1 µm²), so that spectra of designs in the box are of order one
(median about 1.7 over uniform designs, at most about 12, for the largest particle, 280 nm in
radius).  Peurifoy's data are :math:`Q_\mathrm{sca}` (normalised by :math:`\pi r_L^2`);
:func:`cross_section` with ``normalised=True`` returns that instead.

Cost: about 7-12 ms per design on one core (``scattnlay`` runs once per wavelength, 201 times);
20 000 training designs take three to four minutes, or less with :func:`simulate`'s ``client``.
"""

from __future__ import annotations

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.physics import Simulator, nonnegative_designs

WAVELENGTHS = np.linspace(400.0, 800.0, 201)
"""The output axis: 201 vacuum wavelengths in nm, 400-800 nm in 2 nm steps."""

N_LAYERS = 4
T_MAX = 70.0
"""Upper bound of each layer's thickness in nm (the lower bound is 0)."""
GRID_STEP = 10.0
"""The paper's integer grid of thicknesses in nm."""

EPS_SIO2 = 2.04
EPS_WATER = 1.77
N_SIO2 = float(np.sqrt(EPS_SIO2))
N_WATER = float(np.sqrt(EPS_WATER))
N_HOST = N_WATER
"""Refractive index of the host medium (water)."""

MATERIALS = ("SiO2", "TiO2", "SiO2", "TiO2")
"""The layers' materials, core first."""

UNIT_NM2 = 1.0e5
"""The output unit: ``simulate`` returns cross-sections in multiples of 1e5 nm^2."""


def n_sio2(wavelength_nm: np.ndarray | float) -> np.ndarray:
    """Refractive index of silica: constant, :math:`\\sqrt{2.04}` (Peurifoy et al. 2018).

    Parameters
    ----------
    wavelength_nm
        Vacuum wavelengths in nm (only their shape matters).

    Returns
    -------
    numpy.ndarray
        Real indices, the shape of ``wavelength_nm``.
    """
    return np.full(np.shape(wavelength_nm), N_SIO2)


def n_tio2(wavelength_nm: np.ndarray | float) -> np.ndarray:
    """Refractive index of rutile TiO2 (ordinary ray), DeVore's (1951) Sellmeier fit.

    :math:`n^2 = 5.913 + 0.2441 / (\\lambda^2 - 0.0803)` with :math:`\\lambda` in µm; lossless.

    Parameters
    ----------
    wavelength_nm
        Vacuum wavelengths in nm (the fit is for about 430-1500 nm; 400 nm is a mild
        extrapolation, as in Peurifoy's data).

    Returns
    -------
    numpy.ndarray
        Real indices, the shape of ``wavelength_nm``.
    """
    lam = np.asarray(wavelength_nm, dtype=float) / 1000.0
    return np.sqrt(5.913 + 0.2441 / (lam * lam - 0.0803))


_INDEX_MODELS = {"SiO2": n_sio2, "TiO2": n_tio2}


def layer_indices(
    wavelengths: np.ndarray = WAVELENGTHS, materials: tuple[str, ...] = MATERIALS
) -> np.ndarray:
    """Absolute refractive indices of the layers at each wavelength.

    Parameters
    ----------
    wavelengths
        ``(K,)`` vacuum wavelengths in nm.
    materials
        Material names, core first; each ``"SiO2"`` or ``"TiO2"``.

    Returns
    -------
    numpy.ndarray
        ``(K, L)`` complex indices.
    """
    wl = np.asarray(wavelengths, dtype=float)
    cols = []
    for name in materials:
        model = _INDEX_MODELS.get(name)
        if model is None:
            raise InputError(f"no index model for material {name!r}; know {sorted(_INDEX_MODELS)}")
        cols.append(model(wl))
    return np.stack(cols, axis=1).astype(complex)


def cross_section(
    thicknesses: np.ndarray,
    wavelengths: np.ndarray = WAVELENGTHS,
    indices: np.ndarray | None = None,
    n_host: float = N_HOST,
    normalised: bool = False,
) -> np.ndarray:
    """Scattering cross-section of one multilayer sphere, in nm^2.

    Parameters
    ----------
    thicknesses
        ``(L,)`` layer thicknesses in nm, core first; zeros are removed, negatives refused.
    wavelengths
        ``(K,)`` vacuum wavelengths in nm.
    indices
        ``(K, L)`` (or ``(L,)``, the same at every wavelength) absolute complex refractive indices
        of the layers; default :func:`layer_indices` for ``L = 4`` (silica/titania alternating).
    n_host
        Real refractive index of the host medium.
    normalised
        Return the efficiency :math:`Q_\\mathrm{sca} = \\sigma_\\mathrm{sca} / \\pi r_L^2`
        (0 for an empty particle) instead of the cross-section.

    Returns
    -------
    numpy.ndarray
        ``(K,)`` :math:`\\sigma_\\mathrm{sca}` in nm^2 (or :math:`Q_\\mathrm{sca}`).
    """
    from scattnlay import scattnlay

    t = np.asarray(thicknesses, dtype=float)
    wl = np.asarray(wavelengths, dtype=float)
    if t.ndim != 1:
        raise DimensionError(f"thicknesses must be one design, a 1-D vector; got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise InputError(f"layer thicknesses must be finite; got {t.tolist()}")
    if np.any(t < 0.0):
        raise InputError(f"layer thicknesses must be nonnegative; got {t.tolist()} nm")
    if indices is None:
        if len(t) != N_LAYERS:
            raise DimensionError(f"give indices for {len(t)} layers (defaults are for {N_LAYERS})")
        indices = layer_indices(wl)
    m = np.asarray(indices, dtype=complex)
    if m.ndim == 1:
        m = np.broadcast_to(m, (len(wl), len(m)))
    if m.shape != (len(wl), len(t)):
        raise DimensionError(f"indices must have shape {(len(wl), len(t))}; got {m.shape}")
    keep = t > 0.0
    if not np.any(keep):
        return np.zeros(len(wl))
    radii = np.cumsum(t[keep])
    k = 2.0 * np.pi * n_host / wl
    x = k[:, None] * radii[None, :]
    rel = np.ascontiguousarray(m[:, keep] / n_host)
    qsca = np.asarray(scattnlay(x, rel)[2], dtype=float)
    if normalised:
        return qsca
    return qsca * np.pi * radii[-1] ** 2


def _simulate_serial(x: np.ndarray) -> np.ndarray:
    indices = layer_indices(WAVELENGTHS)
    out = np.empty((len(x), len(WAVELENGTHS)))
    for i, design in enumerate(x):
        out[i] = cross_section(design, WAVELENGTHS, indices) / UNIT_NM2
    return out


def simulate(x: np.ndarray, client=None) -> np.ndarray:
    """Cross-section spectra of designs, in units of 1e5 nm^2.

    Parameters
    ----------
    x
        ``(m, 4)`` (or ``(4,)``) layer thicknesses in nm, core first, each in [0, 70] (values
        outside the box are simulated too, negatives are refused).
    client
        A :class:`distributed.Client`: chunks of designs become tasks on its workers
        (``None``: simulated here).

    Returns
    -------
    numpy.ndarray
        ``(m, 201)`` float64 :math:`\\sigma_\\mathrm{sca}` at :data:`WAVELENGTHS`, divided by
        :data:`UNIT_NM2`.
    """
    x = nonnegative_designs(x, N_LAYERS, "layer thicknesses")
    if client is None or len(x) < 2:
        return _simulate_serial(x)
    from nsmlib.tasks import run_tasks

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    chunks = np.array_split(x, min(len(x), 4 * workers))
    parts: list = [None] * len(chunks)
    for i, part in run_tasks(_simulate_serial, chunks, client):
        parts[i] = part
    return np.concatenate(parts, axis=0)


def targets(
    simulator: Simulator | None = None, count: int = 16, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Held-out target spectra: designs off the 10 nm grid and their simulated spectra.

    Every thickness is :math:`10 a + u` with :math:`a \\in \\{0, \\dots, 6\\}` and
    :math:`u \\in [2, 8]` nm uniform, so it lies at least 2 nm from the grid (the paper inverts 16
    such targets with grid-constrained designs).  The stream is distinct from
    :meth:`Simulator.sample`'s for the same seed.

    Parameters
    ----------
    simulator
        The simulator (default :func:`simulator`); its ``simulate`` makes the spectra.
    count
        How many targets.
    seed
        Seed of the designs.

    Returns
    -------
    designs, spectra
        ``(count, 4)`` thicknesses in nm and ``(count, 201)`` spectra in the simulator's units.
    """
    sim = simulator if simulator is not None else _factory()
    rng = np.random.default_rng([seed, 0x7A46E7])
    base = rng.integers(0, 7, size=(count, sim.input_size)) * GRID_STEP
    designs = base + 2.0 + 6.0 * rng.random((count, sim.input_size))
    return designs, sim.simulate(designs)


def simulator() -> Simulator:
    """The registry's ``nanosphere-4shell``: four SiO2/TiO2 layers in water, 201 wavelengths."""
    return Simulator(
        name="nanosphere-4shell",
        simulate=simulate,
        input_names=["core (SiO2)", "shell 1 (TiO2)", "shell 2 (SiO2)", "shell 3 (TiO2)"],
        input_units=["nm"] * N_LAYERS,
        lower=np.zeros(N_LAYERS),
        upper=np.full(N_LAYERS, T_MAX),
        output_axis=WAVELENGTHS.copy(),
        output_axis_name="wavelength (nm)",
        output_name="scattering cross-section (1e5 nm^2)",
        description=(
            "Mie scattering cross-section of a silica core with alternating TiO2/SiO2/TiO2 "
            "shells in water (Peurifoy et al., Sci. Adv. 2018; the nano-photonics experiment of "
            "Ansari et al., ACM TOG 2022), each layer 0-70 nm thick, at 201 wavelengths "
            "400-800 nm; silica n = 1.428 and water n = 1.330 constant, TiO2 from DeVore's "
            "Sellmeier fit; computed with scattnlay."
        ),
        constraints={"grid_step": GRID_STEP},
        extras={
            "materials": list(MATERIALS),
            "host": "water",
            "n_host": N_HOST,
            "index_models": {
                "SiO2": "constant, eps = 2.04 (n = 1.4283)",
                "TiO2": "dispersive, n^2 = 5.913 + 0.2441 / (lambda_um^2 - 0.0803) (DeVore 1951)",
                "water": "constant, eps = 1.77 (n = 1.3304)",
            },
            "unit_nm2": UNIT_NM2,
            "cross_section": cross_section,
            "layer_indices": layer_indices,
            "targets": targets,
        },
    )


_factory = simulator
