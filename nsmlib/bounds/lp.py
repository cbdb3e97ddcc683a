r"""LP-based bound tightening, layer by layer.

For layer :math:`l` and each neuron :math:`j` still unstable under interval bounds, solve

.. math::

    \min / \max \; W^l_j v^{l-1} + b^l_j \quad \text{s.t. the LP relaxation of layers }
    1..l-1 \text{ and the design box,}

where each unstable ReLU of an earlier layer is replaced by its triangle relaxation
:math:`h \ge 0,\ h \ge a,\ h \le u (a - l) / (u - l)`.  The LP optimum is a sound bound; it is
widened by a small safety margin against solver tolerances and intersected with the interval
bound.  The next layer's interval bounds are propagated from the tightened ones before its LPs.

A time budget keeps the cost predictable: once it is spent, the remaining neurons keep their
interval bounds, which are sound too.
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.bounds.base import NetworkBounds, check_box
from nsmlib.bounds.interval import intersect_layer, interval_bounds

SAFETY = 1e-7


def _lp_solver(milp):
    from nsmlib.solvers.highs import new_highs

    h = new_highs()
    A = milp.A
    h.passModel(
        milp.num_cols,
        milp.num_rows,
        int(A.nnz),
        2,
        1,
        0.0,
        np.zeros(milp.num_cols),
        milp.col_lower,
        milp.col_upper,
        milp.row_lower,
        milp.row_upper,
        A.indptr.astype(np.int32),
        A.indices.astype(np.int32),
        A.data.astype(np.float64),
        np.zeros(milp.num_cols, dtype=np.int32),
    )
    return h


def _optimum(h, cost: np.ndarray, idx: np.ndarray, seconds: float | None = None) -> float | None:
    import highspy

    h.changeColsCost(idx.size, idx.astype(np.int32), cost)
    if seconds is not None:  # an LP cut short keeps the neuron's previous (sound) bound
        h.setOptionValue("time_limit", float(max(seconds, 0.01)))
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return float(h.getInfo().objective_function_value)


def lp_bounds(
    network,
    lower,
    upper,
    time_budget: float | None = None,
    progress: bool = False,
    outputs: bool = False,
    start: NetworkBounds | None = None,
    stop=None,
    **_,
) -> NetworkBounds:
    """Tighten interval bounds with one pair of LPs per unstable neuron.

    Parameters
    ----------
    time_budget
        Wall seconds after which tightening stops (``None``: no limit).
    progress
        Show a tqdm bar over layers.
    outputs
        Tighten the output layer too (every output; its bounds are the big-M constants of the
        robustness MILP).
    start
        Sound bounds of the same box to start from (``auto`` passes CROWN's), intersected with
        the interval bounds: neurons they already stabilise need no LP, and every LP is
        tighter for the tighter layers before it.
    stop
        A :class:`threading.Event`: once set (Ctrl-C, a caller's stop), tightening stops as
        when the budget is spent.
    """
    t0 = time.perf_counter()
    clock = _Clock(t0, time_budget, stop)
    lo_in, up_in = check_box(network, lower, upper)
    lows, ups = _start_bounds(network, lo_in, up_in, start)
    tightened = 0
    lps = 0
    complete = True
    layers = range(1, len(network.layers) - (0 if outputs else 1))
    if progress:
        from tqdm.auto import tqdm

        layers = tqdm(layers, desc="LP bounds", leave=False)
    for l in layers:
        # interval bounds of layer l from the (tightened) layer l-1
        intersect_layer(network, lows, ups, l)
        last = l == len(network.layers) - 1
        uns = np.arange(lows[l].size) if last else np.flatnonzero((lows[l] < 0) & (ups[l] > 0))
        if uns.size == 0:
            continue
        if clock.spent():
            complete = False
            break
        n_lps, n_tightened, complete = _tighten_layer(
            network, lows, ups, lo_in, up_in, l, uns, clock
        )
        lps += n_lps
        tightened += n_tightened
        if not complete:
            break
    if complete and clock.spent():
        complete = False  # an LP may have been cut short by the budget: not to be cached
    # propagate intervals through whatever was not tightened, and to the output
    for l in range(1, len(network.layers)):
        intersect_layer(network, lows, ups, l)
    return NetworkBounds(
        lows,
        ups,
        lo_in,
        up_in,
        method="lp",
        seconds=time.perf_counter() - t0,
        info={"lps": lps, "stabilised": tightened, "complete": complete},
    )


class _Clock:
    """The budget of a tightening that started at ``t0``: :meth:`spent` once ``time_budget``
    seconds have passed or ``stop`` is set, :meth:`left` the seconds that remain."""

    def __init__(self, t0: float, time_budget: float | None, stop) -> None:
        self.t0 = t0
        self.time_budget = time_budget
        self.stop = stop

    def spent(self) -> bool:
        if self.stop is not None and self.stop.is_set():
            return True
        return self.time_budget is not None and time.perf_counter() - self.t0 > self.time_budget

    def left(self) -> float | None:
        if self.time_budget is None:
            return None
        return self.time_budget - (time.perf_counter() - self.t0)


def _start_bounds(
    network, lo_in: np.ndarray, up_in: np.ndarray, start: NetworkBounds | None
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Interval bounds of the box, intersected with ``start``'s where given (copies, to be
    tightened in place)."""
    b = interval_bounds(network, lo_in, up_in)
    lows = [x.copy() for x in b.lower]
    ups = [x.copy() for x in b.upper]
    if start is not None:
        for l in range(len(lows)):
            lows[l] = np.maximum(lows[l], start.lower[l])
            ups[l] = np.maximum(np.minimum(ups[l], start.upper[l]), lows[l])
    return lows, ups


def _tighten_layer(
    network,
    lows: list[np.ndarray],
    ups: list[np.ndarray],
    lo_in: np.ndarray,
    up_in: np.ndarray,
    l: int,
    uns: np.ndarray,
    clock: _Clock,
) -> tuple[int, int, bool]:
    """Tighten the neurons ``uns`` of layer ``l`` in place, by a min and a max LP each over the
    relaxation of the layers before it: ``(LPs solved, neurons stabilised, complete)``, with
    ``complete`` false when the budget ran out before the last neuron."""
    from nsmlib.formulation.matrix import build_milp, layer_expression

    current = NetworkBounds(lows, ups, lo_in, up_in)
    milp = build_milp(network, current, upto_layer=l, relax=True)
    M, m = layer_expression(network, milp, l)
    h = _lp_solver(milp)
    prev = np.zeros(0, dtype=np.int64)
    lps = tightened = 0
    for j in uns:
        if clock.spent():
            return lps, tightened, False
        row = M.getrow(j)
        idx = row.indices
        # reset the previous objective's columns, set this neuron's
        all_idx = np.union1d(prev, idx)
        cost = np.zeros(all_idx.size)
        pos = np.searchsorted(all_idx, idx)
        cost[pos] = row.data
        v_min = _optimum(h, cost, all_idx, clock.left())
        v_max = _optimum(h, -cost, all_idx, clock.left())
        lps += 2
        prev = idx
        if v_min is not None:
            lo_new = v_min + m[j]
            lows[l][j] = max(lows[l][j], lo_new - SAFETY * (1.0 + abs(lo_new)))
        if v_max is not None:
            up_new = -v_max + m[j]
            ups[l][j] = min(ups[l][j], up_new + SAFETY * (1.0 + abs(up_new)))
        if lows[l][j] >= 0 or ups[l][j] <= 0:
            tightened += 1
    return lps, tightened, True
