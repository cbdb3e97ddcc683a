r"""The peers measured in one run on the same problems: a registry from a name to a solve.

Every peer takes a :class:`~benchmarks.problems.Problem`, a target and a time limit for the
whole pipeline, and returns one row (a dict, :func:`row`).  Every objective is re-simulated
through ``network.forward`` in float64 at the peer's design, never read from a solver.

=========  ========================================================================================
``milp``   nsmlib: ``InverseProblem(...).solve(method="milp", threads=1)`` (bounds, gradient
           start, big-M MILP as matrices, HiGHS through highspy)
``auto``   nsmlib's default method (exact enumeration on small grids, else the MILP); not in
           the default ``--peers``
``bab``    nsmlib's branch and bound, ``solve(method="bab")``, where ``nsmlib.problem.METHODS``
           has it
``omlt``   OMLT's ``FullSpaceNNFormulation`` (big-M ReLU, its own interval bounds on the same
           box), the L1 objective :math:`e_k \ge \pm(y_k - t_k)` and the domain's grid and sum
           rows added in Pyomo, solved by Pyomo's HiGHS interface (``pyomo.contrib.solver``)
``adjoint`` the neural adjoint (``nsmlib.baselines.adjoint.neural_adjoint``), a heuristic: no
           bound
``gurobi`` the nsmlib MILP matrices solved by Gurobi (``gurobipy``, optional, size-limited
           licence: "size limit")
=========  ========================================================================================

Times are seconds from the start of the pipeline (the network's load from its file included):
``t_gap1_s`` when the relative gap first reached 1 %, ``t_cert_s`` when the answer was certified
(gap within ``mip_rel_gap`` = 1e-4), ``None`` where not reached.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import time
from collections.abc import Callable

import numpy as np

from nsmlib import InverseProblem
from nsmlib.result import relative_gap

MIP_GAP = 1e-4
GAP1 = 0.01


def row(problem, target, peer: str, **kw) -> dict:
    """One result row with every column present (``None`` where a peer has no such figure)."""
    out = {
        "problem": problem.name,
        "shape": problem.shape,
        "kind": target.kind,
        "index": target.index,
        "peer": peer,
        "status": "skipped",
        "certified": False,
        "objective": None,
        "bound": None,
        "gap": None,
        "wall_s": None,
        "load_s": problem.load_seconds,
        "bounds_s": None,
        "build_s": None,
        "solve_s": None,
        "t_gap1_s": None,
        "t_cert_s": None,
        "binaries": None,
        "unstable": None,
        "note": "",
    }
    out.update(kw)
    for k in ("objective", "bound", "gap"):
        v = out[k]
        if v is not None and not np.isfinite(v):
            out[k] = None
    return out


def resimulate(problem, target, x) -> float:
    """:math:`\\|F(x) - t\\|_1` in float64."""
    return float(np.abs(problem.network.forward(np.asarray(x, float)) - target.vector).sum())


def first_time(trace, gap: float) -> float | None:
    """Seconds of the first ``(seconds, incumbent, bound)`` whose relative gap is ``<= gap``."""
    for sec, inc, bnd in trace:
        if np.isfinite(inc) and np.isfinite(bnd) and relative_gap(inc, max(bnd, 0.0)) <= gap:
            return float(sec)
    return None


# -- nsmlib ------------------------------------------------------------------------------------
def _nsmlib(problem, target, time_limit, method) -> dict:
    t0 = time.perf_counter()
    p = InverseProblem(
        problem.network, target.vector, problem.lower, problem.upper, **problem.constraints
    )
    shift = problem.load_seconds + time.perf_counter() - t0  # the trace counts from solve()
    r = p.solve(time_limit=time_limit, threads=1, mip_gap=MIP_GAP, method=method)
    wall = time.perf_counter() - t0 + problem.load_seconds
    trace = [(pt.seconds + shift, pt.incumbent, pt.bound) for pt in r.trace]
    t_gap1 = first_time(trace, GAP1)
    if t_gap1 is None and r.gap is not None and r.gap <= GAP1:
        t_gap1 = wall
    tm = r.timings or {}
    return row(
        problem,
        target,
        method,
        status=r.status,
        certified=r.status == "optimal",
        objective=r.objective,
        bound=r.bound,
        gap=r.gap,
        wall_s=wall,
        bounds_s=tm.get("bounds"),
        build_s=tm.get("build"),
        solve_s=tm.get("solve"),
        t_gap1_s=t_gap1,
        t_cert_s=wall if r.status == "optimal" else None,
        binaries=r.binaries,
        unstable=list(r.unstable),
        note=r.method if r.method != method else "",
    )


def run_milp(problem, target, time_limit) -> dict:
    return _nsmlib(problem, target, time_limit, "milp")


def run_auto(problem, target, time_limit) -> dict:
    return _nsmlib(problem, target, time_limit, "auto")


def run_bab(problem, target, time_limit) -> dict:
    return _nsmlib(problem, target, time_limit, "bab")


def bab_available() -> tuple[bool, str]:
    from nsmlib.problem import METHODS

    if "bab" in METHODS:
        return True, ""
    return False, "nsmlib has no method 'bab' yet (nsmlib.problem.METHODS)"


# -- OMLT + HiGHS through Pyomo ----------------------------------------------------------------
_LOG_ROW = re.compile(r"^\s*\S?\s+\d+\s+\d+\s+\d+\s+[\d.]+%\s+(\S+)\s+(\S+)\s+\S+.*\s([\d.]+)s\s*$")


def parse_highs_log(text: str) -> list[tuple[float, float, float]]:
    """``(seconds, incumbent, bound)`` from the rows of a HiGHS MIP log (its own clock)."""
    out = []
    for line in text.splitlines():
        m = _LOG_ROW.match(line)
        if not m:
            continue
        try:
            bnd, inc, sec = float(m.group(1)), float(m.group(2)), float(m.group(3))
        except ValueError:
            continue
        out.append((sec, inc, bnd))
    return out


def omlt_network(problem):
    """OMLT's ``NetworkDefinition`` of our weights, with the design box as its input bounds."""
    from omlt.neuralnet import NetworkDefinition
    from omlt.neuralnet.layer import DenseLayer, InputLayer

    net = problem.network
    n = net.input_size
    bounds = {i: (float(problem.lower[i]), float(problem.upper[i])) for i in range(n)}
    nd = NetworkDefinition(scaled_input_bounds=bounds)
    prev = InputLayer([n])
    nd.add_layer(prev)
    for layer in net.layers:
        dense = DenseLayer(
            [layer.in_features],
            [layer.out_features],
            layer.weight.T,
            layer.bias,
            activation="relu" if layer.activation == "relu" else "linear",
        )
        nd.add_layer(dense)
        nd.add_edge(prev, dense)
        prev = dense
    return nd


