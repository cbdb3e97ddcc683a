"""Solve any (linear) Pyomo model: with HiGHS through highspy, or with a named Pyomo solver.

For HiGHS the model is compiled to matrices by Pyomo's ``LinearStandardFormCompiler`` and
solved by :func:`nsmlib.solvers.highs.solve_highs`, so time limits, starts, traces and stopping
behave exactly as on the matrix path.  Any other name goes to ``pyomo.environ.SolverFactory``.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.errors import SolverError
from nsmlib.result import TracePoint
from nsmlib.solvers.highs import SolveOutput, solve_highs


def compile_model(model):
    """Matrices of a linear Pyomo model: ``(c, offset, A, row_lo, row_up, col_lo, col_up,
    integrality, columns)``."""
    from pyomo.repn.plugins.standard_form import LinearStandardFormCompiler

    from nsmlib.formulation.pyomo_model import gc_paused

    with gc_paused():
        info = LinearStandardFormCompiler().write(model, mixed_form=True)
    nrow = len(info.rows)
    rhs = np.asarray(info.rhs, dtype=np.float64)
    sense = np.array([r[1] for r in info.rows], dtype=int) if nrow else np.zeros(0, int)
    row_lo = np.where(sense == 1, -np.inf, rhs)
    row_up = np.where(sense == -1, np.inf, rhs)
    cols = info.columns
    col_lo = np.array([-np.inf if v.lb is None else v.lb for v in cols], dtype=np.float64)
    col_up = np.array([np.inf if v.ub is None else v.ub for v in cols], dtype=np.float64)
    integ = np.array([1 if v.is_integer() or v.is_binary() else 0 for v in cols], dtype=np.int8)
    c = np.asarray(info.c.toarray()[0] if info.c.shape[0] else np.zeros(len(cols)), dtype=float)
    offset = float(info.c_offset[0]) if len(info.c_offset) else 0.0
    return c, offset, info.A.tocsr(), row_lo, row_up, col_lo, col_up, integ, cols


def solve_pyomo(
    model,
    solver: str = "highs",
    time_limit: float = 60.0,
    threads: int | None = None,
    mip_gap: float = 1e-4,
    abs_gap: float = 1e-6,
    start: dict | None = None,
    on_progress=None,
    stop=None,
) -> SolveOutput:
    """Solve ``model`` and load the solution into its variables.

    Parameters
    ----------
    start
        ``{id(var): value}`` for a starting solution (HiGHS only; others get warm-start values).
    """
    if solver in ("highs", "appsi_highs"):
        c, offset, A, rl, ru, cl, cu, integ, cols = compile_model(model)
        x0 = None
        if start is not None:
            x0 = np.array([start.get(id(v), np.nan) for v in cols])
            if np.isnan(x0).any():
                x0 = None  # a start must give every column; user-added columns have none
        out = solve_highs(
            c,
            A,
            rl,
            ru,
            cl,
            cu,
            integ,
            offset=offset,
            time_limit=time_limit,
            threads=threads,
            mip_gap=mip_gap,
            abs_gap=abs_gap,
            start=x0,
            on_progress=on_progress,
            stop=stop,
        )
        if out.values is not None:
            for v, val in zip(cols, out.values, strict=True):
                v.set_value(float(val), skip_validation=True)
        return out
    import pyomo.environ as pyo

    opt = pyo.SolverFactory(solver)
    if opt is None or not opt.available(exception_flag=False):
        raise SolverError(f"Pyomo solver {solver!r} is not available on this machine")
    t0 = time.perf_counter()
    res = opt.solve(model, load_solutions=False)
    seconds = time.perf_counter() - t0
    tc = str(res.solver.termination_condition)
    status = {"optimal": "optimal", "maxTimeLimit": "time_limit", "infeasible": "infeasible"}.get(
        tc, "error"
    )
    values = None
    objective = float("inf")
    if len(res.solution) > 0:
        model.solutions.load_from(res)
        obj = next(model.component_data_objects(pyo.Objective, active=True))
        objective = float(pyo.value(obj))
        values = np.zeros(0)
    bound = objective if status == "optimal" else -float("inf")
    trace = [TracePoint(seconds, objective, bound, "milp")]
    return SolveOutput(status, values, objective, bound, seconds, 0, trace, tc)
