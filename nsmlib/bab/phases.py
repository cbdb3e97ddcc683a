r"""A small, readable branch-and-bound over the ReLU binaries :math:`z` (the paper's Fig. 1,
right): the search a MILP solver runs on the big-M program, one LP per node.

:mod:`nsmlib.bab.search` splits the *input box*; this module splits the *phases* instead, on
the whole box, and is kept simple so that it can be read next to the paper (it is the teaching
counterpart of what HiGHS does inside ``method="milp"``, without HiGHS's cuts, presolve and
heuristics).

**The program.** With pre-activation bounds :math:`l_j \le a_j \le u_j` on the design box
(:func:`nsmlib.bounds.compute_bounds`), neuron :math:`j` with :math:`a_j = W_j v + b_j` and
output :math:`h_j` is *stably active* (:math:`l_j \ge 0`: :math:`h_j = a_j`), *stably inactive*
(:math:`u_j \le 0`: :math:`h_j = 0`) or *unstable*, with a binary phase :math:`z_j` and the
big-M rows of :func:`nsmlib.formulation.matrix.build_milp`:

.. math::

    h_j \ge a_j,\qquad h_j \le a_j - l_j (1 - z_j),\qquad h_j \le u_j z_j,\qquad h_j \ge 0,
    \qquad z_j \in \{0, 1\}.

The objective :math:`\|F(x) - t\|_1 = \sum_k e_k` with :math:`e \ge \pm (y - t)`.

**A node** fixes the phases of some unstable neurons, :math:`z_j = \phi_j` for
:math:`j \in S` (:attr:`PhaseNode.fixed`); the root fixes none.  Its **bound** is the LP
relaxation with those phases fixed and the other binaries relaxed to :math:`z_j \in [0, 1]`:

.. math::

    \beta(S, \phi) = \min \Big\{ \textstyle\sum_k e_k :\ x \in [\underline x, \overline x],\
    \text{the rows above},\ z_j = \phi_j\ (j \in S),\ 0 \le z_j \le 1\ (j \notin S) \Big\}.

Fixing :math:`z_j = 1` turns the rows into :math:`h_j = a_j \ge 0` (the neuron is linear and
on), :math:`z_j = 0` into :math:`h_j = 0 \ge a_j` (off); a relaxed one may take any point of
its triangle :math:`\max(a_j, 0) \le h_j \le u_j (a_j - l_j) / (u_j - l_j)` (the projection of
the rows on :math:`(a_j, h_j)`).  So a child's feasible set lies inside its parent's, its bound
can only rise, and every design :math:`x` whose pattern agrees with the fixed phases is in it
(with :math:`h = \max(a, 0)`): :math:`\beta` is a lower bound of the objective on those designs.

**The incumbent.** Every :math:`x` in the box is a design, so the LP's :math:`x` simulated
through the network, :math:`f(x) = \|F(x) - t\|_1`, is an upper bound: each node gives both.
Where the LP's point has :math:`h_j = \max(a_j, 0)` for every unstable neuron (no *violation*
:math:`h_j - \max(a_j, 0) > 0`), the LP's :math:`y` is :math:`F(x)`: the node is ``solved``, its
bound met by its own design.

**Branching.** On an unstable neuron that is not fixed and is violated at the LP's point
(:data:`RULES`: the largest violation by default); the children fix :math:`z_j = 0` and
:math:`z_j = 1`, and both cut the LP's point off.  **Best first**: the open node of least bound
is branched next.  **Pruning**: a node with :math:`\beta \ge f^\star - \max(\epsilon_{abs},
\epsilon_{rel} |f^\star|)` is closed.  The open and closed leaves cover every pattern, so
:math:`\min(f^\star, \min_{\text{leaves}} \beta)` is a certified bound at every moment; a node
with every unstable neuron fixed is one linear piece and always ``solved``, so the tree is
finite (at most :math:`2^{\#\text{unstable}}` leaves).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from nsmlib.bab.core import BranchAndBound, Search, StopRule, Tolerance, Trace
from nsmlib.bab.search import LP_SLACK
from nsmlib.bab.tree import NodeTable
from nsmlib.errors import InputError, SolverError
from nsmlib.formulation.matrix import build_milp
from nsmlib.result import ABS_GAP, Certificate, TracePoint, certificate

RULES = ("violation", "fractional", "first", "triangle")
r"""Branching rules, each over the unfixed unstable neurons violated at the node's LP point
(:math:`h_j - \max(a_j, 0) >` :data:`VIOLATION_TOL`), ties to the first in layer order:

