r"""The entry point :func:`branch_and_bound` and its result :class:`BabResult`.

Several targets :math:`t^1, \dots, t^k` without a selection constraint are independent
problems, :math:`\min \sum_j \|F(x^j) - t^j\|_1 = \sum_j \min \|F(x^j) - t^j\|_1`: each is
searched in turn (the time left is shared among the targets still to go) and the objectives and
bounds are summed.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nsmlib.bab.reduce import eliminate
from nsmlib.bab.search import ROOT_SAMPLES, SPLITS, Search, seed_incumbents
from nsmlib.bab.threads import blas_threads
from nsmlib.bab.tree import Tree, stop_status
from nsmlib.bounds.crown import array_net
from nsmlib.design import DesignSpace, InfeasibleDesignError, check_targets
from nsmlib.design.rows import LinearRows
from nsmlib.errors import DimensionError, InputError
from nsmlib.result import ABS_GAP, TracePoint, relative_gap


class UnsupportedByBab(InputError):
    """The design space holds a constraint that the input-splitting search cannot handle;
    the message names it (solve with the MILP instead)."""


@dataclass
class BabResult:
    r"""The answer of :func:`branch_and_bound`.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance), ``time_limit`` (time or node limit),
        ``interrupted`` (``stop`` was set) or ``infeasible``.
    x
        Best designs ``(k, n)`` (``None`` when infeasible).
    objective
        :math:`\sum_j \|F(x^j) - t^j\|_1`, re-simulated in float64 by ``network.forward``.
    bound
        Certified lower bound (:math:`\ge 0`) of the optimum.
    gap
        :func:`nsmlib.result.relative_gap` of ``objective`` and ``bound``.
    nodes
        Boxes bounded.
    seconds
        Wall time.
    trace
        Every improvement of incumbent or bound.
    tree
        The :class:`~nsmlib.bab.tree.Tree` (``None`` with ``record_tree=False``).
    message
        What stopped the search.
    outputs
        ``(k, K)`` the search's own values of :math:`F` at ``x`` (its float64 forward pass
        over the reduced inputs), for :attr:`nsmlib.InversionResult.forward_error`.
    """

    status: str
    x: np.ndarray | None
    objective: float
    bound: float
    gap: float
    nodes: int
    seconds: float
    trace: list[TracePoint] = field(default_factory=list)
    tree: Tree | None = None
    message: str = ""
    outputs: np.ndarray | None = None
    root_unstable: list[int] | None = None
    """Unstable ReLUs per hidden layer under the root box's CROWN bounds (``None`` when the
    root was not bounded: enumerated, or never reached)."""

    @property
    def certified(self) -> bool:
        return self.status == "optimal"


def check_supported(space: DesignSpace) -> None:
    """Raise :class:`UnsupportedByBab` for a selection constraint: the search takes boxes,
    fixed inputs, grids and linear rows (a fixed total, ``A_ub``, ``A_eq``); selection is
    searched one subset at a time by :mod:`nsmlib.methods.decomposition`."""
    if space.select is not None:
        raise UnsupportedByBab(
            "branch-and-bound handles boxes, fixed inputs, grids and linear constraints; "
            "'select' needs the decomposition or the MILP"
        )


def _starts(start, k: int, n: int) -> list[list[np.ndarray]]:
    if start is None:
        return [[] for _ in range(k)]
    s = np.asarray(start, dtype=np.float64)
    if s.ndim == 1:
        s = np.broadcast_to(s, (k, n)) if s.size == n else s.reshape(-1, n)
    if s.shape != (k, n):
        raise DimensionError(f"start has shape {np.shape(start)}, expected ({k}, {n})")
    return [[s[j]] for j in range(k)]


def branch_and_bound(
    network,
    targets,
    space: DesignSpace,
    *,
    time_limit: float = 60.0,
    mip_gap: float = 1e-4,
    abs_gap: float = ABS_GAP,
    start=None,
    on_progress: Callable[[TracePoint], None] | None = None,
    stop: threading.Event | None = None,
    seed: int = 0,
    batch: int = 64,
    max_nodes: int | None = None,
    record_tree: bool = True,
    tree: Tree | None = None,
    threads: int = 1,
    inject: Callable[[], np.ndarray | None] | None = None,
    split: str = "auto",
    samples: int = ROOT_SAMPLES,
    stall_after: float | None = None,
    polished_start: bool = False,
) -> BabResult:
    r"""Certified :math:`\min_{x \in \mathcal X} \|F(x) - t\|_1` by branch-and-bound over
    input boxes and ReLU phases with CROWN bounds (see :mod:`nsmlib.bab`).

    Parameters
    ----------
    network
        A :class:`~nsmlib.network.NetworkDefinition`.
    targets
        ``(k, outputs)`` (a single ``(outputs,)`` target is one row).
    space
        A :class:`~nsmlib.design.DesignSpace`: a box, fixed inputs, grids and linear rows
        (a fixed total, ``A_ub``, ``A_eq``); selection raises :class:`UnsupportedByBab`.
    time_limit
        Wall seconds, checked between batches.
    mip_gap, abs_gap
        The search stops when incumbent minus bound is within
        :math:`\max(\epsilon_{abs}, \epsilon_{rel} |f^*|)`.
    start
        Optional designs ``(k, n)`` offered as first incumbents.
    on_progress
        Called with a :class:`~nsmlib.result.TracePoint` (``source="bab"``) whenever the
        summed incumbent or bound improves.
    stop
        A ``threading.Event``; once set the search returns its best design and bound.
    seed
        Seeds the root's uniform sample of designs (:data:`nsmlib.bab.search.ROOT_SAMPLES`);
        the search is otherwise deterministic.
    batch
        Boxes split per batch (each gives two children, bounded together).
    max_nodes
        Stop after this many nodes (status ``time_limit``).
    record_tree
        Keep every node in :attr:`BabResult.tree`.
    tree
        A :class:`~nsmlib.bab.tree.Tree` to record into (it fills while the search runs, so a
        live view can draw it); ``None`` makes a new one.
    threads
        BLAS threads during the search (:func:`~nsmlib.bab.threads.blas_threads`).
    inject
        Asked between batches for designs ``(k, n)`` found elsewhere (the neural adjoint of
        :mod:`nsmlib.methods.hybrid`), or ``None``; each that improves a target's incumbent is
        taken, and the trace records it with source ``adjoint``.
    split
        What nodes split (:data:`nsmlib.bab.search.SPLITS`): ``auto`` splits inputs on boxes of
        at most :data:`~nsmlib.bab.search.RELU_SPLIT_INPUTS` free continuous inputs and
        unstable ReLUs beyond, ``input`` and ``relu`` only those.
    samples
        Seeded uniform designs of the box evaluated at the root (``0``: none).
    stall_after
        Stop (status ``time_limit``, reason ``stalled``) when the summed bound is still 0 after
        this many seconds: the portfolio of :mod:`nsmlib.methods.auto` then hands over to the
        MILP early.
    polished_start
        The ``start`` designs were polished on their linear pieces already (a start that is
        a target's best first design is not polished again: on a convolutional net each
        polishing LP costs about half a second).
    """
    if split not in SPLITS:
        raise InputError(f"split must be one of {SPLITS}, got {split!r}")
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    if time_limit <= 0:
        raise InputError("time limit must be positive")
    check_supported(space)
    if space.n != network.input_size:
        raise DimensionError(
            f"design space has {space.n} inputs but the network takes {network.input_size}"
        )
    T = check_targets(network, targets)
    k, n = T.shape[0], space.n
    starts = _starts(start, k, n)
    if record_tree:
        tree = tree if tree is not None else Tree()
    else:
        tree = None
    try:
        space.check_feasible()
    except InfeasibleDesignError as exc:
        return BabResult("infeasible", None, np.inf, np.inf, np.inf, 0, 0.0, [], tree, str(exc))
    reduction = eliminate(network, space)
    inner_net, inner = (
        (network, space) if reduction is None else (reduction.network, reduction.space)
    )
    lo, up = inner.bound_box()
    rows = LinearRows.from_space(inner)
    steps = inner.steps.copy()
    for i in inner.fixed:
        steps[i] = 0.0
    if reduction is not None:
        starts = [[reduction.drop(x)[0] for x in s] for s in starts]
        if tree is not None:
            tree.inputs = [int(i) for i in reduction.keep]
    with blas_threads(threads):
        net = array_net(inner_net)
        searches = [
            Search(
                net,
                T[j],
                lo,
                up,
                inner.lower,
                steps,
                mip_gap=mip_gap,
                abs_gap=abs_gap / k,
                batch=batch,
                t0=t0,
                tree=tree,
                target_index=j,
                rows=rows,
                split=split,
                seed=seed,
                samples=samples,
            )
            for j in range(k)
        ]
        trace: list[TracePoint] = []
        last = [np.inf, -np.inf]

        # each target's incumbent, bound and nodes, refreshed for the target that moved (a
        # sum over every search after each step would cost k^2 with thousands of targets)
        per = np.zeros((3, k))

        def refresh(j: int | None = None) -> None:
            for i in range(k) if j is None else (j,):
                srch = searches[i]
                per[0, i], per[1, i], per[2, i] = srch.incumbent, srch.bound(), srch.nodes

        def totals() -> tuple[float, float, int]:
            return float(per[0].sum()), float(per[1].sum()), int(per[2].sum())

        def report(source: str = "bab", j: int | None = None) -> None:
            refresh(j)
            inc, bnd, nodes = totals()
            if inc < last[0] or bnd > last[1]:
                last[0], last[1] = min(inc, last[0]), max(bnd, last[1])
                pt = TracePoint(time.perf_counter() - t0, inc, bnd, source, nodes)
                trace.append(pt)
                if on_progress is not None:
                    on_progress(pt)

        def take_injected() -> None:
            try:
                got = inject()
            except Exception:  # a broken source must not kill the search
                return
            if got is None:
                return
            xs = np.atleast_2d(np.asarray(got, dtype=np.float64))
            if xs.shape != (k, n):
                return
            values = np.abs(network.forward(xs) - T).sum(axis=1)
            zs = xs if reduction is None else reduction.drop(xs)
            took = False
            for j, srch in enumerate(searches):
                if space.contains(xs[j]):
                    took |= bool(srch.offer(zs[j], float(values[j]), do_polish=False))
            if took:
                report("adjoint")

        if k > 1:  # every target has a design before the first one's turn
            seed_incumbents(searches, starts, seed)
        else:
            searches[0].polish_until = deadline
            searches[0].start(starts[0], polished_start)
        report()
        reason = ""
        for j, s in enumerate(searches):
            now = time.perf_counter()
            my_deadline = now + (deadline - now) / (k - j)
            if not s.started:
                if stop is not None and stop.is_set():
                    reason = "stopped"
                    break
                if now >= deadline:
                    reason = "time limit"
                    break
                s.polish_until = my_deadline
                s.start(starts[j], polished_start)
                report(j=j)
            while s.heap and not s.certified():
                now = time.perf_counter()
                if stop is not None and stop.is_set():
                    reason = "stopped"
                    break
                if now >= my_deadline:
                    if now >= deadline:
                        reason = "time limit"
                    break
                if max_nodes is not None and totals()[2] >= max_nodes:
                    reason = "node limit"
                    break
                if stall_after is not None and now - t0 >= stall_after and totals()[1] <= 0.0:
                    reason = "stalled"
                    break
                if inject is not None:
                    take_injected()
                s.step(my_deadline)
                report(j=j)
            if reason:
                break
        report()
    return _result(network, T, searches, tree, trace, reason, abs_gap, t0, net, reduction)


def _result(network, T, searches, tree, trace, reason, abs_gap, t0, net, reduction) -> BabResult:
    for s in searches:  # whatever is left open stays open in the tree
        for node in s.open_nodes():
            node.status = "open"
    if any(s.x is None for s in searches):
        if all(s.started for s in searches) or reason not in ("stopped", "time limit"):
            status, message = "infeasible", "no design was found"
        else:  # targets left unsearched by the clock or a stop, without a sampled design
            status, message = stop_status(False, reason)
            message = f"{message}; some targets have no design yet"
        return BabResult(
            status, None, np.inf, 0.0, np.inf, int(sum(s.nodes for s in searches)),
            time.perf_counter() - t0, trace, tree, message,
            root_unstable=_root_counts(searches),
        )  # fmt: skip
    X = np.stack([s.x for s in searches])
    outputs = net.forward(X)  # the search's own outputs (over the reduced inputs, if any)
    if reduction is not None:
        X = reduction.lift(X)
    objective = float(np.abs(network.forward(X) - T).sum())
    bound = min(float(sum(s.bound() for s in searches)), objective)
    status, message = stop_status(all(s.certified() for s in searches), reason)
    return BabResult(
        status,
        X,
        objective,
        max(bound, 0.0),
        relative_gap(objective, bound, abs_gap),
        int(sum(s.nodes for s in searches)),
        time.perf_counter() - t0,
        trace,
        tree,
        message,
        outputs,
        _root_counts(searches),
    )


def _root_counts(searches) -> list[int] | None:
    """Unstable ReLUs per layer at the root box (the first search that bounded it)."""
    return next((s.root_unstable for s in searches if s.root_unstable is not None), None)


def solve_box(network, target, lower=0.0, upper=1.0, **kw) -> BabResult:
    """:func:`branch_and_bound` on the box ``[lower, upper]`` (for notebooks); ``kw`` takes
    the design keywords ``grid`` and ``fixed`` and the solver's keywords."""
    design = {key: kw.pop(key) for key in ("grid", "fixed") if key in kw}
    space = DesignSpace.create(network.input_size, lower, upper, **design)
    return branch_and_bound(network, target, space, **kw)
