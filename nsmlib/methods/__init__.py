"""Solve methods, in a registry: :data:`METHODS` maps a name to a callable
``method(problem, options) -> InversionResult``.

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
entries.  The hybrid's adjoint process is :mod:`nsmlib.methods.hybrid`; the background run that
the apps use is :mod:`nsmlib.methods.run`.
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

Method = Callable[..., "object"]

METHODS: dict[str, Method] = {
    "auto": solve_auto,
    "milp": solve_milp,
    "bab": solve_bab,
    "enumeration": solve_enumeration,
    "decomposition": solve_decomposition,
}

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
