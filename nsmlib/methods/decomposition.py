r"""The method ``decomposition``: material selection (the paper's eq. 6) certified subset by subset.

With a selection limit :math:`D` shared by the targets :math:`t^1, \dots, t^k`,

.. math::

    \min_{\substack{x^1, \dots, x^k \in \mathcal X \\ |\bigcup_j \mathrm{supp}\, x^j| \le D}}
    \sum_{j=1}^k \|F(x^j) - t^j\|_1 = \min_{S \in \mathcal S} f(S), \qquad
    f(S) = \sum_{j=1}^k \min_{x \in B_S} \|F(x) - t^j\|_1,

with :math:`B_S` the design space with every input outside :math:`S` at 0.  The subsets
:math:`\mathcal S` (:func:`candidate_subsets`) have size :math:`D` when 0 is feasible for every
free input (a smaller support lies in a larger subset's box), else every size :math:`0..D`;
inputs fixed non-zero are in every subset and count towards :math:`D`, inputs fixed to 0 in none.

1. **Root bounds**, every (subset, target) box in a few batched passes: the branch-and-bound's
   root bound on the box of :math:`B_S` (lower = upper = 0 outside :math:`S`), CROWN layer
   bounds (:func:`nsmlib.bounds.crown.layer_bounds`) and the sign-vector bound
   :math:`\|F(x) - t\|_1 \ge s^\top (F(x) - t)` (:func:`nsmlib.bab.objective.objective_bound`);
   :math:`\underline f(S) = \sum_j \underline f_j(S)`.  CROWN on a subset's box already sees
   the zeros outside :math:`S`; no separate first-layer interval bound is used.
2. **Incumbent** :math:`f^\star`: every box's centre, a seeded grid of points in it and its CROWN
   corner against every target, the :data:`POLISH_SUBSETS` best subsets' points polished
   exactly (:func:`nsmlib.heuristics.polish.polish`).  Subsets with :math:`\underline f(S) \ge
   f^\star - \tau`, :math:`\tau = \max(\epsilon_{abs}, \epsilon_{rel} |f^\star|)`, are pruned.
3. **Refinement rounds** over the open subsets: each (subset, target) box that can matter is
   split in two (along :math:`\arg\max_i |\lambda_i| (u_i - l_i)`, as the branch-and-bound) and
   the halves bounded in one pass; a box with :math:`\beta + \sum_{j' \ne j} \underline
   f_{j'}(S) \ge f^\star - \tau` is not split again.  Rounds end when one prunes fewer than
   :data:`REFINE_MIN_PRUNED` of the open subsets, or after :data:`REFINE_SHARE` of the time.
4. **Branch-and-bound waves**, best bound first: :func:`nsmlib.bab.branch_and_bound` on
   :math:`B_S` from the subset's best points, stopped once its bound reaches :math:`f^\star -
   \tau`; a wave is one subset here, two per worker on a Dask client
   (:func:`nsmlib.tasks.run_tasks`, tasks :func:`solve_subset`).  Subsets whose bound
   reached :math:`f^\star - \tau` meanwhile are pruned.

**Certificate.** :math:`\beta = \min(f^\star, \min_S \underline f(S)) \le \min_S f(S)`, each
subset's bound the best of its boxes' and its branch-and-bound's; the gap is
:func:`nsmlib.result.relative_gap`.  A fixed total and linear rows are passed on to the
branch-and-bound; where it refuses them (:class:`~nsmlib.bab.UnsupportedByBab`) the MILP answers
the whole problem and says why.  Root bounds not reached within the time limit stay 0.
``auto``'s rule for this method is in :mod:`nsmlib.methods.auto`.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from nsmlib.bab import core as _core
from nsmlib.design.snap import snap_boxes
from nsmlib.errors import InputError
from nsmlib.methods.answer import answer
from nsmlib.methods.options import SolveClock, SolveOptions
from nsmlib.methods.subsets import (
    candidate_subsets,
    count_subsets,
    subset_boxes,
    subset_layout,
    subset_space,
)
from nsmlib.result import Certificate, InversionResult, TracePoint, relative_gap

DECOMPOSITION_MAX_SUBSETS = 20_000
"""``auto`` decomposes a selection problem of at most this many subsets."""
DECOMPOSITION_LIMIT = 200_000
"""The most subsets the method takes at all (their boxes are held in memory)."""
BOUND_STEPS, BATCH = 10, 8192
"""Ascent steps of the sign-vector bound per box (as the search's nodes); boxes per pass."""
SAMPLE_ROWS, SAMPLE_MIN, SAMPLE_MAX = 250_000, 9, 256
"""Points the root's incumbent search evaluates in all, and per subset at least and at most."""
POLISH_SUBSETS = 8
"""Subsets whose best points are polished exactly for the first incumbent."""
REFINE_SHARE, REFINE_MIN_PRUNED, REFINE_MAX_CELLS = 0.8, 0.1, 65_536
"""Refinement: its share of the time limit, the least share of the open subsets a round must
prune to be followed by another, the most boxes one round bounds."""
SUBSET_SHARE, SUBSET_MIN_SECONDS = 0.5, 1.0
"""One subset's branch-and-bound gets this share of the time left, at least this many seconds."""
OPEN, ROOT, REFINED, QUEUE, SOLVED = range(5)
"""Subset states: open; pruned at the root, by refined bounds, in the queue; searched."""


# -- batched bounds and evaluations ---------------------------------------------------------
class _Bounder:
    """Batched root bounds and evaluations of boxes, each against its own target."""

    def __init__(self, network, targets: np.ndarray, space) -> None:
        from nsmlib.bounds.crown import array_net

        self.net = array_net(network)
        self.T = np.asarray(targets, dtype=np.float64)
        self.origin, self.steps, self.rows = space.lower, space.steps, space.linear_rows()

    def bound(self, lo: np.ndarray, up: np.ndarray, tj: np.ndarray, deadline: float = np.inf):
        r"""``(bound, lam, corner)`` of :math:`\min_{x \in [l, u]} \|F(x) - t^j\|_1` per box;
        boxes not reached by ``deadline`` keep the bound 0 (valid, and the time limit holds).
        Called through the core's node-bound hook (:meth:`_Decomposition.bound`)."""
        from nsmlib.bab.objective import objective_bound
        from nsmlib.bounds.crown import layer_bounds

        vals, lams, corners = [], [], []
        for a in range(0, len(lo), BATCH):
            if time.perf_counter() > deadline:
                rest = len(lo) - a
                vals.append(np.zeros(rest))
                lams.append(np.zeros((rest, lo.shape[1])))
                corners.append(lo[a:].copy())
                continue
            xl, xu = lo[a : a + BATCH], up[a : a + BATCH]
            t = self.T[tj[a : a + BATCH]]
            lb = layer_bounds(self.net, xl, xu)
            s0 = np.sign(self.net.forward(0.5 * (xl + xu)) - t)
            ob = objective_bound(self.net, lb, xl, xu, t, s0, steps=BOUND_STEPS)
            vals.append(np.maximum(ob.value, 0.0))
            lams.append(ob.lam)
            corners.append(ob.corner)
        return np.concatenate(vals), np.concatenate(lams), np.concatenate(corners)

    def snap(self, X: np.ndarray, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Points clipped into their boxes, gridded inputs on their grid
        (:func:`~nsmlib.design.snap.snap_boxes`)."""
        return snap_boxes(X, lo, up, self.origin, self.steps)

    def feasible(self, X: np.ndarray) -> np.ndarray:
        """Which points satisfy the space's linear rows (the box is the caller's)."""
        A, rlo, rup, _ = self.rows
        if not A.size:
            return np.ones(len(X), dtype=bool)
        ax = X @ A.T
        ok = np.all(ax >= rlo - 1e-9 * (1 + np.abs(rlo)), axis=1)
        return ok & np.all(ax <= rup + 1e-9 * (1 + np.abs(rup)), axis=1)

    def errors(self, X: np.ndarray, j: np.ndarray | None = None) -> np.ndarray:
        """:math:`\\|F(x) - t^j\\|_1` of every point against every target, ``(m, k)``, or
        against its own target ``j[m]``, ``(m,)``; ``inf`` where a linear row is violated."""
        Y = self.net.forward(X)
        if j is None:
            E = np.stack([np.abs(Y - t).sum(-1) for t in self.T], axis=1)
            E[~self.feasible(X)] = np.inf
            return E
        e = np.abs(Y - self.T[j]).sum(-1)
        return np.where(self.feasible(X), e, np.inf)


def _unit_points(d: int, count: int, seed: int) -> np.ndarray:
    """Points of :math:`[0, 1]^d`: the centre, then a grid of about ``count`` points (a seeded
    uniform sample where a grid would be too coarse)."""
    if d == 0:
        return np.zeros((1, 0))
    m, centre = max(2, int(np.floor(count ** (1.0 / d) + 1e-9))), np.full((1, d), 0.5)
    if m**d > 2 * count:
        return np.vstack([centre, np.random.default_rng(seed).random((count, d))])
    g = np.linspace(0.0, 1.0, m)
    return np.vstack([centre, np.array(np.meshgrid(*[g] * d, indexing="ij")).reshape(d, -1).T])


# -- the state of the decomposition --------------------------------------------------------
class _Cells:
    """A batch of (subset, target) boxes for the node-bound hook, which fills ``value``,
    ``lam`` and ``corner``."""

    def __init__(self, lo, up, j, deadline: float = np.inf) -> None:
        self.lo, self.up, self.j, self.deadline = lo, up, j, deadline
        self.value = self.lam = self.corner = None

    def __len__(self) -> int:
        return len(self.lo)


class _Decomposition(_core.Search):
    """Subsets, their per-target bounds and best points, the open boxes of the refinement.

    The incumbent (its value and subset), the tolerance, the box count and the certificate's
    gap are those of a :class:`~nsmlib.bab.core.BranchAndBound` (:attr:`core`), and every box
    bound goes through its node-bound hook (:meth:`bound`).  During the refinement the open
    subsets are this state's own vector (:attr:`state`), whose bounds rise in place, many at
    once, as their boxes are refined; the waves then take them from a
    :class:`~nsmlib.bab.core.Frontier`, best bound first (:func:`_frontier`)."""

    def __init__(self, problem, options: SolveOptions) -> None:
        self.problem, self.options, self.space = problem, options, problem.space
        self.T, self.k = problem.targets, len(problem.targets)
        if (S := count_subsets(self.space)) > DECOMPOSITION_LIMIT:  # before listing them
            raise InputError(
                f"{S} subsets are over the decomposition's limit of {DECOMPOSITION_LIMIT}; "
                "use method='milp'"
            )
        self.subsets = candidate_subsets(self.space)
        self.lo, self.up = subset_boxes(self.space, self.subsets)
        self.bounder = _Bounder(problem.network, self.T, self.space)
        self.lb = np.zeros((S, self.k))  # per-target lower bounds
        self.best = np.full((S, self.k), np.inf)  # per-target best values
        self.best_x = np.repeat(self.lo[:, None, :], self.k, axis=1)  # (S, k, n)
        self.state, self.bab_bound = np.full(S, OPEN), np.full(S, -np.inf)
        self.core = _core.BranchAndBound(
            self, tol=_core.Tolerance(options.mip_gap, options.abs_gap), floor=0.0
        )
        self.cells: dict[str, np.ndarray] = {}  # the open boxes of every (subset, target)
        self.dead = np.full((S, self.k), np.inf)  # least bound of the boxes dropped
        self.nodes = self.cut_off = 0  # the subsets' branch-and-bound nodes; cut off there
        self.deadline = time.perf_counter() + float(options.time_limit)

    # -- bounds and incumbents ---------------------------------------------------------------
    @property
    def incumbent(self) -> float:
        return self.core.incumbent.value

    @property
    def inc_subset(self) -> int:
        """The incumbent's subset (``-1`` before the first)."""
        return -1 if self.core.incumbent.x is None else int(self.core.incumbent.x)

    @property
    def boxes(self) -> int:
        """Boxes bounded (the core's node count)."""
        return self.core.nodes

    def tol(self) -> float:
        """:math:`\\tau = \\max(\\epsilon_{abs}, \\epsilon_{rel} |f^\\star|)` (the core's)."""
        return self.core.tau()

    def bound_boxes(self, lo, up, j, deadline: float = np.inf):
        """``(bound, lam, corner)`` per box, through the core's node-bound hook."""
        cells = _Cells(lo, up, j, deadline)
        self.core.bound_nodes(cells)
        return cells.value, cells.lam, cells.corner

    def bound(self, core, cells: _Cells) -> None:
        """The node-bound hook: one batched pass of :class:`_Bounder` over the boxes."""
        cells.value, cells.lam, cells.corner = self.bounder.bound(
            cells.lo, cells.up, cells.j, cells.deadline
        )

    def subset_bound(self) -> np.ndarray:
        """:math:`\\underline f(S)` per subset (the branch-and-bound's where it ran)."""
        return np.maximum(self.lb.sum(axis=1), self.bab_bound)

    def lower_bound(self) -> float:
        """The certified bound :math:`\\min(f^\\star, \\min_S \\underline f(S))`."""
        b = self.subset_bound().min() if len(self.subsets) else np.inf
        return max(float(min(b, self.incumbent)), 0.0)

    def offer(self, s: np.ndarray, j: np.ndarray, X: np.ndarray, v: np.ndarray) -> None:
        """Points ``X`` of subsets ``s`` with values ``v`` for targets ``j``; keeps the best."""
        order = np.lexsort((v, j, s))  # per (s, j) the smallest value comes first
        s, j, X, v = s[order], j[order], X[order], v[order]
        first = np.ones(len(s), dtype=bool)
        first[1:] = (s[1:] != s[:-1]) | (j[1:] != j[:-1])
        s, j, X, v = s[first], j[first], X[first], v[first]
        better = v < self.best[s, j]
        self.best[s[better], j[better]] = v[better]
        self.best_x[s[better], j[better]] = X[better]
        self._update_incumbent()

    def _update_incumbent(self) -> None:
        score = self.best.sum(axis=1)
        i = int(np.argmin(score))
        self.core.offer(i, float(score[i]), eps=1e-12)

    def prune(self, state: int) -> int:
        """Mark open subsets whose bound reached :math:`f^\\star - \\tau`; returns how many."""
        hit = (self.state == OPEN) & self.core.prunable(self.subset_bound())
        self.state[hit] = state
        return int(hit.sum())

    # -- stage 1 and 2: the root -------------------------------------------------------------
    def root(self) -> None:
        """Root bounds of every (subset, target) box and the cheap incumbent."""
        S, k = len(self.subsets), self.k
        s, j = np.repeat(np.arange(S), k), np.tile(np.arange(k), S)
        lo, up = self.lo[s], self.up[s]
        val, lam, corner = self.bound_boxes(lo, up, j, self.deadline)
        self.lb = val.reshape(S, k).copy()
        self.cells = {"s": s, "j": j, "lo": lo, "up": up, "bound": val, "lam": lam}
        self._sample()
        corner = self.bounder.snap(corner, lo, up)
        self.offer(s, j, corner, self.bounder.errors(corner, j))
        self._polish_best()

    def _sample(self) -> None:
        """The centre and a grid of points of every subset's box, against every target."""
        per = int(np.clip(SAMPLE_ROWS // len(self.subsets), SAMPLE_MIN, SAMPLE_MAX))
        free = [[v for v in m if v not in self.space.fixed] for m in self.subsets]
        for d in sorted({len(f) for f in free}):
            idx = np.array([i for i, f in enumerate(free) if len(f) == d])
            U = _unit_points(d, per, self.options.seed)
            P, k = len(U), self.k
            step = max(1, BATCH * 4 // P)
            for part in (idx[a : a + step] for a in range(0, len(idx), step)):
                lo, up = np.repeat(self.lo[part], P, axis=0), np.repeat(self.up[part], P, axis=0)
                X = lo.copy()
                if d:
                    rows = np.arange(len(X))[:, None]
                    c = np.repeat(np.array([free[i] for i in part]), P, axis=0)
                    X[rows, c] += np.tile(U, (len(part), 1)) * (up[rows, c] - lo[rows, c])
                X = self.bounder.snap(X, lo, up)
                E = self.bounder.errors(X).reshape(len(part), P, k)
                pick = (np.arange(len(part))[:, None] * P + E.argmin(axis=1)).reshape(-1)
                j = np.tile(np.arange(k), len(part))
                self.offer(np.repeat(part, k), j, X[pick], E.reshape(-1, k)[pick, j])

    def _polish_best(self) -> None:
        """Exact polish of the best points of the :data:`POLISH_SUBSETS` best subsets."""
        from nsmlib.heuristics.polish import polish

        space, network = self.space, self.problem.network
        if space.linear_rows()[3] or not self.options.do_polish:
            return
        for s in np.argsort(self.best.sum(axis=1))[:POLISH_SUBSETS]:
            if space.grid is not None and (space.grid[list(self.subsets[s])] > 0).any():
                continue
            for j in np.flatnonzero(np.isfinite(self.best[s])):
                res = polish(network, self.best_x[s, j], self.T[j], self.lo[s], self.up[s], 5)
                xp = np.clip(res.x, self.lo[s], self.up[s])
                v = float(np.abs(network.forward(xp) - self.T[j]).sum())
                if v < self.best[s, j] - 1e-12:
                    self.best[s, j], self.best_x[s, j] = v, xp
        self._update_incumbent()

    # -- stage 3: refinement ------------------------------------------------------------------
    def refine(self, until: float, report) -> int:
        """Refinement rounds until they stop paying (see the module); returns the rounds."""
        rounds = 0
        rule = _core.StopRule(deadline=until, stop=self.options.stop)
        while not rule.reason(0):
            open_before = int((self.state == OPEN).sum())
            if open_before <= 1 or not self._drop_cells():
                break
            if not self._split_round():
                break
            rounds += 1
            pruned = self.prune(REFINED)
            report("decomposition")
            if pruned < REFINE_MIN_PRUNED * open_before:
                break
        self._drop_cells()
        return rounds

    def _drop_cells(self) -> int:
        """Forget boxes that cannot matter (their subset pruned, or their bound with the other
        targets' bounds at :math:`f^\\star - \\tau`), keeping their bounds in ``dead``;
        returns the boxes left."""
        c = self.cells
        if not len(c["s"]):
            return 0
        others = self.lb.sum(axis=1)[c["s"]] - self.lb[c["s"], c["j"]]
        keep = (self.state[c["s"]] == OPEN) & ~self.core.prunable(c["bound"] + others)
        np.minimum.at(self.dead, (c["s"][~keep], c["j"][~keep]), c["bound"][~keep])
        self.cells = {key: v[keep] for key, v in c.items()}
        return int(keep.sum())

    def _split_round(self) -> bool:
        """Split the open boxes of the best-bound subsets (at most :data:`REFINE_MAX_CELLS`
        halves) and bound the halves; ``False`` when nothing can be split."""
        c = self.cells
        dims, left_up, right_lo = self._branch(c)
        can = dims >= 0
        if not can.any():
            return False
        rank = np.argsort(np.argsort(self.subset_bound()))[c["s"]]
        take = np.flatnonzero(can)[np.argsort(rank[can], kind="stable")][: REFINE_MAX_CELLS // 2]
        rest = np.setdiff1d(np.arange(len(c["s"])), take)
        idx = np.concatenate([take, take])
        lo, up = c["lo"][idx].copy(), c["up"][idx].copy()
        m, rows = len(take), np.arange(len(take))
        up[rows, dims[take]] = left_up[take]
        lo[m + rows, dims[take]] = right_lo[take]
        s, j = c["s"][idx], c["j"][idx]
        val, lam, corner = self.bound_boxes(lo, up, j)
        val = np.maximum(val, c["bound"][idx])
        kids = {"s": s, "j": j, "lo": lo, "up": up, "bound": val, "lam": lam}
        self.cells = c = {key: np.concatenate([c[key][rest], kids[key]]) for key in c}
        lb = self.dead.copy()
        np.minimum.at(lb, (c["s"], c["j"]), c["bound"])
        self.lb = np.where((self.state == OPEN)[:, None], np.maximum(self.lb, lb), self.lb)
        X = np.vstack(
            [self.bounder.snap(corner, lo, up), self.bounder.snap(0.5 * (lo + up), lo, up)]
        )
        jj = np.concatenate([j, j])
        self.offer(np.concatenate([s, s]), jj, X, self.bounder.errors(X, jj))
        return True

    def _branch(self, c: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split input per box (``-1``: none left), the left half's upper end and the right
        half's lower end (neighbouring grid points on a grid, the midpoint otherwise)."""
        lo, up, steps, rows = c["lo"], c["up"], self.bounder.steps, np.arange(len(c["lo"]))
        grid, w = steps > 0, up - lo
        free = w > np.where(grid, 0.5 * steps, 0.0)
        width = self.space.upper - self.space.lower
        rel = np.where(free, w / np.where(width > 0, width, 1.0), -1.0)
        score = np.where(free, np.abs(c["lam"]) * w, -1.0)
        d, widest = np.argmax(score, axis=1), np.argmax(rel, axis=1)
        flat = score[rows, d] <= 0.0
        d = np.where(flat | (rel[rows, d] * 4.0 < rel[rows, widest]), widest, d)
        d = np.where(free.any(axis=1), d, -1)
        dd = np.maximum(d, 0)
        a, b = lo[rows, dd], up[rows, dd]
        left, right, g = 0.5 * (a + b), 0.5 * (a + b), grid[dd]
        if g.any():
            st, org = steps[dd][g], self.bounder.origin[dd][g]
            k = np.floor((np.round((a[g] - org) / st) + np.round((b[g] - org) / st)) / 2)
            left[g], right[g] = org + k * st, org + (k + 1) * st
        return d, left, right


# -- stage 4: one subset's branch-and-bound (a task) ---------------------------------------
class _CutoffEvent(threading.Event):
    """Set when the subset's bound reaches the cutoff, or when the caller's event is set."""

    def __init__(self, outer: threading.Event | None) -> None:
        super().__init__()
        self.outer = outer

    def is_set(self) -> bool:
        return super().is_set() or (self.outer is not None and self.outer.is_set())


def solve_subset(item, network, targets, space, settings, stop=None) -> dict:
    """One task: :func:`nsmlib.bab.branch_and_bound` on :math:`B_S` for ``item = (index,
    members, cutoff, seconds, start)``, stopped once its bound reaches ``cutoff``; a plain dict
    of what the state needs back."""
    from nsmlib.bab import branch_and_bound

    index, members, cutoff, seconds, start = item
    event = _CutoffEvent(stop)

    def progress(pt: TracePoint) -> None:
        if pt.bound >= cutoff:
            event.set()

    t0 = time.perf_counter()
    res = branch_and_bound(
        network, targets, subset_space(space, members), time_limit=max(0.05, seconds),
        mip_gap=settings["mip_gap"], abs_gap=settings["abs_gap"], start=start,
        on_progress=progress, stop=event, seed=settings["seed"],
        threads=settings["threads"], record_tree=False,
    )  # fmt: skip
    own_gap = relative_gap(res.objective, res.bound, settings["abs_gap"])  # its own target
    cut_off = res.status == "interrupted" and res.bound >= cutoff and own_gap > settings["mip_gap"]
    return {
        "index": index, "status": res.status, "x": res.x, "objective": res.objective,
        "bound": res.bound, "nodes": res.nodes, "cut_off": bool(cut_off),
        "message": res.message, "seconds": time.perf_counter() - t0,
    }  # fmt: skip


def _waves(dec: _Decomposition, clock: SolveClock, client, report) -> str:
    """Process the open subsets best bound first; returns why it stopped (``""``: done)."""
    from nsmlib.tasks import run_tasks

    problem, options = dec.problem, dec.options
    workers = 1 if client is None else max(1, len(client.scheduler_info().get("workers", {})))
    size = 1 if client is None else 2 * workers
    settings = {"mip_gap": options.mip_gap, "abs_gap": options.abs_gap, "seed": options.seed,
                "threads": options.threads or 1}  # fmt: skip
    shared = dict(network=problem.network, targets=dec.T, space=dec.space, settings=settings)
    if client is None:
        shared["stop"] = options.stop
    frontier = _frontier(dec)
    rule = _core.StopRule(deadline=clock.deadline - 0.05, stop=options.stop)
    while True:
        dec.prune(QUEUE)
        if not (dec.state == OPEN).any():
            return ""
        why = rule.reason(0)
        if why:
            return why
        left = clock.remaining()
        seconds = min(left, max(SUBSET_MIN_SECONDS, SUBSET_SHARE * left))
        cutoff = dec.incumbent - dec.tol()
        wave: list[int] = []
        while frontier and len(wave) < size:
            _, sub = frontier.pop()
            if dec.state[sub] == OPEN:  # else pruned meanwhile
                wave.append(sub)
        items = [
            (s, dec.subsets[s], cutoff, seconds,
             dec.best_x[s].copy() if np.isfinite(dec.best[s]).all() else None)
            for s in wave
        ]  # fmt: skip
        for _, out in run_tasks(solve_subset, items, client, shared):
            _take(dec, out)
            report("bab")
            if options.stopped:
                break


def _frontier(dec: _Decomposition) -> _core.Frontier:
    """The open subsets in a :class:`~nsmlib.bab.core.Frontier` by bound, ties by the sum of
    their best values, then by index.  Their keys do not move during the waves: only a solved
    subset's bound and best values change."""
    queue = np.flatnonzero(dec.state == OPEN)
    bound = dec.subset_bound()
    frontier = _core.Frontier()
    for s in queue[np.lexsort((dec.best[queue].sum(axis=1), bound[queue]))]:
        frontier.push(bound[s], int(s))
    return frontier


def _take(dec: _Decomposition, out: dict) -> None:
    """A subset's branch-and-bound result into the state (an infeasible :math:`B_S` reports
    the bound ``inf``)."""
    s, j = out["index"], np.arange(dec.k)
    dec.state[s], dec.nodes = SOLVED, dec.nodes + int(out["nodes"])
    dec.cut_off += int(out["cut_off"])
    dec.bab_bound[s] = max(dec.bab_bound[s], float(out["bound"]))
    if out["x"] is not None:
        X = np.asarray(out["x"], dtype=np.float64)
        dec.offer(np.full(dec.k, s), j, X, dec.bounder.errors(X, j))


# -- the method -----------------------------------------------------------------------------
def _fallback(problem, options, clock, why: str) -> InversionResult:
    from nsmlib.methods.milp import solve_milp

    res = solve_milp(problem, options, clock)
    res.message = f"{why}; the MILP answered the whole problem" + (
        f" ({res.message})" if res.message else ""
    )
    return res


def solve_decomposition(
    problem, options: SolveOptions, clock: SolveClock | None = None, client=None
) -> InversionResult:
    """Material selection by decomposition over subsets (see the module); ``client`` (or
    ``options.client``) runs the branch-and-bound waves on Dask workers."""
    from nsmlib.bab import UnsupportedByBab
    from nsmlib.bab.solver import check_supported
    from nsmlib.bab.threads import blas_threads

    clock = clock or SolveClock(options)
    client = client if client is not None else getattr(options, "client", None)
    if problem.space.select is None:
        raise InputError("the decomposition needs a selection limit (select=D); use method='auto'")
    if problem.has_model:
        return _fallback(problem, options, clock, "the Pyomo model was touched")
    try:  # the subsets' spaces first: whatever the search refuses goes to the MILP at once
        check_supported(subset_space(problem.space, subset_layout(problem.space)[0]))
        with blas_threads(options.threads):
            return _decompose(problem, options, clock, client)
    except UnsupportedByBab as exc:
        return _fallback(problem, options, clock, str(exc))


def _decompose(problem, options, clock, client) -> InversionResult:
    dec = _Decomposition(problem, options)
    dec.deadline = min(dec.deadline, clock.deadline)  # the solve's one deadline
    trace = _core.Trace(eps=1e-12, clock=clock.elapsed, emit=clock.emit)

    def report(source: str) -> None:  # a trace point whenever incumbent or bound improves
        trace.record(dec.incumbent, dec.lower_bound(), dec.boxes + dec.nodes, source)

    dec.root()
    dec.prune(ROOT)
    report("decomposition")
    rounds = dec.refine(clock.budget.stage("refine", share=REFINE_SHARE).deadline, report)
    clock.timings["bounds"] = t = clock.elapsed()
    reason = _waves(dec, clock, client, report)
    clock.timings["bab"] = clock.elapsed() - t
    return _answer(dec, clock, reason, rounds)


def _answer(dec: _Decomposition, clock, reason: str, rounds: int) -> InversionResult:
    from nsmlib.bounds import compute_bounds

    problem, options = dec.problem, dec.options
    xs = None if dec.inc_subset < 0 else dec.best_x[dec.inc_subset].copy()
    bound = dec.lower_bound()
    if xs is None and np.isinf(dec.subset_bound()).all():  # every B_S proven empty
        status, bound = "infeasible", np.inf
    else:
        gap = Certificate.gap_of(dec.incumbent, bound, options.abs_gap)
        status = "optimal" if gap <= max(options.mip_gap, 1e-9) * 1.0001 else "time_limit"
        if status != "optimal" and reason == "stopped":
            status = "interrupted"
    n = np.bincount(dec.state, minlength=5)
    plural = "" if rounds == 1 else "s"
    message = (
        f"{len(dec.subsets)} subsets bounded: {n[ROOT]} pruned at the root, {n[REFINED]} by "
        f"refined bounds ({rounds} round{plural}), {n[QUEUE]} in the queue, {n[SOLVED]} solved "
        f"by branch-and-bound ({dec.cut_off} cut off at the incumbent), {n[OPEN]} left open"
    )
    if reason:
        message += f"; {reason}"
    own = None
    if xs is not None:  # the method's own outputs: its float64 forward pass
        own = dec.bounder.net.forward(np.asarray(xs, dtype=np.float64))
    unstable = compute_bounds(problem.network, *problem.space.bound_box(), "crown")
    return answer(
        problem, clock, status, xs, bound, "decomposition", message, own=own,
        abs_gap=options.abs_gap, binaries=0, unstable=unstable.unstable_per_layer(),
        bounds_method="crown", nodes=dec.boxes + dec.nodes,
    )  # fmt: skip
