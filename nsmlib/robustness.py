r"""Provable robustness of a design under fabrication perturbation (the paper's eq. 9).

For a design :math:`\hat x`, a target :math:`t` and a tolerance :math:`\epsilon`, the worst case is

.. math::

    \max_{x \in B} \|F(x) - t\|_1, \qquad
    B = [\max(\underline x, \hat x - \epsilon),\ \min(\overline x, \hat x + \epsilon)],

a maximisation of a convex function, so the absolute values need binaries too: with
:math:`d_k = y_k - t_k`, slack :math:`e_k` and :math:`s_k \in \{0, 1\}`,

.. math::

    e_k \ge d_k,\quad e_k \ge -d_k,\quad e_k \le d_k + M_k (1 - s_k),\quad
    e_k \le -d_k + M_k s_k,\qquad M_k = 2 \max(|\underline y_k - t_k|, |\overline y_k - t_k|),

which pins :math:`e_k = |d_k|` (outputs whose sign is fixed by the bounds need no binary).  The
network's bounds are computed on :math:`B`, which is small, so they are tight and few ReLUs stay
unstable.  The result is certified like an inversion: the worst design found (re-simulated) and
the dual bound above which no perturbation can go.

**Methods.** ``milp`` solves that MILP with HiGHS.  ``bab`` runs nsmlib's input-splitting
branch-and-bound (:mod:`nsmlib.bab.worst`), whose bound of a sub-box is

.. math::

    \max_{x \in [l, u]} \|F(x) - t\|_1 \;\le\; \sum_k \max(U_k - t_k,\ t_k - L_k),
    \qquad L_k \le F_k(x) \le U_k \text{ on } [l, u] \text{ (CROWN)},

tightened at the box's vertices.  ``auto`` follows one rule, the one of
:mod:`nsmlib.methods.auto`: when at most :data:`BAB_MAX_INPUTS` inputs are free in :math:`B`,
the branch-and-bound for :data:`BAB_SHARE` of the time left; if it has not certified by then,
the MILP from its worst design for the rest of the time, and the smaller of the two upper
bounds (each holds for every :math:`x \in B`) certifies (``method`` ``bab+milp``).  With more
free inputs, the MILP alone.  On the authors' photonic net (4 inputs, 201 outputs) the search
certified all 15 cases of :math:`\epsilon = 0.02 \dots 0.08` in at most 4.3 s on two cores,
where the MILP certified only :math:`\epsilon = 0.02` (in 11 to 24 s) within 30 s
(``benchmarks/results/robustness-2026-12-15.md``).

**Grids.** With ``grid``, perturbed designs stay on the design space's grid: the box
:math:`B` shrinks onto the grid points inside it, the branch-and-bound splits between grid
points, and the MILP gets integer columns :math:`x_i = \underline x_i + s_i k_i`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from nsmlib import validate
from nsmlib.bab.worst import Grid, ascent, worst_bab
from nsmlib.bounds import compute_bounds
from nsmlib.bounds.base import check_box
from nsmlib.design import DesignSpace, check_targets
from nsmlib.errors import DimensionError, InputError
from nsmlib.formulation.matrix import build_milp
from nsmlib.shipped import read_network
from nsmlib.methods.auto import BAB_MAX_INPUTS, BAB_SHARE
from nsmlib.methods.interrupt import sigint_stops
from nsmlib.result import TracePoint, relative_gap
from nsmlib.solvers.highs import solve_highs

METHODS = ("auto", "bab", "milp")
"""The values of ``worst_case(method=...)``.  ``auto`` follows the inversion's rule
(:data:`nsmlib.methods.auto.BAB_MAX_INPUTS` free inputs at most: the branch-and-bound for
:data:`nsmlib.methods.auto.BAB_SHARE` of the time left, then the MILP)."""


@dataclass
class RobustnessResult:
    """The certified worst case of a design.

    Attributes
    ----------
    objective
        :math:`\\|F(x_w) - t\\|_1` at the worst design found (re-simulated).
    bound
        No perturbation in the box exceeds this: the MILP's dual bound, the branch-and-bound's
        largest open bound, or the smaller of the two (``bab+milp``).
    nominal
        :math:`\\|F(\\hat x) - t\\|_1` of the design itself.
    message
        Notes on the options (threads capped at the cores, an ``eps`` that covers the box) and
        on the methods that ran.
    method
        Which method answered: ``bab``, ``milp`` or ``bab+milp`` (the ``auto`` portfolio).
    nodes
        Boxes the branch-and-bound bounded (0 for the MILP alone).
    relative
        Whether ``eps`` is a fraction of each input's range.
    """

    status: str
    design: np.ndarray
    nominal: float
    objective: float
    bound: float
    gap: float
    worst_design: np.ndarray
    prediction: np.ndarray
    seconds: float
    eps: float
    binaries: int
    trace: list[TracePoint] = field(default_factory=list)
    message: str = ""
    method: str = "milp"
    nodes: int = 0
    relative: bool = False

    def to_dict(self) -> dict:
        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        return {
            "status": self.status,
            "objective": num(self.objective),
            "bound": num(self.bound),
            "gap": num(self.gap),
            "nominal": num(self.nominal),
            "worst_design": [float(v) for v in self.worst_design],
            "prediction": [float(v) for v in self.prediction],
            "seconds": float(self.seconds),
            "eps": float(self.eps),
            "eps_relative": bool(self.relative),
            "binaries": int(self.binaries),
            "trace": [p.as_dict() for p in self.trace],
            "message": self.message,
            "method": self.method,
        }


@dataclass
class _Box:
    """The perturbation box :math:`B` (shrunk onto the grid points inside it) and its grid."""

    lower: np.ndarray
    upper: np.ndarray
    grid: Grid

    @property
    def steps(self) -> np.ndarray:
        return self.grid.steps

    @property
    def origin(self) -> np.ndarray:
        return self.grid.origin

    def snap(self, X: np.ndarray) -> np.ndarray:
        """Designs (rows, or one) clipped into the box and rounded onto the grid."""
        X = np.asarray(X, dtype=np.float64)
        out = self.grid.snap(np.atleast_2d(X).copy(), self.lower[None], self.upper[None])
        return out[0] if X.ndim == 1 else out


@dataclass
class _Part:
    """What one method returned: its status, worst design and upper bound."""

    method: str
    status: str
    x: np.ndarray | None
    bound: float
    binaries: int
    trace: list[TracePoint]
    nodes: int
    message: str


def _perturbation_box(net, design, eps, lower, upper, grid, relative=False) -> tuple:
    """Validate the design, ``eps`` and the box; return :math:`\\hat x`, eps, :math:`B`, a note.
    With ``relative`` the radius per input is ``eps`` times that input's range."""
    x0 = np.asarray(design, dtype=np.float64).reshape(-1)
    if x0.size != net.input_size:
        raise DimensionError(f"design has {x0.size} entries but the network takes {net.input_size}")
    if not np.all(np.isfinite(x0)):
        raise InputError("the design holds NaN or infinite values")
    eps = validate.positive(eps, "eps")
    lo_box, up_box = check_box(net, lower, upper)
    if np.any(x0 < lo_box - 1e-9) or np.any(x0 > up_box + 1e-9):
        raise InputError("the design lies outside the design box")
    note = ""
    radius = eps * (up_box - lo_box) if relative else eps
    if np.all(x0 - radius <= lo_box) and np.all(x0 + radius >= up_box):
        note = (
            f"eps {eps:g} reaches past the design box on every side: "
            "the worst case is over the whole box"
        )
    steps = DesignSpace.create(net.input_size, lo_box, up_box, grid=grid).steps
    g = Grid(lo_box.copy(), np.asarray(steps, dtype=np.float64))
    lo, up = g.shrink(np.maximum(lo_box, x0 - radius), np.minimum(up_box, x0 + radius))
    return x0, eps, _Box(lo, up, g), note