``violation``
    the largest violation :math:`h_j - \max(a_j, 0)` (how far the LP cheats on the neuron);
``fractional``
    the most fractional binary, :math:`z_j` closest to :math:`\tfrac12` (the textbook MILP rule);
``first``
    the first one, layer by layer (the earliest neuron shapes everything after it);
``triangle``
    the largest triangle, :math:`-l_j u_j / (u_j - l_j)` (its relaxation's height at the kink,
    fixed by the bounds alone).
"""

VIOLATION_TOL = 1e-7
"""A neuron with :math:`h_j - \\max(a_j, 0)` at most this (relative to ``1 + u_j - l_j``) is
exact at the LP's point."""

STATUSES = ("branched", "pruned", "solved", "infeasible", "open")
"""What became of a node: split on a neuron; closed by bound; its LP was exact (its design
meets its bound); its phases hold for no design of the box; still waiting at a limit."""


@dataclass
class PhaseNode:
    r"""One node of the phase search.

    Attributes
    ----------
    id, parent, depth
        Identity and place in the tree (``parent`` is ``-1`` for the root).
    fixed
        The fixed phases, ``{(layer, neuron): 0 or 1}``.
    bound
        The LP bound :math:`\beta` (``inf`` when ``infeasible``).
    value
        :math:`\|F(x) - t\|_1` of the LP's design ``x`` re-simulated (the node's incumbent).
    x
        The LP's design (``None`` when infeasible).
    status
        One of :data:`STATUSES`.
    branch
        ``(layer, neuron)`` it was branched on (``None`` unless ``branched``); its children fix
        that neuron's phase to 0 (first child) and 1.
    violated
        Unstable neurons left unfixed and violated at the LP's point.
    seconds
        When its LP was solved, from the start of the search.
    """

    id: int
    parent: int
    depth: int
    fixed: dict[tuple[int, int], int]
    bound: float = float("inf")
    value: float = float("inf")
    x: np.ndarray | None = None
    status: str = "open"
    branch: tuple[int, int] | None = None
    violated: int = 0
    seconds: float = 0.0

    def label(self) -> str:
        """The phase this node fixed last, ``z[l,j]=p`` (``root`` for the root)."""
        if self.parent < 0 or not self.fixed:
            return "root"
        (l, j), p = list(self.fixed.items())[-1]
        return f"z[{l},{j}]={p}"

    def as_dict(self) -> dict:
        return {
            "id": self.id,
            "parent": self.parent,
            "depth": self.depth,
            "fixed": {f"{l},{j}": p for (l, j), p in self.fixed.items()},
            "bound": float(self.bound),
            "value": float(self.value),
            "status": self.status,
            "branch": None if self.branch is None else list(self.branch),
            "violated": int(self.violated),
            "seconds": float(self.seconds),
        }


@dataclass
class PhaseTree(NodeTable):
    """All nodes of a phase search, by id (ids are the order the LPs were solved in)."""

    nodes: list[PhaseNode] = field(default_factory=list)
    statuses = STATUSES

    def children(self, i: int) -> list[PhaseNode]:
        """The nodes whose parent is node ``i`` (phase 0 first)."""
        return [n for n in self.nodes if n.parent == i]


