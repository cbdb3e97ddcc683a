r"""The big-M MILP of :mod:`nsmlib.formulation.matrix` as a Pyomo model a user can extend.

Components (indices are plain integers):

``m.x[i]``
    the design, bounded by the design box;
``m.layer[l].h[j]``, ``m.layer[l].z[j]``
    ReLU outputs (not for stably inactive neurons) and binaries (unstable neurons only);
``m.y[k]``, ``m.e[k]``
    network outputs and L1 slacks, with ``m.objective`` :math:`= \sum_k e_k`;
``m.design.q[i]``, ``m.design.k[i]``
    selection binaries and grid integers, with the rows ``m.design.select_link``,
    ``.select_count``, ``.grid`` and ``.linear`` (present when the design space asks for them);
``m.layer[l].relu_active``, ``.relu_lower``, ``.relu_upper``, ``.relu_on``
    the ReLU constraints,
``m.output``, ``m.l1_above``, ``m.l1_below``
    the output and L1 rows: the constraints, row for row those of the matrix form.

The model is built from the sparse matrices with one ``LinearExpression`` per row, with the
garbage collector paused, so it takes a fraction of a second for networks of the paper's sizes
(about 0.15 s for 4 -> [150]*4 -> 31 on one core).  ``m.columns`` keeps the variables in
matrix column order (so a design maps to a full starting point).
"""

from __future__ import annotations

import gc
import re
from contextlib import contextmanager

import numpy as np

from nsmlib.formulation.matrix import MilpMatrices

_KIND = re.compile(r"^(?P<name>\w+?)(\[(?P<layer>\d+)\])?$")


def build_pyomo(network, milp: MilpMatrices):
    """A ``pyomo.environ.ConcreteModel`` equal to ``milp`` (built by ``build_milp``).

    Python's cyclic garbage collector is paused while the expression objects are made (it would
    otherwise rescan the growing heap many times and cost several times the build itself).
    """
    with gc_paused():
        return _build_pyomo(network, milp)


@contextmanager
def gc_paused():
    """Pause the cyclic garbage collector (restoring its previous state afterwards)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


DESIGN_KINDS = ("select_link", "select_count", "grid", "linear")


def _build_pyomo(network, milp):
    import pyomo.environ as pyo
    from pyomo.core.expr.numeric_expr import LinearExpression

    full = milp
    if hasattr(milp, "copies"):
        if len(milp.copies) != 1:
            raise ValueError("the Pyomo model holds one network copy (one target)")
        milp = milp.copies[0]
    m = pyo.ConcreteModel(name=f"nsmlib-{network.name}")
    lo, up = full.col_lower, full.col_upper

    def bnd(i):
        a, b = lo[i], up[i]
        return (None if not np.isfinite(a) else float(a), None if not np.isfinite(b) else float(b))

    columns: list = [None] * full.num_cols
    n = network.input_size
    m.x = pyo.Var(range(n), bounds=lambda _, i: bnd(milp.x_cols[i]))
    for i in range(n):
        columns[milp.x_cols[i]] = m.x[i]
    hidden = range(len(milp.h_cols))
    m.layer = pyo.Block(hidden)
    for l in hidden:
        blk = m.layer[l]
        hj = np.flatnonzero(milp.h_cols[l] >= 0).tolist()
        zj = np.flatnonzero(milp.z_cols[l] >= 0).tolist()
        hc, zc = milp.h_cols[l], milp.z_cols[l]
        blk.h = pyo.Var(hj, bounds=lambda _, j, hc=hc: bnd(hc[j]))
        blk.z = pyo.Var(zj, within=pyo.Binary)
        for j in hj:
            columns[hc[j]] = blk.h[j]
        for j in zj:
            columns[zc[j]] = blk.z[j]
    k = milp.y_cols.size
    if k:
        m.y = pyo.Var(range(k), bounds=lambda _, i: bnd(milp.y_cols[i]))
        m.e = pyo.Var(range(k), bounds=lambda _, i: bnd(milp.e_cols[i]))
        for i in range(k):
            columns[milp.y_cols[i]] = m.y[i]
            columns[milp.e_cols[i]] = m.e[i]
    m.design = pyo.Block()
    if hasattr(full, "q_cols"):
        qc, kc = full.q_cols, full.k_cols[0]
        qi = np.flatnonzero(qc >= 0).tolist()
        ki = np.flatnonzero(kc >= 0).tolist()
        m.design.q = pyo.Var(qi, within=pyo.Binary)
        m.design.k = pyo.Var(ki, within=pyo.Integers, bounds=lambda _, i: bnd(kc[i]))
        for i in qi:
            columns[qc[i]] = m.design.q[i]
        for i in ki:
            columns[kc[i]] = m.design.k[i]
    milp = full
    A = milp.A
    indptr, indices, data = A.indptr, A.indices, A.data

    def row_rule(r):
        s, e = indptr[r], indptr[r + 1]
        expr = LinearExpression(
            constant=0.0,
            linear_coefs=data[s:e].tolist(),
            linear_vars=[columns[c] for c in indices[s:e]],
        )
        rl, ru = milp.row_lower[r], milp.row_upper[r]
        if rl == ru:
            return expr == float(rl)
        return (
            None if not np.isfinite(rl) else float(rl),
            expr,
            None if not np.isfinite(ru) else float(ru),
        )

    for kind, start, stop in milp.row_kinds:
        match = _KIND.match(kind)
        name, layer = match["name"], match["layer"]
        owner = m if layer is None else m.layer[int(layer)]
        if name in DESIGN_KINDS:
            owner = m.design
        rows = list(range(start, stop))
        owner.add_component(
            name,
            pyo.Constraint(range(stop - start), rule=lambda _, i, rows=rows: row_rule(rows[i])),
        )
    cost = np.flatnonzero(milp.c)
    m.objective = pyo.Objective(
        expr=LinearExpression(
            constant=float(milp.offset),
            linear_coefs=milp.c[cost].tolist(),
            linear_vars=[columns[c] for c in cost],
        ),
        sense=pyo.minimize,
    )
    m.columns = columns  # plain attribute: matrix column order
    return m


def set_values(model, milp: MilpMatrices, values: np.ndarray) -> None:
    """Load a full column vector into the model's variables (e.g. a solution or a start)."""
    for var, v in zip(model.columns, values, strict=True):
        var.set_value(float(v), skip_validation=True)