def _milp_columns(m, free, M, t, y_lo) -> tuple:
    """The rows pinning :math:`e_k = |y_k - t_k|` and the sign binaries' columns."""
    ncol = m.num_cols
    s_cols = np.arange(ncol, ncol + free.size)
    rows, cols, vals, rlo, rup = [], [], [], [], []
    r = 0
    for idx, kk in enumerate(free):
        e, y, s = m.e_cols[kk], m.y_cols[kk], s_cols[idx]
        # e - y + M s <= M - t  (e <= y - t + M (1 - s))
        rows += [r, r, r]
        cols += [e, y, s]
        vals += [1.0, -1.0, M[kk]]
        rlo.append(-np.inf)
        rup.append(M[kk] - t[kk])
        r += 1
        # e + y - M s <= t  (e <= t - y + M s)
        rows += [r, r, r]
        cols += [e, y, s]
        vals += [1.0, 1.0, -M[kk]]
        rlo.append(-np.inf)
        rup.append(t[kk])
        r += 1
    fixed = np.setdiff1d(np.arange(t.size), free)
    for kk in fixed:
        e, y = m.e_cols[kk], m.y_cols[kk]
        sign = 1.0 if y_lo[kk] >= 0 else -1.0  # e = sign (y - t)
        rows += [r, r]
        cols += [e, y]
        vals += [1.0, -sign]
        rlo.append(-np.inf)
        rup.append(-sign * t[kk])
        r += 1
    return rows, cols, vals, rlo, rup, r


