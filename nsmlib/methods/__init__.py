"""Solve methods, in a registry: :data:`METHODS` (a :class:`nsmlib.registry.Registry`) maps a
name to a callable ``method(problem, options) -> InversionResult``, with a menu label and a
one-line description that the command line, the apps and the README show.

========================  ====================================================================
``milp``                  HiGHS on the exact big-M MILP (:mod:`nsmlib.methods.milp`)
``bab``                   nsmlib's input-splitting branch-and-bound (:mod:`nsmlib.methods.bab`)
``enumeration``           every grid point of a fully discrete space
                          (:mod:`nsmlib.methods.enumeration`)
``decomposition``         material selection (``select=D``) subset by subset: batched CROWN
                          bounds of every subset, then the branch-and-bound on the subsets
                          they cannot prune, here or on the Dask client of
                          ``SolveOptions(client=...)`` (:mod:`nsmlib.methods.decomposition`)
``auto``                  the rule of :mod:`nsmlib.methods.auto`: enumeration, the
                          decomposition (selection with at most
                          :data:`DECOMPOSITION_MAX_SUBSETS` subsets of at most
                          :data:`BAB_MAX_INPUTS` free inputs, no Pyomo model, no hybrid), the
                          branch-and-bound portfolio, or the MILP
========================  ====================================================================

``problem`` is an :class:`nsmlib.InverseProblem`, ``options`` a :class:`SolveOptions`; an
optional third argument, a :class:`SolveClock`, lets one method run another on the same clock
and trace.  :class:`nsmlib.InverseProblem` takes ``methods={name: callable}`` to add or replace
entries (a copy: :data:`METHODS` is untouched).  An entry added to :data:`METHODS` itself
(``METHODS.add(name, fn, label, description)`` or ``@METHODS.register(...)``) is a choice of
``nsmlib invert --method`` with no other edit.  The hybrid's adjoint process is
:mod:`nsmlib.methods.hybrid`; the background run that the apps use is :mod:`nsmlib.methods.run`.
"""

from __future__ import annotations

from collections.abc import Callable

from nsmlib.methods.auto import (
    BAB_MAX_INPUTS,
    BAB_SHARE,
    STALL_SECONDS,
    STALL_SHARE,
    choose,
    solve_auto,
)
from nsmlib.methods.bab import solve_bab
from nsmlib.methods.decomposition import DECOMPOSITION_MAX_SUBSETS, solve_decomposition
from nsmlib.methods.enumeration import solve_enumeration
from nsmlib.methods.milp import solve_milp
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.registry import Registry

Method = Callable[..., "object"]

METHODS: Registry = Registry("solve method")
"""The solve methods: name -> ``method(problem, options[, clock]) -> InversionResult``, each
with a menu label and a one-line description."""
METHODS.add(
    "auto",
    solve_auto,
    "auto",
    "the rule of nsmlib.methods.auto: enumeration, the decomposition, the branch-and-bound "
    "portfolio or the MILP, by size (the default)",
)
METHODS.add(
    "milp",
    solve_milp,
    "MILP (HiGHS)",
    "HiGHS on the exact big-M MILP, from a gradient start, its answers polished",
)
METHODS.add(
    "bab",
    solve_bab,
    "branch-and-bound",
    "nsmlib's branch-and-bound on input boxes (CROWN bounds), for few free inputs",
)
METHODS.add(
    "enumeration",
    solve_enumeration,
    "enumeration",
    "every grid point of a fully discrete design space",
)
METHODS.add(
    "decomposition",
    solve_decomposition,
    "decomposition",
    "a material selection (select=D) subset by subset: batched CROWN bounds, then the "
    "branch-and-bound on the subsets they cannot prune",
)

__all__ = [
    "BAB_MAX_INPUTS",
    "BAB_SHARE",
    "STALL_SECONDS",
    "STALL_SHARE",
    "DECOMPOSITION_MAX_SUBSETS",
    "METHODS",
    "Method",
    "SolveClock",
    "SolveOptions",
    "choose",
]
