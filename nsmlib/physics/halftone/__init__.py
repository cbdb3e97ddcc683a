r"""Spectral halftone printing: the Yule-Nielsen modified spectral Neugebauer model.

A print is described by the area coverages :math:`a \in [0, 1]^K` of :math:`K` inks, halftoned
independently on top of each other on a paper of reflectance :math:`R_p(\lambda)`.  The output is
the reflectance spectrum at the 31 wavelengths :math:`\lambda = 400, 410, \dots, 700` nm.  With
Demichel weights over the :math:`2^K` Neugebauer primaries (multiplicative inks of single-pass
transmittance :math:`T_i`) and Yule-Nielsen averaging in the :math:`1/n` power domain, the model
factorises exactly:

.. math::

    R(\lambda)^{1/n} = R_p(\lambda)^{1/n} \prod_{i=1}^{K}
        \bigl(1 - a_i + a_i\, T_i(\lambda)^{2/n}\bigr), \qquad n = 2 .

The package has three parts; every public name is importable from here.

* :mod:`nsmlib.physics.halftone.model`: the model (its derivation, the factorised and the
  explicit :math:`2^K`-term forms), the ink records read from the library file
  ``nsmlib/physics/data/inks.json`` (:class:`Ink`, :func:`ink_library`, :func:`paper_white`),
  the registered simulators ``halftone-cmyk``, ``halftone-8ink`` and ``halftone-44ink``, and
  :func:`gray_ramp`, the paper's perfect gray ramp (flat spectra from the darkest reachable gray
  to the paper white).
* :mod:`nsmlib.physics.halftone.painting`: :func:`synthetic_painting`, a seeded spectral image
  painted with exactly two library inks, and :func:`sample_targets`, pixels drawn from it.
* :mod:`nsmlib.physics.halftone.inks`: the seeded generator of the library file (49 synthetic
  inks, smooth sums of absorption bands in optical density, and a bluish-white paper); run
  ``python -m nsmlib.physics.halftone`` to rewrite it.
"""

from nsmlib.physics.halftone.inks import (
    LIBRARY_SEED,
    generate_ink_library,
    ink_library_text,
    write_ink_library,
)
from nsmlib.physics.halftone.model import (
    EDGE_FRACTION,
    INK_LIBRARY_PATH,
    LIBRARY_SIZE,
    PROCESS_INKS,
    SPOT_INKS,
    WAVELENGTHS,
    YULE_NIELSEN_N,
    Ink,
    cmyk_simulator,
    demichel_weights,
    eight_ink_simulator,
    gray_levels,
    gray_ramp,
    halftone_simulator,
    ink_index,
    ink_library,
    library_simulator,
    neugebauer_primaries,
    neugebauer_reflectance,
    paper_white,
    read_ink_library,
    yule_nielsen_reflectance,
)
from nsmlib.physics.halftone.painting import Painting, sample_targets, synthetic_painting

__all__ = [
    "EDGE_FRACTION",
    "INK_LIBRARY_PATH",
    "LIBRARY_SEED",
    "LIBRARY_SIZE",
    "PROCESS_INKS",
    "SPOT_INKS",
    "WAVELENGTHS",
    "YULE_NIELSEN_N",
    "Ink",
    "Painting",
    "cmyk_simulator",
    "demichel_weights",
    "eight_ink_simulator",
    "generate_ink_library",
    "gray_levels",
    "gray_ramp",
    "halftone_simulator",
    "ink_index",
    "ink_library",
    "ink_library_text",
    "library_simulator",
    "neugebauer_primaries",
    "neugebauer_reflectance",
    "paper_white",
    "read_ink_library",
    "sample_targets",
    "synthetic_painting",
    "write_ink_library",
    "yule_nielsen_reflectance",
]