def _grid_columns(m, box: _Box, first_col: int, first_row: int) -> tuple:
    r"""Integer columns :math:`k_i` and rows :math:`x_i - s_i k_i = o_i` of the gridded inputs."""
    g = np.flatnonzero(box.steps > 0)
    k_lo = np.round((box.lower[g] - box.origin[g]) / box.steps[g])
    k_up = np.round((box.upper[g] - box.origin[g]) / box.steps[g])
    k_cols = first_col + np.arange(g.size)
    r = first_row + np.arange(g.size)
    rows = np.concatenate([r, r]).tolist()
    cols = np.concatenate([m.x_cols[g], k_cols]).tolist()
    vals = np.concatenate([np.ones(g.size), -box.steps[g]]).tolist()
    rhs = box.origin[g].tolist()
    return rows, cols, vals, rhs, k_lo, k_up


def _solve_milp(net, t, box: _Box, start: np.ndarray, opts: dict, deadline: float) -> _Part:
    """The worst-case MILP (module docstring) on ``box`` with HiGHS, from ``start``."""
    t0 = time.perf_counter()
    budget = {"time_budget": min(5.0, 0.25 * max(deadline - t0, 0.1))}
    if opts["bounds"] in ("auto", "lp"):
        budget["outputs"] = True
    if opts.get("stop") is not None and opts["bounds"] in ("auto", "lp", "milp"):
        budget["stop"] = opts["stop"]
    b = compute_bounds(net, box.lower, box.upper, opts["bounds"], cache=False, **budget)
    m = build_milp(net, b, target=t)
    y_lo, y_up = b.lower[-1] - t, b.upper[-1] - t
    free = np.flatnonzero((y_lo < 0) & (y_up > 0))
    M = 2 * np.maximum(np.abs(y_lo), np.abs(y_up))
    rows, cols, vals, rlo, rup, r = _milp_columns(m, free, M, t, y_lo)
    ncol = m.num_cols + free.size
    g_rows, g_cols, g_vals, g_rhs, k_lo, k_up = _grid_columns(m, box, ncol, r)
    rows, cols, vals = rows + g_rows, cols + g_cols, vals + g_vals
    rlo, rup = rlo + g_rhs, rup + g_rhs
    nk = k_lo.size
    extra = sp.csr_matrix((vals, (rows, cols)), shape=(r + nk, ncol + nk))
    A = sp.vstack(
        [sp.hstack([m.A, sp.csr_matrix((m.num_rows, free.size + nk))]), extra], format="csr"
    )
    c = np.concatenate([-m.c, np.zeros(free.size + nk)])
    col_lo = np.concatenate([m.col_lower, np.zeros(free.size), k_lo])
    col_up = np.concatenate([m.col_upper, np.ones(free.size), k_up])
    integ = np.concatenate([m.integrality, np.ones(free.size + nk, dtype=np.int8)])
    d = net.forward(start) - t
    g = box.steps > 0
    k_start = np.round((start[g] - box.origin[g]) / box.steps[g])
    x_start = np.concatenate([m.point(net, start, t), (d[free] >= 0).astype(float), k_start])
    trace: list[TracePoint] = []
    offset = t0 - opts["t0"]
    out = solve_highs(
        c,
        A,
        np.concatenate([m.row_lower, rlo]),
        np.concatenate([m.row_upper, rup]),
        col_lo,
        col_up,
        integ,
        time_limit=max(0.01, deadline - time.perf_counter()),
        threads=opts["threads"],
        mip_gap=opts["mip_gap"],
        start=x_start,
        stop=opts.get("stop"),
        on_progress=lambda pt: _record(
            trace,
            TracePoint(pt.seconds + offset, -pt.incumbent, -pt.bound, pt.source, pt.nodes),
            opts,
        ),
    )
    x = None if out.values is None else box.snap(out.values[m.x_cols])
    bound = -out.bound if np.isfinite(out.bound) else np.inf
    return _Part("milp", out.status, x, bound, int(integ.sum()), trace, 0, out.message)


def _record(trace: list[TracePoint], pt: TracePoint, opts: dict) -> None:
    """Keep a progress event and pass it to the caller's ``on_progress`` (whose failure never
    breaks the search)."""
    trace.append(pt)
    listener = opts.get("on_progress")
    if listener is not None:
        try:
            listener(pt)
        except Exception:
            pass


