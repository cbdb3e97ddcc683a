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
from dataclasses import dataclass, field, fields, replace

import numpy as np

from nsmlib.bab.core import StopRule, Trace, stop_status
from nsmlib.bab.reduce import eliminate
from nsmlib.bab.search import ROOT_SAMPLES, SPLITS, Search, seed_incumbents
from nsmlib.bab.threads import blas_threads
from nsmlib.bab.tree import Tree
from nsmlib.bounds.crown import array_net
from nsmlib.design import DesignSpace, InfeasibleDesignError, check_targets
from nsmlib.design.rows import LinearRows
from nsmlib.errors import DimensionError, InputError
from nsmlib.result import ABS_GAP, Certificate, TracePoint, certificate


class UnsupportedByBab(InputError):
    """The design space holds a constraint that the input-splitting search cannot handle;
    the message names it (solve with the MILP instead)."""


@certificate
class BabResult(Certificate):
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


@dataclass(frozen=True)
class BabSettings:
    r"""The settings of :func:`branch_and_bound` (its keywords of the same names).

    Attributes
    ----------
    time_limit
        Wall seconds, checked between batches.
    mip_gap, abs_gap
        The search stops when incumbent minus bound is within
        :math:`\max(\epsilon_{abs}, \epsilon_{rel} |f^*|)`.
    seed
        Seeds the root's uniform sample of designs (:data:`nsmlib.bab.search.ROOT_SAMPLES`);
        the search is otherwise deterministic.
    batch
        Boxes split per batch (each gives two children, bounded together).
    max_nodes
        Stop after this many nodes (status ``time_limit``).
    record_tree
        Keep every node in :attr:`BabResult.tree`.
    threads
        BLAS threads during the search (:func:`~nsmlib.bab.threads.blas_threads`).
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

    time_limit: float = 60.0
    mip_gap: float = 1e-4
    abs_gap: float = ABS_GAP
    seed: int = 0
    batch: int = 64
    max_nodes: int | None = None
    record_tree: bool = True
    threads: int = 1
    split: str = "auto"
    samples: int = ROOT_SAMPLES
    stall_after: float | None = None
    polished_start: bool = False

    def check(self) -> BabSettings:
        """Raise :class:`~nsmlib.errors.InputError` for a bad split or time limit."""
        if self.split not in SPLITS:
            raise InputError(f"split must be one of {SPLITS}, got {self.split!r}")
        if self.time_limit <= 0:
            raise InputError("time limit must be positive")
        return self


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
    settings: BabSettings | None = None,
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
    start
        Optional designs ``(k, n)`` offered as first incumbents.
    on_progress
        Called with a :class:`~nsmlib.result.TracePoint` (``source="bab"``) whenever the
        summed incumbent or bound improves.
    stop
        A ``threading.Event``; once set the search returns its best design and bound.
    tree
        A :class:`~nsmlib.bab.tree.Tree` to record into (it fills while the search runs, so a
        live view can draw it); ``None`` makes a new one.
    inject
        Asked between batches for designs ``(k, n)`` found elsewhere (the neural adjoint of
        :mod:`nsmlib.methods.hybrid`), or ``None``; each that improves a target's incumbent is
        taken, and the trace records it with source ``adjoint``.
    time_limit, mip_gap, abs_gap, seed, batch, max_nodes
        Fields of :class:`BabSettings` (see there).
    record_tree, threads, split, samples, stall_after, polished_start
        Fields of :class:`BabSettings` too.
    settings
        A :class:`BabSettings` in place of those keywords, which must then be left at their
        defaults.
    """
    given = {
        "time_limit": time_limit, "mip_gap": mip_gap, "abs_gap": abs_gap, "seed": seed,
        "batch": batch, "max_nodes": max_nodes, "record_tree": record_tree,
        "threads": threads, "split": split, "samples": samples, "stall_after": stall_after,
        "polished_start": polished_start,
    }  # fmt: skip
    cfg = _settings(settings, given).check()
    t0 = time.perf_counter()
    check_supported(space)
    if space.n != network.input_size:
        raise DimensionError(
            f"design space has {space.n} inputs but the network takes {network.input_size}"
        )
    T = check_targets(network, targets)
    starts = _starts(start, T.shape[0], space.n)
    tree = (tree if tree is not None else Tree()) if cfg.record_tree else None
    try:
        space.check_feasible()
    except InfeasibleDesignError as exc:
        return BabResult(
            "infeasible", None, np.inf, np.inf, np.inf, 0, 0.0, [], tree, str(exc)
        )  # fmt: skip
    run = _Run(network, T, space, cfg, t0, tree, starts)
    with blas_threads(cfg.threads):
        run.searches = run.make_searches()
        progress = _Progress(run, on_progress)
        reason = _search_all(run, progress, stop, inject)
        progress.report()
    return _result(run, progress.trace.points, reason)


