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

    def count() -> int:
        return ev.evaluations - first + (heur.evaluations if heur is not None else 0)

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

    if not ev.certify:
        for s in _progress(subsets, total, "brute force", progress):
            record(ev(s))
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
            for s in _progress(subsets, total, "brute force (heuristic)", progress):
                h = heur(s)
                scores[s], starts[s] = h.objective, h.designs
                record(h, table=False)
            order = sorted(subsets, key=lambda s: (scores[s], s))
        for s in _progress(order, total, "brute force (MILP)", progress):
            cutoff = best[0] if prune and np.isfinite(best[0]) else None
            record(ev(s, cutoff=cutoff, start=starts.get(s)))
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