@certificate
class PhaseResult(Certificate):
    r"""The answer of :func:`phase_branch_and_bound`.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance) or ``time_limit`` (time or node limit).
    x
        The best design (the LP design of least re-simulated objective).
    objective
        :math:`\|F(x) - t\|_1`, re-simulated in float64.
    bound
        Certified lower bound (:math:`\ge 0`) of the optimum.
    gap
        :func:`nsmlib.result.relative_gap` of ``objective`` and ``bound``.
    nodes
        LPs solved (nodes of the tree).
    seconds
        Wall time (bounds excluded when they were given).
    tree
        The :class:`PhaseTree`.
    trace
        After the root and after each branching: a :class:`~nsmlib.result.TracePoint` with the
        incumbent, the certified bound and the node count (``source="phases"``).
    unstable
        Unstable neurons per hidden layer under the bounds: the binaries of the program.
    rule
        The branching rule (:data:`RULES`).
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
    tree: PhaseTree
    trace: list[TracePoint]
    unstable: list[int]
    rule: str
    message: str = ""


class PhaseLP:
    r"""The LP relaxation of the big-M MILP in one HiGHS model; a node's phases are column
    bounds on its :math:`z` (:meth:`solve`), so consecutive nodes reuse HiGHS's basis.

    Parameters
    ----------
    network, bounds, target
        As for :func:`nsmlib.formulation.matrix.build_milp` (``relax=True``).
    """

    def __init__(self, network, bounds, target) -> None:
        from nsmlib.solvers.highs import new_highs

        self.network = network
        self.target = np.asarray(target, dtype=np.float64).reshape(-1)
        self.milp = m = build_milp(network, bounds, target=self.target, relax=True)
        self.bounds = bounds
        self.unstable = [
            (l, int(j)) for l, z in enumerate(m.z_cols) for j in np.flatnonzero(z >= 0)
        ]
        self.h = new_highs()
        A = m.A
        self.h.passModel(
            m.num_cols, m.num_rows, int(A.nnz), 2, 1, 0.0,
            m.c, m.col_lower, m.col_upper, m.row_lower, m.row_upper,
            A.indptr.astype(np.int32), A.indices.astype(np.int32), A.data.astype(np.float64),
            np.zeros(m.num_cols, dtype=np.int32),
        )  # fmt: skip
        self.h.setOptionValue("presolve", "off")  # keep the basis from node to node
        self._set: list[int] = []

    def z_col(self, layer: int, neuron: int) -> int:
        return int(self.milp.z_cols[layer][neuron])

    def solve(self, fixed: dict[tuple[int, int], int]) -> tuple[float, np.ndarray] | None:
        """``(LP value, column vector)`` with the phases ``fixed``; ``None`` if infeasible."""
        import highspy

        h = self.h
        if self._set:  # free the previous node's binaries again
            idx = np.array(self._set, dtype=np.int32)
            h.changeColsBounds(idx.size, idx, np.zeros(idx.size), np.ones(idx.size))
        self._set = [self.z_col(l, j) for (l, j) in fixed]
        if self._set:
            idx = np.array(self._set, dtype=np.int32)
            val = np.array([float(p) for p in fixed.values()])
            h.changeColsBounds(idx.size, idx, val, val)
        h.run()
        status = h.getModelStatus()
        if status in (highspy.HighsModelStatus.kInfeasible,
                      highspy.HighsModelStatus.kUnboundedOrInfeasible):  # fmt: skip
            return None
        if status != highspy.HighsModelStatus.kOptimal:
            raise SolverError(f"HiGHS returned {h.modelStatusToString(status)} on a node LP")
        col = np.asarray(h.getSolution().col_value, dtype=np.float64)
        return float(h.getInfo().objective_function_value), col

    def design(self, col: np.ndarray) -> np.ndarray:
        """The design ``x`` of a column vector, clipped into the box."""
        x = col[self.milp.x_cols]
        return np.clip(x, self.bounds.input_lower, self.bounds.input_upper)

    def violations(self, col: np.ndarray) -> dict[tuple[int, int], float]:
        r""":math:`h_j - \max(a_j, 0)` at the LP's point for every unstable neuron, with
        :math:`a_j = W_j v + b_j` from the LP's own previous layer :math:`v`."""
        m = self.milp
        out: dict[tuple[int, int], float] = {}
        v_cols = m.x_cols
        for l, (h_cols, z_cols) in enumerate(zip(m.h_cols, m.z_cols, strict=True)):
            v = np.where(v_cols >= 0, col[np.maximum(v_cols, 0)], 0.0)
            a = self.network.layers[l].weight @ v + self.network.layers[l].bias
            for j in np.flatnonzero(z_cols >= 0):
                out[(l, int(j))] = float(col[h_cols[j]] - max(a[j], 0.0))
            v_cols = h_cols
        return out

    def point(self, col: np.ndarray, layer: int, neuron: int) -> tuple[float, float]:
        """``(a_j, h_j)`` of one neuron at the LP's point (``a_j`` from the LP's own previous
        layer): where the LP sits in that neuron's triangle."""
        m = self.milp
        v_cols = m.x_cols if layer == 0 else m.h_cols[layer - 1]
        v = np.where(v_cols >= 0, col[np.maximum(v_cols, 0)], 0.0)
        a = self.network.layers[layer].weight[neuron] @ v + self.network.layers[layer].bias[neuron]
        hc = m.h_cols[layer][neuron]
        return float(a), (float(col[hc]) if hc >= 0 else 0.0)

    def triangle(self, layer: int, neuron: int) -> float:
        """:math:`-l u / (u - l)`: the height of the neuron's triangle at the kink."""
        lo = self.bounds.lower[layer][neuron]
        up = self.bounds.upper[layer][neuron]
        return float(-lo * up / (up - lo))