def omlt_model(problem, target):
    """The Pyomo model: OMLT's block, the L1 objective and the domain's design rows."""
    import pyomo.environ as pyo
    from omlt import OmltBlock
    from omlt.neuralnet import FullSpaceNNFormulation

    m = pyo.ConcreteModel()
    m.nn = OmltBlock()
    m.nn.build_formulation(FullSpaceNNFormulation(omlt_network(problem)))
    outs = list(m.nn.outputs.keys())
    ins = list(m.nn.inputs.keys())
    t = [float(v) for v in target.vector]
    K = len(outs)
    m.e = pyo.Var(range(K), within=pyo.NonNegativeReals)
    m.e_up = pyo.Constraint(range(K), rule=lambda b, k: b.e[k] >= b.nn.outputs[outs[k]] - t[k])
    m.e_dn = pyo.Constraint(range(K), rule=lambda b, k: b.e[k] >= t[k] - b.nn.outputs[outs[k]])
    m.obj = pyo.Objective(expr=sum(m.e[k] for k in range(K)))
    grid = problem.constraints.get("grid")
    if grid is not None:
        g = np.broadcast_to(np.asarray(grid, int), (len(ins),))
        on = [i for i in range(len(ins)) if g[i] > 0]
        m.k = pyo.Var(on, within=pyo.Integers, bounds=lambda b, i: (0, int(g[i])))
        step = (problem.upper - problem.lower) / np.maximum(g, 1)
        m.on_grid = pyo.Constraint(
            on,
            rule=lambda b, i: (
                b.nn.inputs[ins[i]] == float(problem.lower[i]) + float(step[i]) * b.k[i]
            ),
        )
    total = problem.constraints.get("total")
    if total is not None:
        m.total = pyo.Constraint(expr=sum(m.nn.inputs[i] for i in ins) == float(total))
    return m, ins


def _omlt_stats(m) -> tuple[int, list[int]]:
    """Binaries and unstable ReLUs per hidden layer under OMLT's own interval bounds."""
    binaries, unstable = 0, []
    for lid in m.nn.layer:
        blk = m.nn.layer[lid]
        if not hasattr(blk, "q_relu"):
            continue
        binaries += len(blk.q_relu)
        n = 0
        for idx in blk.zhat:
            lb, ub = blk.zhat[idx].bounds
            if lb is not None and ub is not None and lb < 0 < ub:
                n += 1
        unstable.append(n)
    return binaries, unstable


