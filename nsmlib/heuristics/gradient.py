r"""A short batched multi-start gradient search on the design (a starting point for the MILP).

Each start :math:`u \in [0, 1]^n` parametrises :math:`x = \underline x + u \odot
(\overline x - \underline x)`; Adam minimises :math:`\|F(x) - t\|_1` for all starts at once and
projects :math:`u` back onto the box after every step, and onto the design's linear rows (a fixed
total, :math:`A x \le b`, :math:`A x = b`; :meth:`nsmlib.design.rows.LinearRows.project`) when
they are given.  Seeded, on the CPU, bounded in time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass
class GradientResult:
    x: np.ndarray
    objective: float
    seconds: float
    iterations: int
    starts: int


def gradient_search(
    network,
    target: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    starts: int = 64,
    iterations: int = 400,
    lr: float = 0.05,
    time_budget: float = 2.0,
    seed: int = 0,
    patience: int = 40,
    rows=None,
) -> GradientResult:
    """Best design of a batched Adam search, re-evaluated in float64.

    Parameters
    ----------
    starts
        Number of random starts in one batch.
    iterations
        Upper limit on Adam steps.
    lr
        Adam learning rate in the unit cube's coordinates.
    time_budget
        Wall seconds after which the search stops.
    patience
        Stop when the best objective has not improved by 1e-7 (relative) for this many steps.
    rows
        A :class:`~nsmlib.design.rows.LinearRows`: every iterate is projected onto it.
    """
    import torch

    from nsmlib.heuristics.adam import Adam

    t0 = time.perf_counter()
    lo = np.array(lower, dtype=np.float64)  # copies: torch wants writable arrays
    up = np.array(upper, dtype=np.float64)
    t = np.asarray(target, dtype=np.float64)
    gen = torch.Generator().manual_seed(int(seed))
    net = network.to_torch(torch.float32)
    lo_t = torch.as_tensor(lo, dtype=torch.float32)
    span = torch.as_tensor(up - lo, dtype=torch.float32)
    tt = torch.as_tensor(t, dtype=torch.float32)
    u = torch.rand(starts, network.input_size, generator=gen, dtype=torch.float32)
    u[0] = 0.5  # the box centre is always one start
    rows = rows if rows is not None and rows.m else None
    if rows is not None:
        rows.project_unit(u, lo, up)
    u.requires_grad_(True)
    opt = Adam([u], lr=lr)
    best = np.inf
    best_u = u.detach()[0].clone()
    stale = 0
    it = 0
    for step in range(1, iterations + 1):
        it = step
        opt.zero_grad()
        loss = (net(lo_t + u * span) - tt).abs().sum(dim=1)
        det = loss.detach()
        i = int(torch.argmin(det))
        cur = float(det[i])
        if not np.isfinite(best) or cur < best - 1e-7 * max(1.0, abs(best)):
            best, best_u, stale = cur, u.detach()[i].clone(), 0
        else:
            stale += 1
        if stale >= patience or time.perf_counter() - t0 > time_budget:
            break
        loss.sum().backward()
        opt.step()
        with torch.no_grad():
            u.clamp_(0.0, 1.0)
            if rows is not None:
                rows.project_unit(u, lo, up)
    x = np.clip(lo + best_u.double().numpy() * (up - lo), lo, up)
    obj = float(np.abs(network.forward(x) - t).sum())
    return GradientResult(x, obj, time.perf_counter() - t0, it, starts)