def _solve_bab(net, t, box: _Box, start: np.ndarray, opts: dict, deadline: float) -> _Part:
    """The input-splitting search :func:`nsmlib.bab.worst.worst_bab` on ``box``."""
    t0 = time.perf_counter()
    offset = t0 - opts["t0"]
    live: list[TracePoint] = []
    r = worst_bab(
        net,
        t,
        box.lower,
        box.upper,
        steps=box.steps,
        origin=box.origin,
        time_limit=max(deadline - t0, 1e-3),
        mip_gap=opts["mip_gap"],
        threads=opts["threads"] or 1,
        seed=opts["seed"],
        starts=start[None],
        ascent_starts=0,
        stop=opts.get("stop"),
        on_progress=lambda p: _record(
            live, TracePoint(p.seconds + offset, p.incumbent, p.bound, p.source, p.nodes), opts
        ),
    )
    trace = [
        TracePoint(p.seconds + offset, p.incumbent, p.bound, p.source, p.nodes) for p in r.trace
    ]
    return _Part("bab", r.status, r.x, r.bound, 0, trace, r.nodes, r.message)


def worst_case(
    network,
    design,
    target,
    eps: float,
    lower=0.0,
    upper=1.0,
    time_limit: float = 60.0,
    threads: int | None = None,
    mip_gap: float = 1e-4,
    bounds: str = "auto",
    seed: int = 0,
    method: str = "auto",
    grid=None,
    relative: bool = False,
    stop: threading.Event | None = None,
    on_progress: Callable[[TracePoint], None] | None = None,
) -> RobustnessResult:
    r"""The provably worst L1 deviation from ``target`` within ``eps`` of ``design``.

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`, a model file or a shipped surrogate's name.
    design
        :math:`\hat x`, ``(n,)``, inside ``[lower, upper]``.
    target
        :math:`t`, ``(K,)``.
    eps
        The perturbation per coordinate, :math:`\epsilon > 0`.
    lower, upper
        The design box (scalars or ``(n,)``); :math:`B` is clipped to it.
    time_limit
        Wall seconds for everything (bounds, starting designs and the solve).
    threads
        Solver threads (HiGHS; BLAS threads for the branch-and-bound), capped at the cores.
    mip_gap
        Relative gap at which the worst case counts as certified.
    bounds
        Bound method of the MILP's big-M constants (:func:`nsmlib.bounds.compute_bounds`).
    seed
        Seeds the gradient ascent that gives the first worst design.
    method
        ``auto`` (the rule of the module docstring), ``bab`` (:mod:`nsmlib.bab.worst` only) or
        ``milp`` (HiGHS on the MILP only).
    grid
        Grid steps per input over ``[lower, upper]`` as in :func:`nsmlib.invert` (``0``:
        continuous): perturbed designs stay on the grid, :math:`x \in B \cap \mathcal G`.
    relative
        ``eps`` is a fraction of each input's range: the box is
        :math:`\hat x \pm \epsilon (\overline x - \underline x)` (inputs in different units).
    stop
        Set this event to stop the search: the worst design found so far comes back with its
        bound and status ``interrupted`` (unless certified by then).  In the main thread
        Ctrl-C (SIGINT) sets it too (:mod:`nsmlib.methods.interrupt`).
    on_progress
        Called with each :class:`~nsmlib.result.TracePoint` (worst design found, bound) as
        the searches run, seconds from the call's start.
    """
    t0 = time.perf_counter()
    deadline = t0 + validate.time_limit(time_limit, "time limit")
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    net = read_network(network)
    t = check_targets(net, target)[0]
    x0, eps, box, note = _perturbation_box(net, design, eps, lower, upper, grid, relative)
    threads, capped = validate.threads(threads)
    note = "; ".join(v for v in (capped, note) if v)
    opts = {
        "threads": threads,
        "mip_gap": validate.gap(mip_gap),
        "bounds": bounds,
        "seed": seed,
        "t0": t0,
        "on_progress": on_progress,
    }
    free = int(np.sum(box.upper > box.lower))
    chosen = method if method != "auto" else ("bab" if free <= BAB_MAX_INPUTS else "milp")
    with sigint_stops(stop) as event:  # Ctrl-C: the worst design so far, "interrupted"
        opts["stop"] = event
        start = _start(net, t, x0, box, seed, t0 + 0.1 * (deadline - t0))
        if chosen == "milp":
            parts = [_solve_milp(net, t, box, start, opts, deadline)]
        elif method == "bab":
            parts = [_solve_bab(net, t, box, start, opts, deadline)]
        else:
            share = time.perf_counter() + BAB_SHARE * (deadline - time.perf_counter())
            parts = [_solve_bab(net, t, box, start, opts, share)]
            if parts[0].status != "optimal" and not event.is_set():
                parts.append(_solve_milp(net, t, box, parts[0].x, opts, deadline))
    res = _combine(net, t, x0, eps, start, parts, opts["mip_gap"], note, t0)
    if event.is_set() and res.status == "time_limit":
        res.status = "interrupted"  # stopped by the caller, not by the clock
    res.relative = bool(relative)
    return res