def run_omlt(problem, target, time_limit) -> dict:
    from pyomo.contrib.solver.common.results import TerminationCondition
    from pyomo.contrib.solver.solvers.highs import Highs

    t0 = time.perf_counter()
    m, ins = omlt_model(problem, target)
    build = time.perf_counter() - t0
    binaries, unstable = _omlt_stats(m)
    fd, log = tempfile.mkstemp(suffix=".log", prefix="omlt-highs-")
    os.close(fd)
    opt = Highs()
    ts = time.perf_counter()
    res = opt.solve(
        m,
        time_limit=max(1.0, time_limit - (ts - t0)),
        threads=1,
        rel_gap=MIP_GAP,
        load_solutions=False,
        raise_exception_on_nonoptimal_result=False,
        solver_options={"log_file": log, "log_to_console": False},
    )
    solve = time.perf_counter() - ts
    run_time = float(opt._solver_model.getRunTime())
    x, objective = None, np.inf
    with contextlib.suppress(Exception):
        res.solution_loader.load_vars()
        vals = [m.nn.inputs[i].value for i in ins]
        if all(v is not None for v in vals):
            x = np.clip(np.asarray(vals, float), problem.lower, problem.upper)
            objective = resimulate(problem, target, x)
    wall = time.perf_counter() - t0 + problem.load_seconds
    bound = res.objective_bound
    bound = -np.inf if bound is None else max(float(bound), 0.0)
    gap = relative_gap(objective, bound)
    optimal = res.termination_condition == TerminationCondition.convergenceCriteriaSatisfied
    certified = bool(optimal and gap <= MIP_GAP * 1.0001)
    with open(log) as fh:
        trace = parse_highs_log(fh.read())
    os.unlink(log)
    # HiGHS's clock starts after Pyomo hands it the model: shift its times onto ours
    shift = problem.load_seconds + (ts - t0) + max(0.0, solve - run_time)
    t_gap1 = first_time([(s + shift, i, b) for s, i, b in trace], GAP1)
    if t_gap1 is None and gap <= GAP1:
        t_gap1 = wall
    if t_gap1 is not None:
        t_gap1 = min(t_gap1, wall)
    term = res.termination_condition.name
    status = _PYOMO_STATUS.get(term, term)
    if optimal and not certified:
        status = "gap after re-simulation"
    return row(
        problem,
        target,
        "omlt",
        status=status,
        certified=certified,
        objective=objective,
        bound=bound,
        gap=gap,
        wall_s=wall,
        build_s=build,
        solve_s=solve,
        t_gap1_s=t_gap1,
        t_cert_s=wall if certified else None,
        binaries=binaries,
        unstable=unstable,
    )


_PYOMO_STATUS = {
    "convergenceCriteriaSatisfied": "optimal",
    "maxTimeLimit": "time_limit",
    "provenInfeasible": "infeasible",
}


def omlt_available() -> tuple[bool, str]:
    try:
        import omlt  # noqa: F401
        from pyomo.contrib.solver.solvers.highs import Highs

        if not Highs().available():
            return False, "Pyomo's HiGHS interface finds no highspy"
    except ImportError as exc:
        return False, f"omlt not installed ({exc}); pip install -r requirements/bench.txt"
    return True, ""


# -- neural adjoint ----------------------------------------------------------------------------
def adjoint_adapter(problem, target, time_limit):
    """ADAPTER (lead: wire the exact signature here).  Calls
    ``nsmlib.baselines.adjoint.neural_adjoint`` and returns ``(x, seconds)``: the design it
    reached and its own seconds."""
    from nsmlib.baselines.adjoint import neural_adjoint

    t0 = time.perf_counter()
    r = neural_adjoint(
        problem.network,
        target.vector,
        problem.lower,
        problem.upper,
        time_budget=time_limit,
        seed=0,
        **problem.constraints,
    )
    x = getattr(r, "x", r)
    return x, time.perf_counter() - t0


def run_adjoint(problem, target, time_limit) -> dict:
    x, secs = adjoint_adapter(problem, target, time_limit)
    objective = resimulate(problem, target, x) if x is not None else np.inf
    return row(
        problem,
        target,
        "adjoint",
        status="heuristic",
        objective=objective,
        wall_s=secs + problem.load_seconds,
        solve_s=secs,
        note="no bound",
    )


def adjoint_available() -> tuple[bool, str]:
    try:
        from nsmlib.baselines.adjoint import neural_adjoint  # noqa: F401
    except ImportError as exc:
        return False, f"nsmlib.baselines.adjoint not importable ({exc})"
    return True, ""