def violated(lp: PhaseLP, col: np.ndarray, fixed: dict) -> list[tuple[int, int]]:
    """The unfixed unstable neurons violated at the LP's point, in layer order."""
    viol = lp.violations(col)
    out = []
    for key in lp.unstable:
        l, j = key
        scale = 1.0 + lp.bounds.upper[l][j] - lp.bounds.lower[l][j]
        if key not in fixed and viol[key] > VIOLATION_TOL * scale:
            out.append(key)
    return out


def choose_neuron(
    lp: PhaseLP, col: np.ndarray, fixed: dict, rule: str, cands: list | None = None
) -> tuple[int, int] | None:
    """The neuron to branch on by ``rule`` (:data:`RULES`), or ``None`` when no unfixed
    unstable neuron is violated at the LP's point (the node is ``solved``); ``cands`` are
    those neurons when already known (:func:`violated`)."""
    cands = violated(lp, col, fixed) if cands is None else cands
    if not cands:
        return None
    if rule == "first":
        return cands[0]
    if rule == "violation":
        viol = lp.violations(col)
        score = [viol[k] for k in cands]
    elif rule == "fractional":
        score = [-abs(col[lp.z_col(*k)] - 0.5) for k in cands]
    else:
        score = [lp.triangle(*k) for k in cands]
    return cands[int(np.argmax(score))]


def phase_branch_and_bound(
    network,
    target,
    lower=0.0,
    upper=1.0,
    *,
    bounds="auto",
    rule: str = "violation",
    max_nodes: int | None = None,
    time_limit: float = 60.0,
    mip_gap: float = 1e-4,
    abs_gap: float = ABS_GAP,
) -> PhaseResult:
    r"""Certified :math:`\min_{x \in [\underline x, \overline x]} \|F(x) - t\|_1` by best-first
    branch-and-bound over the ReLU phases, one LP per node (see the module docstring).

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    target
        ``(outputs,)``.
    lower, upper
        The design box.
    bounds
        :class:`~nsmlib.bounds.NetworkBounds` on that box, or a method name for
        :func:`~nsmlib.bounds.compute_bounds` (``auto``: CROWN then LP tightening).
    rule
        The branching rule (:data:`RULES`).
    max_nodes, time_limit
        Stop after this many LPs or wall seconds (status ``time_limit``) with the best design,
        the certified bound and the gap so far.
    mip_gap, abs_gap
        Prune a node, and stop, when the incumbent minus the bound is within
        :math:`\max(\epsilon_{abs}, \epsilon_{rel} |f^\star|)`.

    Returns
    -------
    PhaseResult
    """
    from nsmlib.bounds import NetworkBounds, compute_bounds

    if rule not in RULES:
        raise InputError(f"rule must be one of {RULES}, got {rule!r}")
    if time_limit <= 0:
        raise InputError("time limit must be positive")
    t0 = time.perf_counter()
    if not isinstance(bounds, NetworkBounds):
        bounds = compute_bounds(network, lower, upper, method=bounds)
    search = _PhaseSearch(PhaseLP(network, bounds, target), rule, t0)
    core = BranchAndBound(
        search, tol=Tolerance(mip_gap, abs_gap), floor=0.0,
        trace=Trace(t0=t0, source="phases"), every=True,
    )  # fmt: skip
    core.bound_nodes([(-1, 0, {})])
    core.record(force=True)
    stop = StopRule(deadline=t0 + float(time_limit), max_nodes=max_nodes, step_nodes=2)
    reason = core.run(stop)
    return _phase_result(core, search, reason or "node limit", abs_gap, t0)


