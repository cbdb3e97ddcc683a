r"""Brute-force material selection: evaluate every subset of :math:`D` candidate inputs.

:func:`brute_force_selection` evaluates :math:`f(S)`
(:class:`~nsmlib.baselines.selection.evaluator.SubsetEvaluator`) on every :math:`D`-subset of the
candidates, for small :math:`\binom KD` (:func:`count_subsets`, at most :data:`SUBSET_LIMIT`
unless forced), and keeps the best:

.. math::

    S^\star = \arg\min_{S \subseteq C,\ |S| = D} f(S), \qquad
    \underline f = \min_{S} \underline f(S) \le \min_S f(S).

Certified, the minimum over subsets of the MILPs' dual bounds :math:`\underline f(S)` is a bound
for the whole selection problem, and a subset's MILP stops as soon as its bound shows it cannot
beat the best design known (pruning).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Sequence

import numpy as np

from nsmlib.baselines.selection.evaluator import (
    Subset,
    SubsetEvaluation,
    SubsetEvaluator,
    gap_closed,
)
from nsmlib.baselines.selection.search import (
    SelectionResult,
    check_candidates,
    check_select,
    progress_bar,
    selection_result,
)
from nsmlib.errors import InputError
from nsmlib.result import relative_gap

SUBSET_LIMIT = 5000
"""Most subsets :func:`brute_force_selection` evaluates unless ``force=True``."""


def count_subsets(k: int, d: int) -> int:
    r""":math:`\binom{k}{d}`, the number of subsets a brute force evaluates."""
    return math.comb(int(k), int(d))


def _sizes(ev: SubsetEvaluator, candidates: Sequence[int], select: int) -> list[int]:
    """Subset sizes whose boxes cover every design with at most ``select`` non-zeros."""
    d = min(select, len(candidates))
    c = list(candidates)
    zero_inside = np.all((ev.lower[c] <= 0.0) & (ev.upper[c] >= 0.0))
    return [d] if zero_inside else list(range(d + 1))


BATCH = 8
"""Subsets per task when the brute force runs on a Dask client."""


def _evaluate_batch(batch, evaluator, cutoff=None, starts=None) -> list[SubsetEvaluation]:
    """One task: the evaluations of a batch of subsets (``cutoff`` prunes certified ones)."""
    starts = starts or {}
    return [evaluator(s, cutoff=cutoff, start=starts.get(s)) for s in batch]


def _evaluate_all(evaluator, subsets, client, cutoff, starts, desc, progress):
    """Every subset's evaluation, as they finish: here, or on ``client`` in batches of
    :data:`BATCH` with at most two batches per worker in flight, each batch submitted with the
    best objective known at that moment (``cutoff()``) so that pruning sees every result the
    client has returned so far."""
    bar = progress_bar(None, len(subsets), desc, progress) if progress else None

    def tick(n):
        if bar is not None:
            bar.update(n)

    if client is None:
        for s in subsets:
            yield evaluator(s, cutoff=cutoff(), start=starts.get(s)), False
            tick(1)
    else:
        from distributed import as_completed

        ev_f = client.scatter([evaluator], broadcast=True, hash=False)[0]
        batches = [subsets[i : i + BATCH] for i in range(0, len(subsets), BATCH)]
        in_flight = 2 * max(1, len(client.scheduler_info().get("workers", {})))

        def submit(b):
            part = {s: starts.get(s) for s in b if starts.get(s) is not None}
            return client.submit(_evaluate_batch, b, ev_f, cutoff(), part, pure=False)

        queue = iter(batches)
        ac = as_completed([submit(b) for b in itertools.islice(queue, in_flight)])
        for fut in ac:
            results = fut.result()
            for e in results:
                yield e, True
            tick(len(results))
            nxt = next(queue, None)
            if nxt is not None:
                ac.add(submit(nxt))
    if bar is not None:
        bar.close()


def brute_force_selection(
    network,
    targets,
    lower,
    upper,
    select: int,
    certify: bool = False,
    candidates: Iterable[int] | None = None,
    prune: bool = True,
    limit: int = SUBSET_LIMIT,
    force: bool = False,
    progress: bool = True,
    evaluator: SubsetEvaluator | None = None,
    client=None,
    **options,
) -> SelectionResult:
    r"""Evaluate :math:`f(S)` on every subset of ``select`` candidate inputs; keep the best.

    .. math::

        S^\star = \arg\min_{S \subseteq C,\ |S| = D} f(S), \qquad
        \underline f = \min_{S} \underline f(S) \le \min_S f(S)

    with :math:`\underline f(S)` the dual bound of the MILP on :math:`B_S` when ``certify``.
    When every candidate's box contains 0, the :math:`D`-subsets' boxes cover every design with
    at most :math:`D` non-zeros, so this is the selection problem of ``invert(select=D)``
    restricted to the candidates; otherwise every size up to :math:`D` is enumerated.

    Parameters
    ----------
    network, targets, lower, upper
        The problem, as for :func:`subset_objective`.
    select
        :math:`D`, the most inputs the designs may use together.
    certify
        Evaluate each subset by its MILP: the result carries a bound and a gap for the whole
        selection problem (over the candidates).
    candidates
        Inputs to choose from (default all).
    prune
        (``certify=True``) first evaluate every subset by the heuristic, then run the MILPs in
        order of heuristic objective, each started from its heuristic designs and stopped as
        soon as its bound shows that it cannot beat the best objective known (within the gap
        tolerance).  The certificate is the same; most subsets cost one LP or a few nodes.
    limit, force
        Refuse (:class:`~nsmlib.errors.InputError`) to evaluate more than ``limit`` subsets
        unless ``force``.
    progress
        Show a tqdm progress bar.
    evaluator
        A :class:`SubsetEvaluator` to use (and whose cache to reuse) instead of a new one.
    client
        A :class:`distributed.Client`: subsets are evaluated in batches of :data:`BATCH`, one
        task each, on its workers; pruning uses the best objective returned so far.  ``None``
        evaluates here.
    options
        :class:`SubsetEvaluator` options: ``heuristic``, ``time_limit``, ``threads``,
        ``mip_gap``, ``budget``, ``grid_steps``, ``seed``, ``cache``.

    Returns
    -------
    SelectionResult
        Best subset, objective, designs, every subset's evaluation (``table()``), seconds,
        evaluations; certified: ``bound``, ``gap``, ``status``.
    """
    t0 = time.perf_counter()
    select = check_select(select)
    ev = evaluator or SubsetEvaluator(network, targets, lower, upper, certify=certify, **options)
    cand = check_candidates(candidates, ev.network.input_size)
    sizes = _sizes(ev, cand, select)
    _check_count(cand, sizes, limit, force)
    subsets = [s for d in sizes for s in itertools.combinations(cand, d)]
    sweep = _Sweep(t0, ev, client, progress)
    if not ev.certify:
        sweep.exhaust(ev, subsets, "brute force")
        status, bound, gap = "heuristic", -np.inf, np.inf
    else:
        order, starts = sweep.heuristic_order(subsets) if prune else (subsets, {})

        def cutoff():
            return sweep.best[0] if prune and np.isfinite(sweep.best[0]) else None

        sweep.exhaust(ev, order, "brute force (MILP)", cutoff=cutoff, starts=starts)
        bound = min(e.bound for e in sweep.evaluated.values())
        gap = relative_gap(sweep.best[0], bound)
        status = "optimal" if gap_closed(gap, ev.mip_gap) else "time_limit"
    return selection_result(
        "brute force",
        sweep.best[1],
        t0,
        sweep.count(),
        bound=float(bound),
        gap=float(gap),
        status=status,
        evaluated=sweep.evaluated,
        trace=sweep.trace,
        candidates=cand,
    )


def _check_count(cand: Sequence[int], sizes: list[int], limit: int, force: bool) -> None:
    """:class:`InputError` when the subsets of ``sizes`` of ``cand`` are more than ``limit``
    (unless ``force``)."""
    total = sum(count_subsets(len(cand), d) for d in sizes)
    if total > limit and not force:
        what = (
            f"C({len(cand)}, {sizes[0]}) = {total} subsets"
            if len(sizes) == 1
            else f"{total} subsets of sizes 0..{sizes[-1]} of {len(cand)} candidates"
        )
        raise InputError(
            f"brute force over {what} exceeds the limit of {limit}; pass force=True, fewer "
            "candidates or a smaller select"
        )


class _Sweep:
    """The state of one brute force: the best objective known and its evaluation (``best``),
    the trace of ``(evaluations, seconds, best)`` rows, and every subset's evaluation
    (``evaluated``, the MILP's when certified)."""

    def __init__(self, t0: float, ev: SubsetEvaluator, client, progress: bool) -> None:
        self.t0 = t0
        self.ev = ev
        self.client = client
        self.progress = progress
        self.first = ev.evaluations
        self.heur: SubsetEvaluator | None = None
        self.best: list = [np.inf, None]  # best objective known, its evaluation
        self.trace: list[tuple[int, float, float]] = []
        self.evaluated: dict[Subset, SubsetEvaluation] = {}
        self.remote = 0  # evaluations made on the client's workers

    def count(self) -> int:
        """Evaluations made so far, here and on the client's workers."""
        heur = self.heur
        return (
            self.ev.evaluations
            - self.first
            + (heur.evaluations if heur is not None else 0)
            + self.remote
        )

    def record(self, e: SubsetEvaluation, table: bool = True) -> None:
        """Keep ``e`` (in the table when ``table``); a better design becomes the best (a MILP's
        evaluation wins a tie), and a new evaluation adds a trace row."""
        trace, best = self.trace, self.best
        before = trace[-1][0] if trace else 0
        if table:
            self.evaluated[e.subset] = e
        if (
            e.designs is not None
            and e.objective <= best[0]
            and (e.objective < best[0] or best[1] is None or best[1].method != "milp")
        ):
            best[0], best[1] = e.objective, e
        if self.count() > before:
            trace.append((self.count(), time.perf_counter() - self.t0, best[0]))

    def run(self, evaluator, order, desc, table=True, cutoff=lambda: None, starts=None):
        """Evaluate the subsets of ``order`` (:func:`_evaluate_all`), recording and yielding
        each evaluation."""
        for e, far in _evaluate_all(
            evaluator, order, self.client, cutoff, starts or {}, desc, self.progress
        ):
            self.remote += int(far)
            self.record(e, table=table)
            yield e

    def exhaust(self, evaluator, order, desc, cutoff=lambda: None, starts=None) -> None:
        """:meth:`run` to its end."""
        for _ in self.run(evaluator, order, desc, cutoff=cutoff, starts=starts):
            pass

    def heuristic_order(
        self, subsets: list[Subset]
    ) -> tuple[list[Subset], dict[Subset, np.ndarray | None]]:
        """Evaluate every subset by the heuristic (kept out of the table): the subsets by
        heuristic objective, and each one's heuristic designs (the MILPs' starts)."""
        starts: dict[Subset, np.ndarray | None] = {}
        ev = self.ev
        self.heur = SubsetEvaluator(
            ev.network,
            ev.targets,
            ev.lower,
            ev.upper,
            heuristic=ev.heuristic,
            budget=ev.budget,
            grid_steps=ev.grid_steps,
            seed=ev.seed,
            cache=ev.cache,
        )
        scores = {}
        for h in self.run(self.heur, subsets, "brute force (heuristic)", table=False):
            scores[h.subset], starts[h.subset] = h.objective, h.designs
        return sorted(subsets, key=lambda s: (scores[s], s)), starts
