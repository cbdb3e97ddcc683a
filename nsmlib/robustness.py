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
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from nsmlib import validate
from nsmlib.bounds import compute_bounds
from nsmlib.bounds.base import check_box
from nsmlib.design import check_targets
from nsmlib.errors import DimensionError, InputError
from nsmlib.formulation.matrix import build_milp
from nsmlib.io import read_network
from nsmlib.result import TracePoint, relative_gap
from nsmlib.solvers.highs import solve_highs


@dataclass
class RobustnessResult:
    """The certified worst case of a design.

    Attributes
    ----------
    objective
        :math:`\\|F(x_w) - t\\|_1` at the worst design found (re-simulated).
    bound
        No perturbation in the box exceeds this (the MILP's dual bound).
    nominal
        :math:`\\|F(\\hat x) - t\\|_1` of the design itself.
    message
        Notes on the options (threads capped at the cores, an ``eps`` that covers the box).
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
            "binaries": int(self.binaries),
            "trace": [p.as_dict() for p in self.trace],
            "message": self.message,
        }


def _ascent(network, t, lo, up, starts=32, iters=150, seed=0) -> np.ndarray:
    """A quick batched gradient ascent of the L1 deviation inside the box (an incumbent)."""
    import torch

    gen = torch.Generator().manual_seed(seed)
    net = network.to_torch(torch.float32)
    lo_t = torch.as_tensor(lo, dtype=torch.float32)
    span = torch.as_tensor(up - lo, dtype=torch.float32)
    tt = torch.as_tensor(t, dtype=torch.float32)
    u = torch.rand(starts, len(lo), generator=gen)
    u[0] = 0.5
    u.requires_grad_(True)
    opt = torch.optim.Adam([u], lr=0.1)
    for _ in range(iters):
        opt.zero_grad()
        loss = -(net(lo_t + u * span) - tt).abs().sum()
        loss.backward()
        opt.step()
        with torch.no_grad():
            u.clamp_(0.0, 1.0)
    cand = np.vstack([lo + u.detach().double().numpy() * (up - lo), lo, up])
    vals = np.abs(network.forward(cand) - t).sum(axis=1)
    return cand[int(np.argmax(vals))]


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
) -> RobustnessResult:
    """The provably worst L1 deviation from ``target`` within ``eps`` of ``design``."""
    t0 = time.perf_counter()
    net = read_network(network)
    t = check_targets(net, target)[0]
    x0 = np.asarray(design, dtype=np.float64).reshape(-1)
    if x0.size != net.input_size:
        raise DimensionError(f"design has {x0.size} entries but the network takes {net.input_size}")
    if not np.all(np.isfinite(x0)):
        raise InputError("the design holds NaN or infinite values")
    eps = validate.positive(eps, "eps")
    time_limit = validate.time_limit(time_limit, "time limit")
    threads, note = validate.threads(threads)
    mip_gap = validate.gap(mip_gap)
    lo_box, up_box = check_box(net, lower, upper)
    if np.any(x0 < lo_box - 1e-9) or np.any(x0 > up_box + 1e-9):
        raise InputError("the design lies outside the design box")
    if np.all(x0 - eps <= lo_box) and np.all(x0 + eps >= up_box):
        covers = (
            f"eps {eps:g} reaches past the design box on every side: "
            "the worst case is over the whole box"
        )
        note = f"{note}; {covers}" if note else covers
    lo = np.maximum(lo_box, x0 - eps)
    up = np.minimum(up_box, x0 + eps)
    # the output bounds are the big-M constants of |y - t|: tighten them too
    opts = {"time_budget": min(5.0, 0.25 * time_limit)}
    if bounds in ("auto", "lp"):
        opts["outputs"] = True
    b = compute_bounds(net, lo, up, bounds, cache=False, **opts)
    m = build_milp(net, b, target=t)
    y_lo, y_up = b.lower[-1] - t, b.upper[-1] - t
    free = np.flatnonzero((y_lo < 0) & (y_up > 0))
    M = 2 * np.maximum(np.abs(y_lo), np.abs(y_up))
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
    for kk in np.flatnonzero(~((y_lo < 0) & (y_up > 0))):
        e, y = m.e_cols[kk], m.y_cols[kk]
        sign = 1.0 if y_lo[kk] >= 0 else -1.0  # e = sign (y - t)
        rows += [r, r]
        cols += [e, y]
        vals += [1.0, -sign]
        rlo.append(-np.inf)
        rup.append(-sign * t[kk])
        r += 1
    extra = sp.csr_matrix((vals, (rows, cols)), shape=(r, ncol + free.size))
    A = sp.vstack([sp.hstack([m.A, sp.csr_matrix((m.num_rows, free.size))]), extra], format="csr")
    c = np.concatenate([-m.c, np.zeros(free.size)])
    col_lo = np.concatenate([m.col_lower, np.zeros(free.size)])
    col_up = np.concatenate([m.col_upper, np.ones(free.size)])
    integ = np.concatenate([m.integrality, np.ones(free.size, dtype=np.int8)])
    x_start = _ascent(net, t, lo, up, seed=seed)
    if np.abs(net.forward(x0) - t).sum() > np.abs(net.forward(x_start) - t).sum():
        x_start = x0
    p = m.point(net, x_start, t)
    d = net.forward(x_start) - t
    start = np.concatenate([p, (d[free] >= 0).astype(float)])
    trace: list[TracePoint] = []
    out = solve_highs(
        c,
        A,
        np.concatenate([m.row_lower, rlo]),
        np.concatenate([m.row_upper, rup]),
        col_lo,
        col_up,
        integ,
        time_limit=max(0.1, t0 + time_limit - time.perf_counter()),
        threads=threads,
        mip_gap=mip_gap,
        start=start,
        on_progress=lambda pt: trace.append(
            TracePoint(pt.seconds, -pt.incumbent, -pt.bound, pt.source)
        ),
    )
    cands = [x_start]
    if out.values is not None:
        cands.append(np.clip(out.values[m.x_cols], lo, up))
    vals_ = [float(np.abs(net.forward(x) - t).sum()) for x in cands]
    i = int(np.argmax(vals_))
    worst, objective = cands[i], vals_[i]
    bound = -out.bound if np.isfinite(out.bound) else np.inf
    bound = max(bound, objective)
    gap = relative_gap(bound, objective) if np.isfinite(bound) else float("inf")
    status = out.status
    if status in ("time_limit", "interrupted") and gap == 0.0:
        status = "optimal"
    if status == "optimal" and gap > max(mip_gap, 1e-9) * 1.0001:
        status = "time_limit"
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
        binaries=int(integ.sum()),
        trace=trace,
        message=note,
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
    from nsmlib.scaleout.client import run_tasks

    net = read_network(network)
    items = list(enumerate(np.atleast_2d(np.asarray(designs, dtype=np.float64))))
    shared = dict(network=net, target=target, eps=eps, lower=lower, upper=upper, options=options)
    rows = [row for _, row in run_tasks(_worst_case_row, items, client, shared)]
    return sorted(rows, key=lambda row: (row["bound"], row["worst"], row["index"]))
