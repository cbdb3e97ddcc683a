"""What the subset searches share: their result and the checks of their arguments.

:class:`SelectionResult` is the outcome of :func:`~nsmlib.baselines.selection.brute_force_selection`
and :func:`~nsmlib.baselines.selection.genetic_selection`: the best subset, its designs, every
evaluated subset and the search's cost and certificate.  The private helpers check the
candidate set and ``select``, wrap an iterable in an optional progress bar and build the
result from the best evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from nsmlib.baselines.selection.evaluator import Certified, Subset, SubsetEvaluation, check_subset
from nsmlib.errors import InputError


@dataclass
class SelectionResult(Certified):
    r"""The best subset a selection search found, with what it cost.

    Attributes
    ----------
    method
        ``"brute force"`` or ``"genetic"``.
    subset
        The best subset (sorted input indices).
    objective
        Its objective :math:`\sum_j \|F(x^j) - t^j\|_1`.
    designs
        ``(k, n)`` designs on that subset, one per target.
    seconds
        Wall time of the whole search.
    evaluations
        Continuous inversions run (cache hits not counted).
    bound
        A lower bound on the selection problem over the searched subsets (certified brute force
        only: the minimum of the subsets' dual bounds); ``-inf`` otherwise.
    gap
        Relative gap between ``objective`` and ``bound`` (``inf`` without a bound).
    status
        ``"optimal"`` (certified brute force whose gap closed), ``"time_limit"`` (certified brute
        force with a subset left open) or ``"heuristic"``.
    evaluated
        Every evaluated subset's :class:`SubsetEvaluation`, by subset.
    history
        Genetic algorithm: the best objective after each generation (entry 0: the initial
        population); brute force: empty.
    trace
        ``(evaluations, seconds, best objective so far)`` after each new evaluation.
    candidates
        The inputs the search could choose from.
    """

    method: str
    subset: Subset
    objective: float
    designs: np.ndarray | None
    seconds: float
    evaluations: int
    bound: float = -np.inf
    gap: float = np.inf
    status: str = "heuristic"
    evaluated: dict[Subset, SubsetEvaluation] = field(default_factory=dict)
    history: list[float] = field(default_factory=list)
    trace: list[tuple[int, float, float]] = field(default_factory=list)
    candidates: tuple[int, ...] = ()

    def table(self) -> list[SubsetEvaluation]:
        """Every evaluated subset, best objective first (ties by subset)."""
        return sorted(self.evaluated.values(), key=lambda e: (e.objective, e.subset))

    def objectives(self) -> dict[Subset, float]:
        """``{subset: objective}`` of every evaluated subset."""
        return {s: e.objective for s, e in self.evaluated.items()}

    def summary(self, names: Sequence[str] | None = None) -> str:
        """One line: method, subset (by name if given), objective, certificate, cost."""
        label = ", ".join(names[i] for i in self.subset) if names else str(self.subset)
        cert = ""
        if np.isfinite(self.bound):
            cert = f", bound {self.bound:.6g}, gap {self.gap:.3g} ({self.status})"
        return (
            f"{self.method}: {{{label}}} objective {self.objective:.6g}{cert}, "
            f"{self.evaluations} evaluations, {self.seconds:.1f} s"
        )


def selection_result(
    method: str, winner: SubsetEvaluation, t0: float, evaluations: int, **fields
) -> SelectionResult:
    """The result of a search begun at ``t0`` (:func:`time.perf_counter`) whose best evaluation
    is ``winner``: its subset, objective and designs, the seconds since ``t0``, ``evaluations``
    and the other ``fields`` of :class:`SelectionResult`."""
    return SelectionResult(
        method=method,
        subset=winner.subset,
        objective=float(winner.objective),
        designs=winner.designs,
        seconds=time.perf_counter() - t0,
        evaluations=evaluations,
        **fields,
    )


def check_candidates(candidates: Iterable[int] | None, n: int) -> tuple[int, ...]:
    """The candidate inputs as a non-empty subset of ``0..n-1`` (all ``n`` for ``None``)."""
    if candidates is None:
        return tuple(range(n))
    c = check_subset(candidates, n)
    if not c:
        raise InputError("the candidate set is empty")
    return c


def progress_bar(iterable, total: int, desc: str, enabled: bool):
    """``iterable`` behind a tqdm bar (or a bare bar to update by hand, for ``None``)."""
    if not enabled:
        return iterable
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, leave=False)


def check_select(select: int) -> int:
    """``select`` (how many inputs a selection may use) as a positive integer."""
    if int(select) != select or select < 1:
        raise InputError(f"select must be a positive integer, got {select}")
    return int(select)
