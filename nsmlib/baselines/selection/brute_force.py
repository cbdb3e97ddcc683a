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
    _gap_closed,
)
from nsmlib.baselines.selection.search import (
    SelectionResult,
    _candidates,
    _check_select,
    _progress,
    _result,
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
    bar = _progress(None, len(subsets), desc, progress) if progress else None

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
    select = _check_select(select)
    ev = evaluator or SubsetEvaluator(network, targets, lower, upper, certify=certify, **options)
    cand = _candidates(candidates, ev.network.input_size)
    sizes = _sizes(ev, cand, select)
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
    subsets = [s for d in sizes for s in itertools.combinations(cand, d)]
    first = ev.evaluations
    heur: SubsetEvaluator | None = None
    best: list = [np.inf, None]  # best objective known, its evaluation
    trace: list[tuple[int, float, float]] = []
    evaluated: dict[Subset, SubsetEvaluation] = {}

    remote = [0]  # evaluations made on the client's workers

    def count() -> int:
        return ev.evaluations - first + (heur.evaluations if heur is not None else 0) + remote[0]

    def record(e: SubsetEvaluation, table: bool = True) -> None:
        before = trace[-1][0] if trace else 0
        if table:
            evaluated[e.subset] = e
        if (
            e.designs is not None
            and e.objective <= best[0]
            and (e.objective < best[0] or best[1] is None or best[1].method != "milp")
        ):
            best[0], best[1] = e.objective, e
        if count() > before:
            trace.append((count(), time.perf_counter() - t0, best[0]))

    def run(evaluator, order, desc, table=True, cutoff=lambda: None, starts=None):
        for e, far in _evaluate_all(evaluator, order, client, cutoff, starts or {}, desc, progress):
            remote[0] += int(far)
            record(e, table=table)
            yield e

    if not ev.certify:
        for _ in run(ev, subsets, "brute force"):
            pass
        status, bound, gap = "heuristic", -np.inf, np.inf
    else:
        starts: dict[Subset, np.ndarray | None] = {}
        order = subsets
        if prune:
            heur = SubsetEvaluator(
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
            for h in run(heur, subsets, "brute force (heuristic)", table=False):
                scores[h.subset], starts[h.subset] = h.objective, h.designs
            order = sorted(subsets, key=lambda s: (scores[s], s))

        def cutoff():
            return best[0] if prune and np.isfinite(best[0]) else None

        for _ in run(ev, order, "brute force (MILP)", cutoff=cutoff, starts=starts):
            pass
        bound = min(e.bound for e in evaluated.values())
        gap = relative_gap(best[0], bound)
        status = "optimal" if _gap_closed(gap, ev.mip_gap) else "time_limit"
    return _result(
        "brute force",
        best[1],
        t0,
        count(),
        bound=float(bound),
        gap=float(gap),
        status=status,
        evaluated=evaluated,
        trace=trace,
        candidates=cand,
    )
