r"""MILP-based bound tightening (the paper's Algorithm 1), staged and in parallel.

For layer :math:`l` and each neuron :math:`j` still unstable after interval and LP bounds,

.. math::

    l_j = \min\, W^l_j v^{l-1} + b^l_j, \qquad u_j = \max\, W^l_j v^{l-1} + b^l_j
    \quad \text{s.t. the big-M MILP of layers } 1..l-1 \text{ and the design constraints,}

each solve limited to ``t_max`` seconds.  The bound kept is the solver's **dual bound**, never its
incumbent: a stopped minimisation's incumbent is above the true minimum and would cut off real
designs, while its dual bound is below it, so the interval stays sound at any time limit.  The
design constraints (selection, grids, sums) are part of every solve, which is what makes these
bounds much tighter than the box alone would allow.

Neurons of one layer are independent: with a Dask ``client`` they are solved as one task each on
its workers (:func:`nsmlib.scaleout.run_tasks`), layer by layer; the bounds are the serial run's,
exactly.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib import validate
from nsmlib.bounds.base import NetworkBounds
from nsmlib.bounds.interval import intersect_layer
from nsmlib.bounds.lp import SAFETY, lp_bounds
from nsmlib.errors import InputError
from nsmlib.tasks import run_tasks

MIN_SOLVE = 0.05
"""Seconds below which a neuron's MILP is not started (its bound stays the LP one)."""


def _tighten_layer_milp(network, bounds, space, layer):
    """The MILP of layers ``< layer`` plus the design rows, and the layer's expression."""
    import scipy.sparse as sp

    from nsmlib.formulation.design_rows import RowBuilder, add_design_rows
    from nsmlib.formulation.matrix import build_milp, layer_expression

    m = build_milp(network, bounds, upto_layer=layer)
    M, c = layer_expression(network, m, layer)
    col_lo, col_up, integ = m.col_lower.copy(), m.col_upper.copy(), m.integrality.copy()
    A, rl, ru = m.A, m.row_lower, m.row_upper
    if space is not None and not space.is_box:
        b = RowBuilder(m.num_cols)
        add_design_rows(b, m.x_cols[None, :], space)
        extra = b.ncols - m.num_cols
        D = sp.csr_matrix((b.v, (b.r, b.c)), shape=(len(b.rlo), b.ncols))
        A = sp.vstack([sp.hstack([A, sp.csr_matrix((A.shape[0], extra))]), D], format="csr")
        rl = np.concatenate([rl, b.rlo])
        ru = np.concatenate([ru, b.rup])
        col_lo = np.concatenate([col_lo, b.lo])
        col_up = np.concatenate([col_up, b.up])
        integ = np.concatenate([integ, np.array(b.integ, dtype=np.int8)])
        M = sp.hstack([M, sp.csr_matrix((M.shape[0], extra))], format="csr")
        for i, v in space.fixed.items():
            col_lo[m.x_cols[i]] = col_up[m.x_cols[i]] = v
    return (A, rl, ru, col_lo, col_up, integ), M, c


def _solve_neuron(
    task, model, t_max, deadline: float = np.inf, stop=None
) -> tuple[int, float, float, bool]:
    """Dual bounds of min and max of one pre-activation: ``(j, lower, upper, both_optimal)``;
    each solve gets ``t_max`` seconds at most and none past ``deadline`` (``time.time()``, a
    clock that Dask workers share), where the side keeps its infinite bound; ``stop`` (a
    :class:`threading.Event`, in this process only) interrupts it."""
    from nsmlib.solvers.highs import solve_highs

    j, row, const = task
    A, rl, ru, cl, cu, integ = model
    cost = np.zeros(len(cl))
    cost[row[0]] = row[1]
    out = []
    for sign in (1.0, -1.0):
        left = min(t_max, deadline - time.time())
        if left < MIN_SOLVE or (stop is not None and stop.is_set()):
            out.append(None)
            continue
        out.append(
            solve_highs(sign * cost, A, rl, ru, cl, cu, integ, time_limit=left, threads=1,
                        mip_gap=1e-6, stop=stop)
        )  # fmt: skip
    lo, hi = out
    low = lo.bound + const if lo is not None and np.isfinite(lo.bound) else -np.inf
    up = -hi.bound + const if hi is not None and np.isfinite(hi.bound) else np.inf
    both = lo is not None and hi is not None
    return j, low, up, both and lo.status == "optimal" and hi.status == "optimal"


def _checked_start(network, lower, upper, start: NetworkBounds) -> NetworkBounds:
    """``start`` when it holds on this box: box bounds (no design constraints) of the same box
    and network shape."""
    if not isinstance(start, NetworkBounds):
        raise InputError(f"start must be NetworkBounds (compute_bounds' result), got {start!r}")
    if start.method not in START_METHODS:
        raise InputError(
            f"start bounds by {start.method!r} may hold only on a design space: give bounds by "
            f"one of {START_METHODS}, which hold on the whole box"
        )
    n = network.input_size
    lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), (n,))
    up = np.broadcast_to(np.asarray(upper, dtype=np.float64), (n,))
    if not (np.array_equal(start.input_lower, lo) and np.array_equal(start.input_upper, up)):
        raise InputError("start bounds were computed on another box than [lower, upper]")
    shapes = [(layer.out_features,) for layer in network.layers]
    if [x.shape for x in start.lower] != shapes or [x.shape for x in start.upper] != shapes:
        raise InputError("start bounds belong to a network with other layer sizes")
    return start