# -- Gurobi on nsmlib's matrices ---------------------------------------------------------------
def run_gurobi(problem, target, time_limit) -> dict:
    import gurobipy as gp
    from gurobipy import GRB

    t0 = time.perf_counter()
    p = InverseProblem(
        problem.network, target.vector, problem.lower, problem.upper, **problem.constraints
    )
    tb = time.perf_counter()
    _ = p.bounds
    bounds_s = time.perf_counter() - tb
    tb = time.perf_counter()
    milp = p.milp
    build = time.perf_counter() - tb
    unstable = p.bounds.unstable_per_layer()
    trace: list[tuple[float, float, float]] = []
    common = dict(bounds_s=bounds_s, build_s=build, binaries=milp.num_binaries, unstable=unstable)
    try:
        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        g = gp.Model(env=env)
        vt = np.where(milp.integrality > 0, GRB.INTEGER, GRB.CONTINUOUS)
        v = g.addMVar(milp.num_cols, lb=milp.col_lower, ub=milp.col_upper, vtype=vt)
        lo, up = milp.row_lower, milp.row_upper
        fin_lo, fin_up = np.isfinite(lo), np.isfinite(up)
        A = milp.A.tocsr()
        if fin_lo.any():
            g.addMConstr(A[fin_lo], v, ">", lo[fin_lo])
        if fin_up.any():
            g.addMConstr(A[fin_up], v, "<", up[fin_up])
        g.setObjective(milp.c @ v + milp.offset, GRB.MINIMIZE)
        g.Params.Threads = 1
        g.Params.MIPGap = MIP_GAP
        g.Params.TimeLimit = max(1.0, time_limit - (time.perf_counter() - t0))
        offset = time.perf_counter() - t0 + problem.load_seconds

        def cb(model, where):
            if where == GRB.Callback.MIP:
                trace.append(
                    (
                        offset + model.cbGet(GRB.Callback.RUNTIME),
                        model.cbGet(GRB.Callback.MIP_OBJBST),
                        model.cbGet(GRB.Callback.MIP_OBJBND),
                    )
                )

        ts = time.perf_counter()
        g.optimize(cb)
        solve = time.perf_counter() - ts
    except gp.GurobiError as exc:
        msg = str(exc)
        limited = "size-limited" in msg or "too large" in msg or exc.errno == 10010
        return row(
            problem,
            target,
            "gurobi",
            status="size limit" if limited else "error",
            wall_s=time.perf_counter() - t0 + problem.load_seconds,
            note="size-limited licence" if limited else msg.split("http")[0][:80],
            **common,
        )
    x, objective = None, np.inf
    if g.SolCount > 0:
        x = np.asarray(v.X)[milp.x_cols[0]]
        x = np.clip(x, problem.lower, problem.upper)
        objective = resimulate(problem, target, x)
    try:
        bound = max(float(g.ObjBound), 0.0)
    except (gp.GurobiError, AttributeError):
        bound = -np.inf
    wall = time.perf_counter() - t0 + problem.load_seconds
    gap = relative_gap(objective, bound)
    certified = bool(g.Status == GRB.OPTIMAL and gap <= MIP_GAP * 1.0001)
    t_gap1 = first_time(trace, GAP1) or (wall if gap <= GAP1 else None)
    status = g.Status
    g.dispose()
    env.dispose()
    return row(
        problem,
        target,
        "gurobi",
        status="optimal" if certified else _GRB_STATUS.get(status, f"gurobi status {status}"),
        certified=certified,
        objective=objective,
        bound=bound,
        gap=gap,
        wall_s=wall,
        solve_s=solve,
        t_gap1_s=t_gap1,
        t_cert_s=wall if certified else None,
        **common,
    )


_GRB_STATUS = {2: "gap after re-simulation", 9: "time_limit", 3: "infeasible", 11: "interrupted"}


def gurobi_available() -> tuple[bool, str]:
    try:
        import gurobipy  # noqa: F401
    except ImportError:
        return False, "gurobipy not installed (optional: pip install gurobipy)"
    return True, ""


def _always() -> tuple[bool, str]:
    return True, ""


#: name -> (solve, availability check); ``--peers`` picks from these keys.
PEERS: dict[str, tuple[Callable, Callable[[], tuple[bool, str]]]] = {
    "omlt": (run_omlt, omlt_available),
    "milp": (run_milp, _always),
    "bab": (run_bab, bab_available),
    "auto": (run_auto, _always),
    "adjoint": (run_adjoint, adjoint_available),
    "gurobi": (run_gurobi, gurobi_available),
}


def warm_up(active: list[str]) -> None:
    """Solve a tiny problem with every active peer outside the timings: the first import of
    torch, Pyomo and OMLT and the first call of each code path cost seconds."""
    import torch  # noqa: F401

    from benchmarks.problems import Problem, Target
    from nsmlib import random_mlp, surrogates

    surrogates.load.__wrapped__(surrogates.names()[0])  # the first state-dict read
    net = random_mlp([2, 4, 3], seed=0)
    prob = Problem("warm-up", net, np.zeros(2), np.ones(2))
    tgt = Target("reachable", 0, net.forward(np.full(2, 0.5)))
    for name in active:
        with contextlib.suppress(Exception):
            PEERS[name][0](prob, tgt, 5.0)