def _settings(settings: BabSettings | None, given: dict) -> BabSettings:
    """``settings``, or the keywords' values as settings (not both)."""
    if settings is None:
        return BabSettings(**given)
    defaults = BabSettings()
    changed = [f.name for f in fields(BabSettings) if given[f.name] != getattr(defaults, f.name)]
    if changed:
        raise InputError(f"give either settings or the keywords {changed}, not both")
    return replace(settings)


class _Run:
    """What one call searches: the targets, the (reduced) design space and one
    :class:`~nsmlib.bab.search.Search` per target."""

    def __init__(self, network, T, space, cfg: BabSettings, t0, tree, starts) -> None:
        self.network, self.T, self.space, self.cfg, self.t0 = network, T, space, cfg, t0
        self.deadline = t0 + float(cfg.time_limit)
        self.k, self.n = T.shape[0], space.n
        self.tree = tree
        self.reduction = reduction = eliminate(network, space)
        self.inner_net, self.inner = (
            (network, space) if reduction is None else (reduction.network, reduction.space)
        )
        self.starts = starts
        if reduction is not None:
            self.starts = [[reduction.drop(x)[0] for x in s] for s in starts]
            if tree is not None:
                tree.inputs = [int(i) for i in reduction.keep]
        self.searches: list[Search] = []
        self.net = None

    def make_searches(self) -> list[Search]:
        inner, cfg = self.inner, self.cfg
        lo, up = inner.bound_box()
        rows = LinearRows.from_space(inner)
        steps = inner.steps.copy()
        for i in inner.fixed:
            steps[i] = 0.0
        self.net = net = array_net(self.inner_net)
        return [
            Search(
                net,
                self.T[j],
                lo,
                up,
                inner.lower,
                steps,
                mip_gap=cfg.mip_gap,
                abs_gap=cfg.abs_gap / self.k,
                batch=cfg.batch,
                t0=self.t0,
                tree=self.tree,
                target_index=j,
                rows=rows,
                split=cfg.split,
                seed=cfg.seed,
                samples=cfg.samples,
            )  # fmt: skip
            for j in range(self.k)
        ]


class _Progress:
    """The summed trace of the targets' searches, and the designs injected from outside."""

    def __init__(self, run: _Run, on_progress) -> None:
        self.run = run
        self.trace = Trace(t0=run.t0, emit=on_progress)
        # each target's incumbent, bound and nodes, refreshed for the target that moved (a
        # sum over every search after each step would cost k^2 with thousands of targets)
        self.per = np.zeros((3, run.k))

    def refresh(self, j: int | None = None) -> None:
        for i in range(self.run.k) if j is None else (j,):
            srch = self.run.searches[i]
            self.per[:, i] = srch.incumbent, srch.lower_bound(), srch.nodes

    def totals(self) -> tuple[float, float, int]:
        return float(self.per[0].sum()), float(self.per[1].sum()), int(self.per[2].sum())

    def report(self, source: str = "bab", j: int | None = None) -> None:
        self.refresh(j)
        inc, bnd, nodes = self.totals()
        self.trace.record(inc, bnd, nodes, source)

    def take_injected(self, inject) -> None:
        """Offer the designs ``inject()`` returns (a broken source must not kill the
        search)."""
        run = self.run
        try:
            got = inject()
        except Exception:
            return
        if got is None:
            return
        xs = np.atleast_2d(np.asarray(got, dtype=np.float64))
        if xs.shape != (run.k, run.n):
            return
        values = np.abs(run.network.forward(xs) - run.T).sum(axis=1)
        zs = xs if run.reduction is None else run.reduction.drop(xs)
        took = False
        for j, srch in enumerate(run.searches):
            if run.space.contains(xs[j]):
                took |= bool(srch.offer(zs[j], float(values[j]), do_polish=False))
        if took:
            self.report("adjoint")


