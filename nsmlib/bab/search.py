r"""One best-first branch-and-bound search over input boxes, for one target.

:class:`Search` runs on :class:`nsmlib.bab.core.BranchAndBound`, which keeps the open boxes
by their lower bound; each round takes up to ``batch`` of the lowest, splits each in two along
one input and bounds all children in one batched pass of :mod:`nsmlib.bounds.crown`; it stops
when the incumbent :math:`f^*` and the least open bound :math:`\beta` satisfy
:math:`f^* - \beta \le \max(\epsilon_{abs}, \epsilon_{rel} |f^*|)`.

Linear design rows (a fixed total, :math:`A_{ub} x \le b_{ub}`, :math:`A_{eq} x = b_{eq}`;
:mod:`nsmlib.design.rows`) enter in four places: every new box is narrowed by propagation and
closed as ``infeasible`` when the rows cannot hold on it; its bound is the Lagrangian bound over
the box and the rows (:mod:`nsmlib.bab.objective`); candidate designs are projected onto the rows
and the grid before they are evaluated (one that stays infeasible is dropped); and the exact LP of
a stable piece, and the polishing of incumbents, carry the rows.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from nsmlib.bab import core as _core
from nsmlib.bab.objective import objective_bound
from nsmlib.bab.tree import Node, Tree
from nsmlib.bounds.crown import ArrayNet, ArrayRows, layer_bounds
from nsmlib.design.snap import snap_boxes
from nsmlib.heuristics.lattice import lattice_descent
from nsmlib.heuristics.polish import polish, solve_piece

ENUMERATE_POINTS = 64
"""A node with no free continuous input and at most this many grid points is evaluated at all
of them (status ``point``)."""

LP_SLACK = 1e-9
"""Relative slack taken off an LP's optimum before it serves as a bound (LP tolerances)."""

RELU_SPLIT_INPUTS = 8
"""With ``split="auto"``, a node with more free continuous inputs than this splits a ReLU
instead of an input (boxes in many dimensions shrink too slowly to become linear; gridded inputs
do not count: their boxes end in a few grid points, which input splits reach much sooner)."""

ROOT_SAMPLES = 1024
"""Seeded uniform designs of the root box evaluated as first incumbents (one batched forward
pass): deep nets are constant on whole regions, and a reachable target there is hit exactly by
a sample long before a gradient step or a box split gets into that region."""

RELU_BOUND_STEPS = 50
"""Ascent steps of the node bound on boxes with fixed ReLU phases (their multipliers
:math:`\beta` start at 0 and need them: on a 12-input net, 10 steps left the bound at 40 % of
the optimum after 20 s, 50 certified it in 2 s)."""

SPLITS = ("auto", "input", "relu")
r"""What a node may split: ``input`` (a box in two), ``relu`` (an unstable neuron's two phases,
:math:`z_i \le 0` and :math:`z_i \ge 0`, on the same box) or ``auto`` (ReLUs beyond
:data:`RELU_SPLIT_INPUTS` free continuous inputs)."""