#: bound methods whose results hold on the whole box, and so may start the MILP tightening
START_METHODS = ("ibp", "crown", "lp")


def milp_bounds(
    network,
    lower,
    upper,
    space=None,
    t_max: float = 2.0,
    client=None,
    time_budget: float | None = None,
    progress: bool = False,
    stop=None,
    start: NetworkBounds | None = None,
    **unknown,
) -> NetworkBounds:
    """Interval -> LP -> MILP tightening; MILP only for neurons still unstable.

    Parameters
    ----------
    space
        A :class:`~nsmlib.design.DesignSpace` whose constraints every solve respects (its
        :meth:`~nsmlib.design.DesignSpace.bound_box` should equal ``[lower, upper]``).
    t_max
        Seconds per MILP (each of the min and the max).
    client
        A :class:`distributed.Client`: the neurons of a layer become one task each on its
        workers (``None``: solved here, one after the other).
    time_budget
        Total seconds for the LP and MILP stages, honoured to within one HiGHS call's overrun:
        no MILP starts past it and none runs beyond it; the neurons left keep their LP bounds.
    stop
        A :class:`threading.Event`: once set, no further LP or MILP starts (and a running MILP
        solved here is interrupted), as when the budget is spent.
    start
        Box bounds already computed on this same box (method ``"ibp"``, ``"crown"`` or
        ``"lp"``, e.g. ``compute_bounds(net, lower, upper, "lp")``): the tightening starts from
        them and the LP stage is skipped.  Bounds of another box, or of another method, are
        refused (they may not hold here).
    """
    t0 = time.perf_counter()
    t_max = validate.positive(t_max, "t_max")
    if "jobs" in unknown:
        raise InputError("milp bounds take client= (a distributed.Client) instead of jobs=")
    if start is None:
        base = lp_bounds(network, lower, upper, time_budget=time_budget, stop=stop)
    else:
        base = _checked_start(network, lower, upper, start)
    budget = _Budget(t0, time_budget, stop)
    lows = [x.copy() for x in base.lower]
    ups = [x.copy() for x in base.upper]
    solved = optimal = 0
    complete = base.info.get("complete", True)
    for l in range(1, len(network.layers) - 1):
        intersect_layer(network, lows, ups, l)
        uns = np.flatnonzero((lows[l] < 0) & (ups[l] > 0))
        if uns.size == 0:
            continue
        if budget.left() <= MIN_SOLVE:
            complete = False
            break
        n_solved, n_optimal = _tighten_layer_by_milp(
            network, lows, ups, base, space, l, uns, t_max, client, budget, progress
        )
        solved += n_solved
        optimal += n_optimal
        if budget.left() <= MIN_SOLVE:  # later neurons were skipped: the budget is spent
            complete = False
            break
    for l in range(1, len(network.layers)):
        intersect_layer(network, lows, ups, l)
    info = dict(base.info)
    info.update({"milp_neurons": solved, "milp_optimal": optimal, "complete": complete})
    return NetworkBounds(
        lows,
        ups,
        base.input_lower,
        base.input_upper,
        method="milp",
        seconds=time.perf_counter() - t0,
        info=info,
    )


class _Budget:
    """What is left of ``time_budget`` seconds from ``t0`` (infinite without a budget, 0 once
    ``stop`` is set)."""

    def __init__(self, t0: float, time_budget: float | None, stop) -> None:
        self.t0 = t0
        self.time_budget = time_budget
        self.stop = stop

    def left(self) -> float:
        if self.stop is not None and self.stop.is_set():
            return 0.0
        if self.time_budget is None:
            return np.inf
        return self.time_budget - (time.perf_counter() - self.t0)


def _tighten_layer_by_milp(
    network,
    lows: list[np.ndarray],
    ups: list[np.ndarray],
    base: NetworkBounds,
    space,
    l: int,
    uns: np.ndarray,
    t_max: float,
    client,
    budget: _Budget,
    progress: bool,
) -> tuple[int, int]:
    """Tighten the neurons ``uns`` of layer ``l`` in ``lows`` and ``ups`` (in place), by a min
    and a max MILP each over the layers before it and the design rows (:func:`_solve_neuron`,
    one task each with a ``client``), none past the budget: ``(neurons solved, neurons solved
    to optimality on both sides)``.  ``base`` gives the input box."""
    current = NetworkBounds(lows, ups, base.input_lower, base.input_upper)
    model, M, c = _tighten_layer_milp(network, current, space, l)
    tasks = []
    for j in uns:
        row = M.getrow(j)
        tasks.append((int(j), (row.indices, row.data), float(c[j])))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), desc=f"MILP bounds, layer {l}", leave=False)
    deadline = np.inf if budget.time_budget is None else time.time() + budget.left()
    shared = {"model": model, "t_max": t_max, "deadline": deadline}
    if client is None and budget.stop is not None:  # an Event stays in this process
        shared["stop"] = budget.stop
    solved = optimal = 0
    try:
        for _, (j, lo_new, up_new, opt) in run_tasks(_solve_neuron, tasks, client, shared):
            solved += 1
            optimal += int(opt)
            if np.isfinite(lo_new):
                lows[l][j] = max(lows[l][j], lo_new - SAFETY * (1 + abs(lo_new)))
            if np.isfinite(up_new):
                ups[l][j] = min(ups[l][j], up_new + SAFETY * (1 + abs(up_new)))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return solved, optimal