def _search_all(run: _Run, progress: _Progress, stop, inject) -> str:
    """Every target in turn on its share of the time left; returns what stopped the search
    (``""``: every target searched to the end)."""
    cfg, searches, deadline = run.cfg, run.searches, run.deadline
    if run.k > 1:  # every target has a design before the first one's turn
        seed_incumbents(searches, run.starts, cfg.seed)
    else:
        searches[0].polish_until = deadline
        searches[0].start(run.starts[0], cfg.polished_start)
    progress.report()

    def stalled() -> str:
        late = time.perf_counter() - run.t0 >= cfg.stall_after
        return "stalled" if late and progress.totals()[1] <= 0.0 else ""

    checks = () if cfg.stall_after is None else (stalled,)
    before = None if inject is None else (lambda: progress.take_injected(inject))
    for j, s in enumerate(searches):
        now = time.perf_counter()
        my_deadline = now + (deadline - now) / (run.k - j)
        if not s.started:
            if stop is not None and stop.is_set():
                return "stopped"
            if now >= deadline:
                return "time limit"
            s.polish_until = my_deadline
            s.start(run.starts[j], cfg.polished_start)
            progress.report(j=j)
        s.deadline = my_deadline
        rule = StopRule(deadline=my_deadline, max_nodes=cfg.max_nodes, stop=stop, checks=checks)
        reason = s.core.run(
            rule, nodes=lambda: progress.totals()[2], before=before,
            after=lambda j=j: progress.report(j=j),
        )  # fmt: skip
        if reason == "time limit" and time.perf_counter() < deadline:
            reason = ""  # this target's share is spent: the next one's turn
        if reason:
            return reason
    return ""


def _result(run: _Run, trace: list[TracePoint], reason: str) -> BabResult:
    searches, network, T, tree, t0 = run.searches, run.network, run.T, run.tree, run.t0
    for s in searches:  # whatever is left open stays open in the tree
        for node in s.open_nodes():
            node.status = "open"
    nodes = int(sum(s.nodes for s in searches))
    if any(s.x is None for s in searches):
        if all(s.started for s in searches) or reason not in ("stopped", "time limit"):
            status, message = "infeasible", "no design was found"
        else:  # targets left unsearched by the clock or a stop, without a sampled design
            status, message = stop_status(False, reason)
            message = f"{message}; some targets have no design yet"
        return BabResult(
            status, None, np.inf, 0.0, np.inf, nodes, time.perf_counter() - t0, trace, tree,
            message, root_unstable=_root_counts(searches),
        )  # fmt: skip
    X = np.stack([s.x for s in searches])
    outputs = run.net.forward(X)  # the search's own outputs (over the reduced inputs, if any)
    if run.reduction is not None:
        X = run.reduction.lift(X)
    objective = float(np.abs(network.forward(X) - T).sum())
    bound = min(float(sum(s.lower_bound() for s in searches)), objective)
    status, message = stop_status(all(s.certified() for s in searches), reason)
    return BabResult(
        status, X, objective, max(bound, 0.0),
        Certificate.gap_of(objective, bound, run.cfg.abs_gap), nodes,
        time.perf_counter() - t0, trace, tree, message, outputs, _root_counts(searches),
    )  # fmt: skip


def _root_counts(searches) -> list[int] | None:
    """Unstable ReLUs per layer at the root box (the first search that bounded it)."""
    return next((s.root_unstable for s in searches if s.root_unstable is not None), None)


def solve_box(network, target, lower=0.0, upper=1.0, **kw) -> BabResult:
    """:func:`branch_and_bound` on the box ``[lower, upper]`` (for notebooks); ``kw`` takes
    the design keywords ``grid`` and ``fixed`` and the solver's keywords."""
    design = {key: kw.pop(key) for key in ("grid", "fixed") if key in kw}
    space = DesignSpace.create(network.input_size, lower, upper, **design)
    return branch_and_bound(network, target, space, **kw)