class _PhaseSearch(Search):
    """The phase search's own part of :class:`~nsmlib.bab.core.BranchAndBound`: a node is
    ``(parent, depth, fixed)`` until its LP is solved, then its id in :attr:`tree`."""

    def __init__(self, lp: PhaseLP, rule: str, t0: float) -> None:
        self.lp, self.rule, self.t0 = lp, rule, t0
        self.network, self.t = lp.network, lp.target
        self.tree = PhaseTree()

    def bound(self, core: BranchAndBound, nodes: list) -> None:
        """One LP per node, in order (each reuses the previous node's basis)."""
        for parent, depth, fixed in nodes:
            self._evaluate(core, parent, depth, fixed)

    def _evaluate(self, core: BranchAndBound, parent: int, depth: int, fixed: dict) -> None:
        lp, tree = self.lp, self.tree
        node = PhaseNode(len(tree.nodes), parent, depth, fixed)
        tree.nodes.append(node)
        sol = lp.solve(fixed)
        node.seconds = time.perf_counter() - self.t0
        if sol is None:
            node.status = "infeasible"
            return
        value, col = sol
        node.bound = max(value - LP_SLACK * (1.0 + abs(value)), 0.0)
        if parent >= 0:  # a child's LP is a restriction of its parent's
            node.bound = max(node.bound, tree.nodes[parent].bound)
        node.x = lp.design(col)
        node.value = float(np.abs(self.network.forward(node.x) - self.t).sum())
        core.offer(node.x.copy(), node.value)
        cands = violated(lp, col, fixed)
        node.violated = len(cands)
        node.branch = choose_neuron(lp, col, fixed, self.rule, cands)
        if node.branch is None:  # the LP's point is a design of the net: exact
            node.status = "solved"
            node.bound = min(node.bound, node.value)
            core.close(node.bound)
        else:
            node.status = "open"
            core.push(node.bound, node.id)

    def branch(self, core: BranchAndBound, parents: list) -> list:
        """Both phases of the node's branching neuron, 0 first."""
        kids = []
        for _, nid in parents:
            node = self.tree.nodes[nid]
            node.status = "branched"
            l, j = node.branch
            kids += [(nid, node.depth + 1, {**node.fixed, (l, j): p}) for p in (0, 1)]
        return kids

    def pruned(self, core: BranchAndBound, item, bound: float) -> None:
        self.tree.nodes[item].status = "pruned"


def _phase_result(
    core: BranchAndBound, search: _PhaseSearch, reason: str, abs_gap: float, t0: float
) -> PhaseResult:
    """The answer: what is left open is ``open`` (or ``pruned`` by the last incumbent)."""
    for b, nid in core.frontier.entries():
        search.tree.nodes[nid].status = "pruned" if core.prunable(b) else "open"
    cert = core.certificate(reason, 0.0)
    bound = min(cert.bound, core.incumbent.value)
    if cert.status == "optimal" and core.trace.points[-1].bound < bound:
        core.record(force=True)
    x = core.incumbent.x
    objective = float(np.abs(search.network.forward(x) - search.t).sum())
    return PhaseResult(
        status=cert.status,
        x=x,
        objective=objective,
        bound=bound,
        gap=Certificate.gap_of(objective, bound, abs_gap),
        nodes=len(search.tree),
        seconds=time.perf_counter() - t0,
        tree=search.tree,
        trace=core.trace.points,
        unstable=[int((z >= 0).sum()) for z in search.lp.milp.z_cols],
        rule=search.rule,
        message=core.status(reason)[1],
    )


def brute_force(network, target, lower=0.0, upper=1.0, bounds="auto"):
    r"""The optimum by one LP per activation pattern of the *unstable* neurons (the stable
    ones are fixed by ``bounds``): ``(x, objective, feasible patterns)``.  Each pattern's LP is
    the node LP with every phase fixed; :math:`2^{\#\text{unstable}}` of them, for tiny nets.
    """
    from nsmlib.bounds import NetworkBounds, compute_bounds

    if not isinstance(bounds, NetworkBounds):
        bounds = compute_bounds(network, lower, upper, method=bounds)
    lp = PhaseLP(network, bounds, target)
    if len(lp.unstable) > 16:
        raise InputError(f"{len(lp.unstable)} unstable ReLUs: brute force is for at most 16")
    best_x, best, feasible = None, np.inf, 0
    for bits in itertools.product((0, 1), repeat=len(lp.unstable)):
        sol = lp.solve(dict(zip(lp.unstable, bits, strict=True)))
        if sol is None:
            continue
        feasible += 1
        x = lp.design(sol[1])
        f = float(np.abs(network.forward(x) - lp.target).sum())
        if f < best:
            best_x, best = x, f
    return best_x, best, feasible