def _start(net, t, x0, box: _Box, seed: int, deadline: float) -> np.ndarray:
    """The worst of the design itself and a short gradient ascent inside the box."""
    cands = box.snap(
        np.vstack([x0, ascent(net, t, box.lower, box.upper, seed=seed, deadline=deadline)])
    )
    vals = np.abs(net.forward(cands) - t).sum(axis=1)
    return cands[int(np.argmax(vals))]


def _merged_trace(parts: list[_Part]) -> list[TracePoint]:
    """The parts' traces in order, each later point kept no worse than what came before it
    (the worst design found and the smallest bound so far both hold)."""
    out: list[TracePoint] = []
    inc, bnd = -np.inf, np.inf
    for p in parts:
        for pt in p.trace:
            inc, bnd = max(inc, pt.incumbent), min(bnd, pt.bound)
            out.append(TracePoint(pt.seconds, inc, bnd, pt.source, pt.nodes))
    return out


def _combine(net, t, x0, eps, start, parts: list[_Part], mip_gap, note, t0) -> RobustnessResult:
    """One result from the searches that ran: the worst design, the least bound."""
    cands = [start] + [p.x for p in parts if p.x is not None]
    vals = [float(np.abs(net.forward(x) - t).sum()) for x in cands]
    i = int(np.argmax(vals))
    worst, objective = cands[i], vals[i]
    bound = max(min(p.bound for p in parts), objective)
    gap = relative_gap(bound, objective) if np.isfinite(bound) else float("inf")
    status = parts[-1].status
    if status in ("time_limit", "interrupted") and gap <= max(mip_gap, 1e-9) * 1.0001:
        status = "optimal"
    if status == "optimal" and gap > max(mip_gap, 1e-9) * 1.0001:
        status = "time_limit"
    if len(parts) == 2:
        first = parts[0]
        how = "the MILP certified it" if status == "optimal" else "neither certified it"
        msg = f"branch-and-bound ({first.nodes} nodes, {first.message}), then the MILP; {how}"
        note = f"{note}; {msg}" if note else msg
    return RobustnessResult(
        status=status,
        design=x0,
        nominal=float(np.abs(net.forward(x0) - t).sum()),
        objective=objective,
        bound=bound,
        gap=gap,
        worst_design=worst,
        prediction=net.forward(worst),
        seconds=time.perf_counter() - t0,
        eps=float(eps),
        binaries=int(sum(p.binaries for p in parts)),
        trace=_merged_trace(parts),
        message=note,
        method="+".join(p.method for p in parts),
        nodes=int(sum(p.nodes for p in parts)),
    )


def _worst_case_row(item, network, target, eps, lower, upper, options) -> dict:
    i, x = item
    r = worst_case(network, x, target, eps, lower, upper, **options)
    return {
        "index": i,
        "objective": r.nominal,
        "worst": r.objective,
        "bound": r.bound,
        "gap": r.gap,
        "status": r.status,
        "result": r,
    }


def rank_designs(
    network, designs, target, eps, lower=0.0, upper=1.0, client=None, **options
) -> list[dict]:
    """Certified worst cases of several candidate designs, most robust first.

    Returns one row per design: ``index``, ``objective`` (nominal L1 error), ``worst`` (certified
    worst case), ``bound``, ``gap``, ``status``.  With a Dask ``client`` each design is one task
    on its workers (:func:`nsmlib.scaleout.run_tasks`).
    """
    from nsmlib.tasks import run_tasks

    net = read_network(network)
    items = list(enumerate(np.atleast_2d(np.asarray(designs, dtype=np.float64))))
    shared = dict(network=net, target=target, eps=eps, lower=lower, upper=upper, options=options)
    rows = [row for _, row in run_tasks(_worst_case_row, items, client, shared)]
    return sorted(rows, key=lambda row: (row["bound"], row["worst"], row["index"]))