class Search(_core.OnCore, _core.Search):
    """The inversion's own part of :class:`~nsmlib.bab.core.BranchAndBound` for one target
    (the core, :attr:`core`, keeps the open boxes, the incumbent, the tolerance and the stop
    rule): a node is ``(node, info)``, a :class:`~nsmlib.bab.tree.Node` and what its parent
    passes on (``None`` at the root).

    Parameters
    ----------
    net
        The network's arrays (:class:`~nsmlib.bounds.crown.ArrayNet`).
    target
        ``(K,)``.
    lower, upper
        The design box with fixed inputs already collapsed (``lower == upper``).
    origin, steps
        Grid origin and step per input (step 0: continuous).
    tree
        Where nodes are recorded (``None``: nothing kept beyond the open nodes).
    rows
        The design's linear rows (:class:`~nsmlib.design.rows.LinearRows`), or ``None``.
    split
        One of :data:`SPLITS`.
    """

    def __init__(
        self,
        net: ArrayNet,
        target: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        origin: np.ndarray,
        steps: np.ndarray,
        *,
        mip_gap: float,
        abs_gap: float,
        batch: int,
        t0: float,
        tree: Tree | None,
        target_index: int = 0,
        bound_steps: int = 10,
        lr: float = 0.1,
        branching: str = "hybrid",
        ratio: float = 4.0,
        rows=None,
        split: str = "auto",
        seed: int = 0,
        samples: int = ROOT_SAMPLES,
    ) -> None:
        self.net = net
        self.network = net.network
        self.t = np.asarray(target, dtype=np.float64)
        self.lower, self.upper = lower, upper
        self.origin, self.steps = origin, steps
        self.grid = steps > 0
        self.root_width = np.where(upper > lower, upper - lower, 1.0)
        self.t0 = t0
        self.tree = tree
        self.target_index = target_index
        self.bound_steps = bound_steps
        self.lr = lr
        self.branching, self.ratio = branching, ratio
        self.split = split
        # the bound's hidden coefficients rank neurons for ReLU splits: kept only if any can come
        cont = (~self.grid & (upper > lower)).sum()
        self.relu_splits = split == "relu" or (split == "auto" and cont > RELU_SPLIT_INPUTS)
        self.seed, self.samples = seed, int(samples)
        self.sizes = [w.shape[0] for w in net.W[:-1]]
        self.rows = rows if rows is not None and rows.m else None
        self.trows = ArrayRows.of(self.rows)
        self.core = _core.BranchAndBound(
            self, tol=_core.Tolerance(mip_gap, abs_gap), batch=batch, floor=0.0
        )
        self.started = False
        self.root_unstable: list[int] | None = None
        self.polish_until = np.inf
        """No polishing LP of an incumbent starts after this :func:`time.perf_counter` time
        (the search's own deadline, set by :func:`~nsmlib.bab.solver.branch_and_bound`)."""
        self.deadline = np.inf
        """No exact LP of a stable piece starts after this :func:`time.perf_counter` time
        (none at the root; the target's share of the time limit after it)."""
        self._ids = itertools.count()

    # -- the core's state (incumbent, x, nodes: core.OnCore) ---------------------------------
    def tol(self) -> float:
        return self.core.tau()

    def lower_bound(self) -> float:
        """Certified lower bound: least bound over open and closed leaves, and the incumbent
        (0 before :meth:`start`: a target the time limit left unsearched)."""
        return self.core.bound() if self.started else 0.0

    def certified(self) -> bool:
        """Gap within tolerance, or nothing left open (every leaf closed by bound or exactly)."""
        return self.started and self.core.certified()

    def snap(self, X: np.ndarray, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Round gridded inputs to the grid and clip into the boxes (rows of ``lo``/``up``,
        :func:`~nsmlib.design.snap.snap_boxes`); with linear rows, project onto them too
        (:meth:`LinearRows.project`)."""
        if self.rows is not None:
            lo, up = np.broadcast_to(lo, X.shape), np.broadcast_to(up, X.shape)
            return self.rows.project(X, lo, up, self.origin, self.steps)
        return snap_boxes(X, lo, up, self.origin, self.steps)

    def free(self, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Inputs that may still be split, ``(B, n)``."""
        w = up - lo
        thresh = np.where(self.grid, 0.5 * self.steps, 0.0)
        return w > thresh

    def grid_points(self, lo: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Grid points per box (``inf`` where a continuous input is free)."""
        w = up - lo
        cont_free = ((w > 0) & ~self.grid).any(axis=1)
        counts = np.where(self.grid, np.round(w / np.where(self.grid, self.steps, 1.0)) + 1, 1.0)
        return np.where(cont_free, np.inf, counts.prod(axis=1))

    def objective(self, X: np.ndarray) -> np.ndarray:
        """:math:`\\|F(x) - t\\|_1` per row (float64); ``inf`` for a design that breaks a
        linear row."""
        vals = np.abs(self.net.forward(X) - self.t).sum(-1)
        if self.rows is not None:
            vals = np.where(self.rows.feasible(X), vals, np.inf)
        return vals

    def tighten(self, lo: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes ``(B, n)`` narrowed by the linear rows, and which of them can hold a design."""
        if self.rows is None:
            return lo, up, np.ones(lo.shape[0], dtype=bool)
        return self.rows.tighten(lo, up, self.origin, self.steps)

    def new_node(self, parent: int, depth: int, lo, up) -> Node:
        node = Node(next(self._ids), parent, depth, lo, up, target=self.target_index)
        if self.tree is not None:
            self.tree.add(node)
        return node

    def close(self, node: Node, status: str) -> None:
        node.status = status
        self.core.close(node.bound)

    def seconds(self) -> float:
        return time.perf_counter() - self.t0

    # -- incumbents -------------------------------------------------------------------------
    def offer(self, x: np.ndarray, value: float, do_polish: bool = True) -> bool:
        """Take ``x`` as incumbent if it improves, after steepest descent on the grid
        (:func:`~nsmlib.heuristics.lattice.lattice_descent`) and polishing on its linear
        pieces."""
        if not self.core.incumbent.improves(value, 1e-12):
            return False
        if do_polish and (self.grid & (self.upper > self.lower)).any():
            x, value = lattice_descent(
                x, value, self.objective, self.lower, self.upper, self.steps, self.rows
            )
        if do_polish and (~self.grid & (self.upper > self.lower)).any():
            lo = np.where(self.grid, x, self.lower)
            up = np.where(self.grid, x, self.upper)
            until = None if not np.isfinite(self.polish_until) else self.polish_until
            res = polish(self.network, x, self.t, lo, up, rows=self.rows, deadline=until)
            if res.objective < value:
                xp = np.clip(res.x, lo, up)
                vp = float(self.objective(xp[None])[0])
                if vp < value:
                    x, value = xp, vp
        self.core.incumbent.take(np.asarray(x, dtype=np.float64).copy(), float(value))
        return True

    # -- the search -------------------------------------------------------------------------
    def start(self, starts: list[np.ndarray], polished: bool = False) -> None:
        """Root node, seeded incumbents (the box centre, any given designs and ``samples``
        seeded uniform designs of the box); ``polished`` says the given designs were
        polished already (a given design that is the best is then not polished again)."""
        self.started = True
        lo, up, ok = self.tighten(self.lower[None], self.upper[None])
        cands = [self.snap(((lo + up) / 2), lo, up)]
        if ok[0] and (up > lo).any() and self.samples > 0:
            rng = np.random.default_rng([self.seed, self.target_index])
            U = lo + rng.random((self.samples, lo.shape[1])) * (up - lo)
            cands.append(self.snap(U, np.broadcast_to(lo, U.shape), np.broadcast_to(up, U.shape)))
        for x in starts:
            cands.append(self.snap(np.asarray(x, dtype=np.float64).reshape(1, -1), lo, up))
        X = np.vstack(cands)
        vals = self.objective(X)
        i = int(np.argmin(vals))
        if np.isfinite(vals[i]):
            given = i >= len(X) - len(starts)
            self.offer(X[i], float(vals[i]), do_polish=not (polished and given))
        root = self.new_node(-1, 0, lo[0].copy(), up[0].copy())
        if not ok[0]:
            root.bound = np.inf
        self.core.bound_nodes([(root, None, bool(ok[0]))])

    def pruned(self, core, item, bound: float) -> None:
        item[0].status = "pruned"

    def branch(self, core, parents: list) -> list:
        """Split each popped ``(node, data)`` in two (an input, or a ReLU's two phases) and
        narrow the children by the rows: ``(child, info, feasible)`` triples."""
        boxes, owners, extra = [], [], []
        for _, (node, data) in parents:
            relu = self.relu_choice(node, data)
            if relu is not None:  # the same box twice, with z_i <= 0 and z_i >= 0
                k, i = relu
                node.status, node.split_relu = "branched", (k, i)
                boxes += [(node.lower.copy(), node.upper.copy())] * 2
                owners += [(node, data), (node, data)]
                for sign in (-1, 1):
                    phase = [p.copy() for p in self._phase(data)]
                    phase[k][i] = sign
                    extra.append({"phase": phase})
                continue
            dim, left_up, right_lo = self._split(node, data)
            node.status, node.split_dim, node.split_value = "branched", dim, left_up
            lu = node.upper.copy()
            lu[dim] = left_up
            rl = node.lower.copy()
            rl[dim] = right_lo
            boxes += [(node.lower.copy(), lu), (rl, node.upper.copy())]
            owners += [(node, data), (node, data)]
            extra += [{}, {}]
        lo, up, ok = self.tighten(np.stack([b[0] for b in boxes]), np.stack([b[1] for b in boxes]))
        kids = []
        for i, (node, data) in enumerate(owners):
            kid = self.new_node(node.id, node.depth + 1, lo[i], up[i])
            if not ok[i]:
                kid.bound, kid.seconds = np.inf, self.seconds()
                kids.append((kid, None, False))
                continue
            kids.append((kid, data | {"parent_bound": node.bound} | extra[i], True))
        return kids

    def bound(self, core, nodes: list) -> None:
        """The node-bound hook (:meth:`nsmlib.bab.core.Search.bound`): the ``(node, info,
        feasible)`` triples the rows left feasible are evaluated, the others closed
        ``infeasible``."""
        for node, _, ok in nodes:
            if not ok:
                node.status = "infeasible"
        live = [(n, info) for n, info, ok in nodes if ok]
        if live:
            self.evaluate([n for n, _ in live], [info for _, info in live], self.deadline)

    def relu_choice(self, node: Node, data: dict) -> tuple[int, int] | None:
        r"""The unstable neuron to split, or ``None`` to split an input.

        ReLUs are split (with ``split="relu"``, or ``"auto"`` beyond :data:`RELU_SPLIT_INPUTS`
        free continuous inputs) while the node has unstable neurons, at the one whose
        relaxation costs the bound most: :math:`|\lambda^k_i| \, \frac{-l_i u_i}{u_i - l_i}`,
        its coefficient in the node's bound times the gap between the upper line and the ReLU
        at the kink (BaBSR, Bunel et al. 2020, with the bound's own coefficients)."""
        if not self.relu_splits or data.get("grid_only") or "hidden" not in data:
            return None
        if self.split == "auto":
            free = self.free(node.lower[None], node.upper[None])[0] & ~self.grid
            if free.sum() <= RELU_SPLIT_INPUTS:
                return None
        best, choice = 0.0, None
        for k, (lo, up, lam) in enumerate(zip(*data["prior"], data["hidden"], strict=False)):
            unstable = (lo < 0) & (up > 0)
            if not unstable.any():
                continue
            gap = np.where(unstable, -lo * up / np.where(unstable, up - lo, 1.0), 0.0)
            score = np.abs(lam) * gap
            i = int(np.argmax(score))
            if score[i] > best or (choice is None and gap[i] > 0):
                best, choice = float(score[i]), (k, i)
        return choice

    def _split(self, node: Node, data: dict) -> tuple[int, float, float]:
        r"""Split dimension by :math:`|\lambda_i| (u_i - l_i)` (widest relative width if all 0)."""
        lo, up = node.lower, node.upper
        free = self.free(lo[None], up[None])[0]
        if data.get("grid_only"):
            free &= self.grid
        w = up - lo
        rel = np.where(free, w / self.root_width, -1.0)
        score = np.where(free, np.abs(data["lam"]) * w, -1.0)
        if self.branching == "widest" or score.max() <= 0.0:
            score = rel
        d = int(np.argmax(score))
        if self.branching == "hybrid" and rel[d] * self.ratio < rel.max():
            d = int(np.argmax(rel))
        if self.grid[d]:
            k_lo = np.round((lo[d] - self.origin[d]) / self.steps[d])
            k_up = np.round((up[d] - self.origin[d]) / self.steps[d])
            k = np.floor((k_lo + k_up) / 2)
            return (
                d,
                float(self.origin[d] + k * self.steps[d]),
                float(self.origin[d] + (k + 1) * self.steps[d]),
            )
        mid = 0.5 * (lo[d] + up[d])
        return d, float(mid), float(mid)

    def evaluate(self, nodes: list[Node], infos: list, deadline: float = np.inf) -> None:
        """Bound, seed incumbents from and classify a batch of new nodes."""
        lo = np.stack([n.lower for n in nodes])
        up = np.stack([n.upper for n in nodes])
        npts = self.grid_points(lo, up)
        exact = npts <= ENUMERATE_POINTS
        for i in np.flatnonzero(exact):
            self.enumerate(nodes[i], infos[i])
        rest = np.flatnonzero(~exact)
        if rest.size:
            self.bound_nodes([nodes[i] for i in rest], [infos[i] for i in rest], deadline)

    def enumerate(self, node: Node, info) -> None:
        axes = []
        for d in range(node.lower.size):
            if self.grid[d] and node.upper[d] > node.lower[d]:
                k = int(round((node.upper[d] - node.lower[d]) / self.steps[d]))
                axes.append(node.lower[d] + self.steps[d] * np.arange(k + 1))
            else:
                axes.append(np.array([node.lower[d]]))
        X = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T
        X = np.clip(X, node.lower, node.upper)
        vals = self.objective(X)
        i = int(np.argmin(vals))
        node.seconds = self.seconds()
        if not np.isfinite(vals[i]):  # no grid point of the box satisfies the rows
            node.bound, node.status = np.inf, "infeasible"
            return
        node.best_x, node.best_value = X[i], float(vals[i])
        node.bound = float(vals[i])
        self.offer(X[i], float(vals[i]), do_polish=False)
        self.close(node, "point")

    def bound_nodes(self, nodes: list[Node], infos: list, deadline: float) -> None:
        B = len(nodes)
        lo = np.stack([n.lower for n in nodes])
        up = np.stack([n.upper for n in nodes])
        prior = None
        n_relu = self.net.num_layers - 1
        if all(info is not None and "prior" in info for info in infos):
            prior = tuple(
                [np.stack([info["prior"][side][k] for info in infos]) for k in range(n_relu)]
                for side in (0, 1)
            )
        phases = None
        if any(info is not None and "phase" in info for info in infos):
            phases = [np.stack([self._phase(info)[k] for info in infos]) for k in range(n_relu)]
        lb = layer_bounds(self.net, lo, up, prior=prior, design_rows=self.trows, phases=phases)
        if self.root_unstable is None and B == 1 and nodes[0].depth == 0:
            self.root_unstable = [
                int(((lo_k < 0) & (up_k > 0)).sum())
                for lo_k, up_k in zip(lb.lower[: lb.n_relu], lb.upper[: lb.n_relu], strict=True)
            ]
        centre = self.snap(0.5 * (lo + up), lo, up)
        if all(info is not None for info in infos):
            s0 = np.stack([info["s"] for info in infos])
        else:
            s0 = np.sign(self.net.forward(centre) - self.t)
        alpha0 = beta0 = None
        if all(info is not None and "alpha" in info for info in infos):
            alpha0 = [np.stack([info["alpha"][k] for info in infos]) for k in range(n_relu)]
        if phases is not None and all(info is not None and "beta" in info for info in infos):
            beta0 = [np.stack([info["beta"][k] for info in infos]) for k in range(n_relu)]
        steps = self.bound_steps
        if phases is not None and any(p.any() for p in phases):
            steps = max(steps, RELU_BOUND_STEPS)
        ob = objective_bound(
            self.net, lb, lo, up, self.t, s0, steps=steps, lr=self.lr, alpha0=alpha0,
            rows=self.trows, phases=phases, beta0=beta0, hidden=self.relu_splits,
        )  # fmt: skip
        corner = self.snap(ob.corner.copy(), lo, up)
        X = np.vstack([centre, corner])
        vals = self.objective(X).reshape(2, B)
        pick = np.argmin(vals, axis=0)
        bounds = np.maximum(ob.value, 0.0)
        unstable = lb.unstable()
        lam = ob.lam
        now = self.seconds()
        for i, node in enumerate(nodes):
            node.best_x = X[pick[i] * B + i]
            node.best_value = float(vals[pick[i], i])
            pb = infos[i]["parent_bound"] if infos[i] is not None else 0.0
            node.bound = max(float(bounds[i]), pb)
            node.unstable = int(unstable[i])
            node.seconds = now
        best = int(np.argmin([n.best_value for n in nodes]))
        if np.isfinite(nodes[best].best_value):
            self.offer(nodes[best].best_x, nodes[best].best_value)
        free = self.free(lo, up)
        for i, node in enumerate(nodes):
            if lb.empty is not None and lb.empty[i]:  # its ReLU phases hold nowhere in the box
                node.bound, node.status = np.inf, "infeasible"
                continue
            if self.core.prunable(node.bound):
                self.close(node, "pruned")
                continue
            data = {
                "s": ob.s[i],
                "alpha": [a[i] for a in ob.alpha],
                "lam": lam[i],
                "prior": ([t[i] for t in lb.lower], [t[i] for t in lb.upper]),
            }
            if ob.hidden is not None:
                data["hidden"] = [h[i] for h in ob.hidden]
            if phases is not None:  # only below a ReLU split
                data["phase"] = [p[i] for p in phases]
            if ob.beta is not None:
                data["beta"] = [b[i] for b in ob.beta]
            if node.unstable == 0 and time.perf_counter() < deadline:
                grid_free = bool((free[i] & self.grid).any())
                pattern = [t[i] >= 0 for t in lb.lower]
                sol = solve_piece(self.network, pattern, self.t, node.lower, node.upper, self.rows)
                if sol is not None:
                    x, val = sol
                    lp_bound = max(val - LP_SLACK * (1.0 + abs(val)), 0.0)
                    node.bound = max(node.bound, lp_bound)
                    x = self.snap(x[None], node.lower[None], node.upper[None])[0]
                    val = float(self.objective(x[None])[0])
                    if val < node.best_value:
                        node.best_x, node.best_value = x, val
                    self.offer(x, val)
                    if not grid_free:
                        self.close(node, "piece")
                        continue
                    data["grid_only"] = True
                    if self.core.prunable(node.bound):
                        self.close(node, "pruned")
                        continue
            self.push(node, data)

    def _phase(self, info: dict | None) -> list[np.ndarray]:
        """A node's fixed ReLU phases (all free at the root)."""
        if info is not None and "phase" in info:
            return info["phase"]
        return [np.zeros(m, dtype=np.int8) for m in self.sizes]

    def push(self, node: Node, data: dict) -> None:
        node.status = "open"
        self.core.push(node.bound, (node, data))

    def open_nodes(self) -> list[Node]:
        return [n for n, _ in self.core.frontier.items()]


def seed_incumbents(searches: list[Search], starts: list[list[np.ndarray]], seed: int) -> None:
    """First incumbents for many searches of one box at once, before any of them starts: the
    box centre and :data:`ROOT_SAMPLES` seeded designs of the box go through one batched
    forward pass, each target takes the best of them, and each target's given starts are
    evaluated in one more pass.  A target that the time limit leaves unsearched still has a
    design (its bound stays 0); :meth:`Search.start` improves on it when the target's turn
    comes."""
    if not searches:
        return
    s0 = searches[0]
    lo, up, ok = s0.tighten(s0.lower[None], s0.upper[None])
    if not ok[0]:
        return
    cands = [s0.snap((lo + up) / 2, lo, up)]
    if (up > lo).any() and s0.samples > 0:
        rng = np.random.default_rng([int(seed), 104729])
        U = lo + rng.random((s0.samples, lo.shape[1])) * (up - lo)
        cands.append(s0.snap(U, np.broadcast_to(lo, U.shape), np.broadcast_to(up, U.shape)))
    X = np.vstack(cands)
    Y = s0.net.forward(X)
    feasible = np.ones(len(X), dtype=bool) if s0.rows is None else s0.rows.feasible(X)
    T = np.stack([s.t for s in searches])
    chunk = max(1, 4_000_000 // max(1, Y.size))
    for a in range(0, len(searches), chunk):
        d = np.abs(Y[None, :, :] - T[a : a + chunk, None, :]).sum(-1)
        d[:, ~feasible] = np.inf
        best = np.argmin(d, axis=1)
        for j, i in enumerate(best):
            if np.isfinite(d[j, i]):
                searches[a + j].offer(X[i], float(d[j, i]), do_polish=False)
    given = [(j, x) for j, xs in enumerate(starts) for x in xs]
    if given:
        G = np.stack([np.asarray(x, dtype=np.float64) for _, x in given])
        G = s0.snap(G, np.broadcast_to(lo, G.shape), np.broadcast_to(up, G.shape))
        vals = np.abs(s0.net.forward(G) - T[[j for j, _ in given]]).sum(-1)
        if s0.rows is not None:
            vals = np.where(s0.rows.feasible(G), vals, np.inf)
        for (j, _), x, v in zip(given, G, vals, strict=True):
            if np.isfinite(v):
                searches[j].offer(x, float(v), do_polish=False)
