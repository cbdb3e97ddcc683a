r"""The certified worst case :math:`\max_{x \in B} \|F(x) - t\|_1` by input-splitting
branch-and-bound (the paper's eq. 9 without a MILP).

A *node* is a sub-box :math:`[l, u] \subseteq B`; the search keeps the open nodes in a heap of
their upper bounds, splits the ``batch`` highest in two along one input and bounds all children
in one batched pass of :mod:`nsmlib.bounds.crown`, in numpy float64.

**Upper bound of a node.** One backward pass with the identity as the output specification
(the rows :math:`\pm W^L`, after CROWN bounds of the hidden layers,
:func:`~nsmlib.bounds.crown.layer_bounds`) gives
linear functions :math:`\ell_k(x) \le F_k(x) \le \upsilon_k(x)` on the box, hence

.. math::

    |F_k(x) - t_k| \;\le\; \max\big(\upsilon_k(x) - t_k,\ t_k - \ell_k(x)\big),

and minimised or maximised over the box, :math:`L_k \le F_k \le U_k`.  The plain bound is
:math:`\sum_k \max(U_k - t_k, t_k - L_k)`.  Two valid tightenings are used:

1. *Fixed signs.* Where :math:`L_k \ge t_k` (:math:`U_k \le t_k`) the term is exactly
   :math:`\sigma_k (F_k - t_k)` with :math:`\sigma_k = +1` (:math:`-1`); these terms are summed
   into one specification row :math:`\sigma^\top F`, whose backward bound
   :math:`\sigma^\top F(x) \le \upsilon_\sigma(x)` is never above the sum of the rows' own
   bounds (the relaxation is chosen per neuron for the sum).
2. *Vertices.* :math:`g(x) = \upsilon_\sigma(x) - \sigma^\top t + \sum_{k \text{ open}}
   \max(\upsilon_k(x) - t_k, t_k - \ell_k(x)) \ge \|F(x) - t\|_1` is convex and piecewise
   linear, so its maximum over the box lies at a vertex.  The
   :math:`d` (:data:`~nsmlib.bab.worst_bounds.VERTEX_DIMS`) inputs :math:`D` along which the
   rows vary most, :math:`\sum_r |\lambda_{ri}| (u_i - l_i)`, are enumerated (:math:`2^d`
   vertices :math:`V_D`) and each term :math:`g_r` of :math:`g` is maximised on its own over
   the other inputs :math:`\bar D`, which keeps the bound valid:

   .. math::

       \max_{x \in [l, u]} \|F(x) - t\|_1 \;\le\; \max_{v \in V_D}\ \sum_r
       \max_{x_{\bar D}} g_r(v, x_{\bar D}) .

   On a box where every ReLU is stable :math:`\ell_k = \upsilon_k = F_k`, and with all inputs
   enumerated the bound is the exact maximum, attained at a vertex.

A child's bound is at most its parent's (the child lies inside the parent).

**Lower bound (incumbent).** The box centre, the vertex maximising :math:`g`, and at the root a
short projected gradient ascent batch (:func:`ascent`), every candidate re-simulated in float64;
each new incumbent is improved by exact LPs on its linear piece (:func:`climb`).

**Branching.** Along the input maximising :math:`|\partial g / \partial x_i| (u_i - l_i)` at the
maximising vertex, falling back to the widest relative width when that input is much narrower
than the widest (ratio :data:`WIDTH_RATIO`), at the midpoint.

**Grids.** Inputs on a grid :math:`x_i = o_i + s_i k_i` are supported as in
:mod:`nsmlib.bab.search`: the box is first shrunk onto the grid points inside it (its vertices
are then grid points), a gridded input is split between neighbouring grid points, and a node
without free continuous inputs and with at most :data:`ENUMERATE_POINTS` grid points is
evaluated at all of them (exactly).

**Stopping.** Certified when :math:`\beta - f^* \le \max(\epsilon_{abs}, \epsilon_{rel}
|f^*|)`, :math:`\beta` the largest bound over open and pruned nodes (and :math:`f^*`); a search
stopped by the time limit or the ``stop`` event returns its worst design, :math:`\beta` and the
gap.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import field

import numpy as np

from nsmlib.bab.core import BranchAndBound, OnCore, Search, StopRule, Tolerance, Trace
from nsmlib.bab.threads import blas_threads
from nsmlib.bab.worst_bounds import node_bounds
from nsmlib.bounds.crown import array_net
from nsmlib.design import check_targets
from nsmlib.design.snap import snap_boxes
from nsmlib.errors import DimensionError, InputError
from nsmlib.heuristics.adam import Adam
from nsmlib.heuristics.gradient import loss_and_grad
from nsmlib.result import ABS_GAP, MAXIMISE, Certificate, TracePoint, certificate

ENUMERATE_POINTS = 64
"""A node with no free continuous input and at most this many grid points is evaluated at all
of them."""
WIDTH_RATIO = 4.0
"""Split the widest input instead when the scored one is this many times narrower."""


@certificate
class WorstResult(Certificate):
    r"""The answer of :func:`worst_bab`.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance), ``time_limit`` (time or node limit) or
        ``interrupted`` (``stop`` was set).
    x
        The worst design found ``(n,)``.
    objective
        :math:`\|F(x) - t\|_1` at ``x``, re-simulated by ``network.forward``.
    bound
        No design of the box exceeds it (:math:`\ge` ``objective``).
    gap
        :func:`~nsmlib.result.relative_gap` of ``bound`` over ``objective``.
    nodes
        Boxes bounded or enumerated.
    seconds
        Wall time.
    trace
        Every improvement of incumbent or bound (``source="bab"``).
    message
        What stopped the search.
    """

    status: str
    x: np.ndarray
    objective: float
    bound: float
    gap: float
    nodes: int
    seconds: float
    trace: list[TracePoint] = field(default_factory=list)
    message: str = ""


def ascent(
    network,
    target: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    starts: int = 32,
    iters: int = 150,
    seed: int = 0,
    deadline: float = np.inf,
) -> np.ndarray:
    r"""Designs ``(starts + 2, n)`` from a batched projected Adam ascent of
    :math:`\|F(x) - t\|_1` on the box (the first start at the centre), with both corners
    :math:`\underline x, \overline x`; it stops early at ``deadline`` (``time.perf_counter``)."""
    rng = np.random.default_rng(int(seed))
    span = upper - lower
    t = np.asarray(target, dtype=np.float64)
    u = rng.random((starts, lower.size))
    u[0] = 0.5
    adam = Adam([u], lr=0.1)
    for it in range(iters):
        if it % 10 == 0 and time.perf_counter() >= deadline:
            break
        _, grad = loss_and_grad(network.layers, lower + u * span, t)
        adam.ascend([grad * span])
        np.clip(u, 0.0, 1.0, out=u)
    return np.vstack([lower + u * span, lower, upper])


def climb(network, x, target, lower, upper, max_pieces: int = 4) -> tuple[np.ndarray, float]:
    r"""Improve a worst design by exact LPs on its linear piece.

    With the activation pattern and the signs :math:`\sigma = \mathrm{sign}(F(x) - t)` of
    ``x`` fixed, :math:`F(x) = A x + c` on the piece :math:`P` and
    :math:`\max_{x' \in P \cap [l, u]} \sigma^\top (A x' + c - t)` is one LP whose optimum
    :math:`x'` has :math:`\|F(x') - t\|_1 \ge \sigma^\top (F(x') - t) \ge \|F(x) - t\|_1`;
    repeated from :math:`x'` (a new piece or new signs) while it improves.  Inputs with
    ``lower == upper`` stay put.  Returns the design and its objective (float64 forward pass).
    """
    from nsmlib.heuristics.polish import piece_maps
    from nsmlib.solvers.highs import solve_highs

    t = np.asarray(target, dtype=np.float64)
    best_x = np.asarray(x, dtype=np.float64).copy()
    best = float(np.abs(network.forward(best_x) - t).sum())
    for _ in range(max_pieces):
        pattern = network.activation_pattern(best_x)
        maps = piece_maps(network, pattern)
        A_out, c_out = maps[-1]
        sigma = np.where(A_out @ best_x + c_out >= t, 1.0, -1.0)
        side = [np.where(s, 1.0, -1.0) for s in pattern]  # (2 s - 1) (A x + c) >= 0
        rows = [g[:, None] * A for (A, _), g in zip(maps[:-1], side, strict=True)]
        rhs = [-g * c for (_, c), g in zip(maps[:-1], side, strict=True)]
        rows, rhs = rows or [np.zeros((0, lower.size))], rhs or [np.zeros(0)]
        out = solve_highs(
            -(sigma @ A_out),
            np.vstack(rows),
            np.concatenate(rhs),
            np.full(sum(r.shape[0] for r in rows), np.inf),
            lower,
            upper,
            np.zeros(lower.size, dtype=np.int8),
            time_limit=5.0,
            threads=1,
        )
        if out.values is None:
            break
        xs = np.clip(out.values, lower, upper)
        val = float(np.abs(network.forward(xs) - t).sum())
        if not val > best + 1e-12 * (1.0 + best):
            break
        best_x, best = xs, val
    return best_x, best


class Grid:
    """Grid inputs :math:`x_i = o_i + s_i k_i` (``steps[i] = 0``: continuous)."""

    def __init__(self, origin: np.ndarray, steps: np.ndarray) -> None:
        self.origin, self.steps = origin, steps
        self.on = steps > 0
        self.any = bool(self.on.any())

    def snap(self, X: np.ndarray, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Rows of ``X`` clipped into their boxes, gridded inputs rounded onto the grid
        (:func:`~nsmlib.design.snap.snap_boxes`)."""
        return snap_boxes(X, lo, up, self.origin, self.steps)

    def shrink(self, lo: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The smallest box holding every grid point of ``[lo, up]``."""
        if not self.any:
            return lo, up
        g, o, s = self.on, self.origin, np.where(self.on, self.steps, 1.0)
        k_lo = np.ceil((lo - o) / s - 1e-9)
        k_up = np.floor((up - o) / s + 1e-9)
        if np.any(g & (k_lo > k_up)):
            i = int(np.flatnonzero(g & (k_lo > k_up))[0])
            raise InputError(f"no grid point of input {i} lies in [{lo[i]:g}, {up[i]:g}]")
        return np.where(g, o + k_lo * s, lo), np.where(g, o + k_up * s, up)

    def free(self, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Inputs that may still be split, ``(B, n)``."""
        return (up - lo) > np.where(self.on, 0.5 * self.steps, 0.0)

    def points(self, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Grid points per box, ``inf`` where a continuous input is free."""
        w = up - lo
        cont = ((w > 0) & ~self.on).any(axis=1)
        counts = np.where(self.on, np.round(w / np.where(self.on, self.steps, 1.0)) + 1, 1.0)
        return np.where(cont, np.inf, counts.prod(axis=1))

    def all_points(self, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Every grid point of one box without free continuous inputs, ``(m, n)``."""
        axes = [
            lo[i] + self.steps[i] * np.arange(int(round((up[i] - lo[i]) / self.steps[i])) + 1)
            if self.on[i] and up[i] > lo[i]
            else np.array([lo[i]])
            for i in range(lo.size)
        ]
        X = np.array(np.meshgrid(*axes, indexing="ij")).reshape(lo.size, -1).T
        return self.snap(X, lo[None], up[None])


class _WorstSearch(OnCore, Search):
    """The worst case's own part of :class:`~nsmlib.bab.core.BranchAndBound` (which keeps the
    boxes in a max-heap of their upper bounds): a node is ``(lo, up, data)``, its children are
    bounded in one batch by :func:`~nsmlib.bab.worst_bounds.node_bounds`, and each new
    incumbent is climbed (:func:`climb`)."""

    def __init__(self, network, t, grid: Grid, *, mip_gap, abs_gap, batch, t0, trace=None):
        self.network, self.net = network, array_net(network)
        self.t = t
        self.grid = grid
        self.t0 = t0
        self.core = BranchAndBound(
            self, sense=MAXIMISE, tol=Tolerance(mip_gap, abs_gap), batch=batch, trace=trace
        )
        self.climbed = -np.inf

    # -- state (incumbent, x, nodes: core.OnCore) -----------------------------------------
    def objective(self, X: np.ndarray) -> np.ndarray:
        return np.abs(self.net.forward(X) - self.t).sum(-1)

    def offer(self, X: np.ndarray) -> None:
        """Take the worst row of ``X`` as incumbent if it beats the current one."""
        vals = self.objective(X)
        i = int(np.argmax(vals))
        self.core.offer(X[i].copy(), float(vals[i]))

    def candidates(self, core: BranchAndBound) -> None:
        """Improve a new incumbent by :func:`climb` over the box (gridded inputs kept)."""
        if self.x is None or self.incumbent <= self.climbed:
            return
        keep = self.grid.on | (self.root_up <= self.root_lo)
        lo = np.where(keep, self.x, self.root_lo)
        up = np.where(keep, self.x, self.root_up)
        if np.all(lo == up):
            self.climbed = self.incumbent
            return
        x, _ = climb(self.network, self.x, self.t, lo, up)
        self.offer(x[None])
        self.climbed = self.incumbent

    # -- the search -------------------------------------------------------------------------
    def branch(self, core: BranchAndBound, parents: list) -> list:
        """Both halves of each box; a child starts from its parent's bound."""
        kids = []
        for bound, (lo, up, data) in parents:
            d, left_up, right_lo = self._split(lo, up, data["slope"])
            lu, rl = up.copy(), lo.copy()
            lu[d], rl[d] = left_up, right_lo
            kids += [(lo, lu, bound, data), (rl, up, bound, data)]
        return kids

    def _split(self, lo, up, slope) -> tuple[int, float, float]:
        r"""Split input :math:`\arg\max_i |\partial_i g| (u_i - l_i)` among the free ones."""
        free = self.grid.free(lo[None], up[None])[0]
        w = up - lo
        rel = np.where(free, w / self.root_width, -1.0)
        score = np.where(free, np.abs(slope) * w, -1.0)
        d = int(np.argmax(score)) if score.max() > 0 else int(np.argmax(rel))
        if rel[d] * WIDTH_RATIO < rel.max():
            d = int(np.argmax(rel))
        if self.grid.on[d]:
            o, s = self.grid.origin[d], self.grid.steps[d]
            k = np.floor((np.round((lo[d] - o) / s) + np.round((up[d] - o) / s)) / 2)
            return d, float(o + k * s), float(o + (k + 1) * s)
        mid = 0.5 * (lo[d] + up[d])
        return d, float(mid), float(mid)

    def bound(self, core: BranchAndBound, boxes: list) -> None:
        """Enumerate the small gridded boxes, bound the others (one batch), push or prune."""
        lo = np.stack([b[0] for b in boxes])
        up = np.stack([b[1] for b in boxes])
        exact = self.grid.points(lo, up) <= ENUMERATE_POINTS
        for i in np.flatnonzero(exact):
            X = self.grid.all_points(lo[i], up[i])
            vals = self.objective(X)
            self.offer(X)
            core.close(float(vals.max()))
        rest = np.flatnonzero(~exact)
        if not rest.size:
            return
        xl, xu = lo[rest], up[rest]
        prior = None
        if all(boxes[i][3] is not None for i in rest):
            prior = tuple(
                [np.stack([boxes[i][3]["prior"][side][k] for i in rest]) for k in layers]
                for side, layers in ((0, range(self.n_relu)), (1, range(self.n_relu)))
            )
        nb = node_bounds(self.net, xl, xu, self.t, prior=prior)
        cands = self.grid.snap(
            np.vstack([nb.vertex, 0.5 * (lo[rest] + up[rest])]),
            np.vstack([lo[rest], lo[rest]]),
            np.vstack([up[rest], up[rest]]),
        )
        self.offer(cands)
        for j, i in enumerate(rest):
            bound = min(float(nb.value[j]), boxes[i][2])
            # copies, so that a batch's arrays die with its last open box
            data = {
                "slope": nb.slope[j],
                "prior": tuple([p[j].copy() for p in side] for side in nb.prior),
            }
            core.settle(bound, (lo[i], up[i], data))

    def start(self, lo: np.ndarray, up: np.ndarray, starts: np.ndarray) -> None:
        self.root_lo, self.root_up = lo, up
        self.root_width = np.where(up > lo, up - lo, 1.0)
        self.n_relu = self.net.num_layers - 1
        self.offer(self.grid.snap(starts, lo[None], up[None]))
        self.core.bound_nodes([(lo, up, np.inf, None)])
        self.candidates(self.core)


def worst_bab(
    network,
    target,
    lower,
    upper,
    *,
    steps=None,
    origin=None,
    time_limit: float = 60.0,
    mip_gap: float = 1e-4,
    abs_gap: float = ABS_GAP,
    batch: int = 64,
    threads: int | None = 1,
    seed: int = 0,
    starts=None,
    ascent_starts: int = 32,
    stop: threading.Event | None = None,
    on_progress: Callable[[TracePoint], None] | None = None,
    max_nodes: int | None = None,
) -> WorstResult:
    r"""Certified :math:`\max_{x \in [l, u]} \|F(x) - t\|_1` by best-first input splitting
    (see :mod:`nsmlib.bab.worst`).

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    target
        ``(K,)``.
    lower, upper
        The box ``(n,)`` (for robustness: the :math:`\epsilon`-box around a design).
    steps, origin
        Grid steps per input (``0``: continuous) and the grid's origin (default ``lower``):
        gridded inputs range over :math:`o_i + s_i \mathbb Z` inside the box.
    time_limit
        Wall seconds, checked between batches (the root's gradient ascent included).
    mip_gap, abs_gap
        Stop once :math:`\beta - f^* \le \max(\epsilon_{abs}, \epsilon_{rel} |f^*|)`.
    batch
        Boxes split per step (each gives two children, bounded together).
    threads
        BLAS threads during the search (:func:`~nsmlib.bab.threads.blas_threads`).
    seed
        Seeds the root's gradient ascent.
    starts
        Designs ``(m, n)`` offered as first incumbents (snapped into the box).
    ascent_starts
        Starts of the root's gradient ascent (``0``: none).
    stop
        Once set, the search returns its worst design and bound (status ``interrupted``).
    on_progress
        Called with a :class:`~nsmlib.result.TracePoint` whenever incumbent or bound improves.
    max_nodes
        Stop after this many boxes (status ``time_limit``).
    """
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    if not time_limit > 0:
        raise InputError(f"time limit must be positive, got {time_limit!r}")
    t = check_targets(network, target)[0]
    n = network.input_size
    lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), (n,)).copy()
    up = np.broadcast_to(np.asarray(upper, dtype=np.float64), (n,)).copy()
    if np.any(lo > up) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(up))):
        raise InputError("the box needs finite bounds with lower <= upper")
    s = np.zeros(n) if steps is None else np.asarray(steps, dtype=np.float64).reshape(-1)
    if s.size != n:
        raise DimensionError(f"steps has {s.size} entries but the network takes {n} inputs")
    if not np.all(np.isfinite(s) & (s >= 0)):
        raise InputError("grid steps must be finite and non-negative (0: continuous)")
    o = lo.copy() if origin is None else np.asarray(origin, dtype=np.float64).reshape(-1)
    grid = Grid(np.broadcast_to(o, (n,)).copy(), s)
    lo, up = grid.shrink(lo, up)
    with blas_threads(threads):
        trace = Trace(sense=MAXIMISE, t0=t0, emit=on_progress)
        search = _WorstSearch(
            network, t, grid, mip_gap=mip_gap, abs_gap=abs_gap, batch=batch, t0=t0, trace=trace
        )
        cands = [0.5 * (lo + up)[None]]
        if starts is not None:
            cands.append(np.atleast_2d(np.asarray(starts, dtype=np.float64)))
        if ascent_starts > 0:
            cut = t0 + 0.2 * time_limit
            cands.append(ascent(network, t, lo, up, ascent_starts, seed=seed, deadline=cut))
        search.start(lo, up, np.vstack(cands))
        search.core.record()
        reason = search.core.run(StopRule(deadline=deadline, max_nodes=max_nodes, stop=stop))
    return _result(network, t, search, reason, abs_gap, t0)


def _result(network, t, search: _WorstSearch, reason, abs_gap, t0) -> WorstResult:
    core = search.core
    x = search.x
    objective = float(np.abs(network.forward(x) - t).sum())
    bound = max(core.bound(), objective)
    status, message = core.status(reason)
    return WorstResult(
        status=status,
        x=x,
        objective=objective,
        bound=bound,
        gap=Certificate.gap_of(objective, bound, abs_gap, MAXIMISE),
        nodes=core.nodes,
        seconds=time.perf_counter() - t0,
        trace=core.trace.points,
        message=message,
    )
