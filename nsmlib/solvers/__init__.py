"""Solvers: HiGHS on the sparse matrices through highspy (:mod:`nsmlib.solvers.highs`), and
any linear Pyomo model, with HiGHS or a named Pyomo solver (:mod:`nsmlib.solvers.pyomo_solve`)."""
