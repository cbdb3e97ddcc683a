r"""The evaluator of material selection: :math:`f(S)`, the continuous inversion on a subset.

For a subset :math:`S` of the :math:`K` inputs,

.. math::

    f(S) = \min_{x^1, \dots, x^k \in B_S} \; \sum_{j=1}^k \|F(x^j) - t^j\|_1,

where :math:`B_S` is the design box :math:`\underline x \le x \le \overline x` restricted to
:math:`S` (:math:`x_i = 0` for :math:`i \notin S`).  :class:`SubsetEvaluator` evaluates it by a
fast heuristic (:data:`HEURISTICS`: the library's batched gradient search polished exactly on
its linear piece, or a dense grid over :math:`B_S` polished the same way), or certified, by the
MILP on :math:`B_S` (objective, dual bound, gap; optionally stopped at a cutoff, "pruned").
Every evaluation is cached per subset and setting, so a search never runs the same continuous
inversion twice; :func:`subset_objective` is the one-call form.  Each evaluation is a
:class:`SubsetEvaluation`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from nsmlib.bounds.base import check_box
from nsmlib.design import check_targets
from nsmlib.errors import InputError
from nsmlib.heuristics.polish import polish
from nsmlib.problem import InverseProblem, invert
from nsmlib.result import ABS_GAP
from nsmlib.shipped import read_network

HEURISTICS = ("gradient", "grid")
"""Heuristic evaluations of a subset: ``gradient`` (the library's polished gradient start,
:meth:`nsmlib.InverseProblem.starting_design`) and ``grid`` (a dense grid over the subset's
box, each target's best grid point polished exactly)."""

GRID_POINT_LIMIT = 250_000
"""Most grid points the ``grid`` heuristic evaluates (``(grid_steps + 1) ** |S|``)."""


Subset = tuple[int, ...]


class Certified:
    """The certificate test that :class:`SubsetEvaluation` and
    :class:`~nsmlib.baselines.selection.search.SelectionResult` share (both have ``status``)."""

    @property
    def certified(self) -> bool:
        """Whether ``objective`` is proven optimal (``status == "optimal"``: within the MILP
        gap)."""
        return self.status == "optimal"


def gap_closed(gap: float, mip_gap: float) -> bool:
    """Whether a relative ``gap`` counts as closed at the MILP tolerance ``mip_gap`` (at least
    1e-9, with a relative slack of 1e-4 for the solver's round-off)."""
    return gap <= max(mip_gap, 1e-9) * 1.0001


@dataclass
class SubsetEvaluation(Certified):
    r"""The continuous inversion of all targets on one subset :math:`S`.

    Attributes
    ----------
    subset
        The inputs allowed to be non-zero, sorted.
    objective
        :math:`\sum_j \|F(x^j) - t^j\|_1` of ``designs``, re-simulated (``inf`` without designs).
    designs
        ``(k, n)`` designs, zero outside ``subset`` (``None`` if a pruned MILP found none).
    seconds
        Wall time of this evaluation.
    method
        ``"gradient"``, ``"grid"`` or ``"milp"``.
    bound
        A lower bound on :math:`f(S)`: the MILP's dual bound, ``-inf`` for heuristics.
    gap
        Relative gap between ``objective`` and ``bound`` (``inf`` for heuristics).
    status
        ``"heuristic"``; or the MILP's status (``"optimal"``, ``"time_limit"``, ...), or
        ``"pruned"`` when the MILP stopped because its bound reached the cutoff: the subset
        cannot beat the best design known by more than the tolerance.
    """

    subset: Subset
    objective: float
    designs: np.ndarray | None
    seconds: float
    method: str
    bound: float = -np.inf
    gap: float = np.inf
    status: str = "heuristic"


def check_subset(subset: Iterable[int], n: int) -> Subset:
    """``subset`` as a sorted tuple of distinct input indices in ``0..n-1``."""
    try:
        s = tuple(sorted(int(i) for i in subset))
    except (TypeError, ValueError) as exc:
        raise InputError(f"a subset is a collection of input indices, got {subset!r}") from exc
    if len(set(s)) != len(s):
        raise InputError(f"subset {s} repeats an input")
    if s and not (0 <= s[0] and s[-1] < n):
        raise InputError(f"subset {s} names inputs outside 0..{n - 1}")
    return s


class SubsetEvaluator:
    r"""Evaluates :math:`f(S)` for subsets of one selection problem, with a per-subset cache.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
    targets
        One target or a ``(k, outputs)`` matrix of targets (one design each).
    lower, upper
        The design box (a number or one value per input).
    certify
        ``False``: the heuristic below; ``True``: the MILP on the subset's box
        (:func:`nsmlib.invert`), giving a dual bound and a gap.
    heuristic
        ``"gradient"`` (:meth:`nsmlib.InverseProblem.starting_design`: batched Adam, then exact
        polishing on the linear piece) or ``"grid"`` (``(grid_steps + 1) ** |S|`` grid points of
        the subset's box, each target's best one polished exactly; deterministic, for small
        :math:`|S|`).
    time_limit
        Seconds per MILP (``certify=True``).
    threads
        HiGHS threads.
    mip_gap
        Relative gap at which a subset's MILP stops (and counts as certified).
    budget
        Seconds of gradient search for all targets together (``gradient``; the library gives each
        target at least 0.05 s).
    grid_steps
        Grid intervals per input (``grid``).
    seed
        Seed of the gradient search.
    cache
        A dict to keep evaluations in (shared between evaluators of the *same* problem);
        default a new one.
    """

    def __init__(
        self,
        network,
        targets,
        lower=0.0,
        upper=1.0,
        certify: bool = False,
        heuristic: str = "gradient",
        time_limit: float = 30.0,
        threads: int | None = 1,
        mip_gap: float = 1e-4,
        budget: float = 0.05,
        grid_steps: int = 40,
        seed: int = 0,
        cache: dict | None = None,
    ) -> None:
        if heuristic not in HEURISTICS:
            raise InputError(f"unknown heuristic {heuristic!r}; choose one of {HEURISTICS}")
        if time_limit <= 0:
            raise InputError("time limit must be positive")
        if int(grid_steps) != grid_steps or grid_steps < 1:
            raise InputError(f"grid_steps must be a positive integer, got {grid_steps}")
        self.network = read_network(network)
        self.targets = check_targets(self.network, targets)
        self.lower, self.upper = check_box(self.network, lower, upper)
        self.certify = bool(certify)
        self.heuristic = heuristic
        self.time_limit = float(time_limit)
        self.threads = threads
        self.mip_gap = float(mip_gap)
        self.budget = float(budget)
        self.grid_steps = int(grid_steps)
        self.seed = int(seed)
        self.cache: dict = {} if cache is None else cache
        self.evaluations = 0

    @property
    def mode(self) -> str:
        """``"milp"`` when certifying, else the heuristic's name."""
        return "milp" if self.certify else self.heuristic

    @property
    def key(self) -> str:
        """The evaluation settings' part of the cache key (``"grid-40"``, ``"milp"``, ...)."""
        return f"grid-{self.grid_steps}" if self.mode == "grid" else self.mode

    def box(self, subset: Subset) -> tuple[np.ndarray, np.ndarray]:
        """The design box restricted to ``subset``: zero (both ends) outside it."""
        on = np.zeros(self.network.input_size, dtype=bool)
        on[list(subset)] = True
        return np.where(on, self.lower, 0.0), np.where(on, self.upper, 0.0)

    def objective_of(self, xs: np.ndarray) -> float:
        """:math:`\\sum_j \\|F(x^j) - t^j\\|_1` re-simulated in float64."""
        return float(np.abs(self.network.forward(np.atleast_2d(xs)) - self.targets).sum())

    def __call__(
        self,
        subset: Iterable[int],
        cutoff: float | None = None,
        start: np.ndarray | None = None,
    ) -> SubsetEvaluation:
        """:math:`f(S)` for ``subset``, from the cache when already evaluated.

        Parameters
        ----------
        subset
            Input indices.
        cutoff
            (``certify=True``) stop the MILP once its dual bound reaches ``cutoff`` minus the
            tolerance ``max(abs_gap, mip_gap * |cutoff|)``: the subset cannot beat a design of
            objective ``cutoff`` by more than that, and its status is ``"pruned"``.
        start
            (``certify=True``) ``(k, n)`` designs to start the MILP from (default: the
            library's gradient start).
        """
        s = check_subset(subset, self.network.input_size)
        key = (s, self.key)
        hit = self.cache.get(key)
        if hit is not None and not (
            hit.status == "pruned" and (cutoff is None or hit.bound < self._prune_level(cutoff))
        ):
            return hit
        self.evaluations += 1
        lo, up = self.box(s)
        if not s or np.all(lo == up):
            out = self._fixed(s)
        elif self.certify:
            out = self._milp(s, cutoff, start)
        elif self.heuristic == "grid":
            out = self._grid(s)
        else:
            out = self._gradient(s)
        self.cache[key] = out
        return out

    def _prune_level(self, cutoff: float) -> float:
        return cutoff - max(ABS_GAP, self.mip_gap * abs(cutoff))

    def _fixed(self, s: Subset) -> SubsetEvaluation:
        """A box of one point (e.g. the empty subset): nothing to optimise."""
        t0 = time.perf_counter()
        lo, _ = self.box(s)
        xs = np.repeat(lo[None, :], len(self.targets), axis=0)
        obj = self.objective_of(xs)
        status = "optimal" if self.certify else "heuristic"
        bound = obj if self.certify else -np.inf
        gap = 0.0 if self.certify else np.inf
        return SubsetEvaluation(s, obj, xs, time.perf_counter() - t0, self.mode, bound, gap, status)

    def _gradient(self, s: Subset) -> SubsetEvaluation:
        t0 = time.perf_counter()
        lo, up = self.box(s)
        problem = InverseProblem(self.network, self.targets, lo, up, bounds="ibp")
        xs, obj = problem.starting_design(seed=self.seed, budget=self.budget)
        return SubsetEvaluation(s, float(obj), xs, time.perf_counter() - t0, "gradient")

    def _grid(self, s: Subset) -> SubsetEvaluation:
        t0 = time.perf_counter()
        lo, up = self.box(s)
        free = [i for i in s if up[i] > lo[i]]
        points = (self.grid_steps + 1) ** len(free)
        if points > GRID_POINT_LIMIT:
            raise InputError(
                f"the grid heuristic would evaluate {points} points on {len(free)} free inputs "
                f"(limit {GRID_POINT_LIMIT}); lower grid_steps or use heuristic='gradient'"
            )
        axes = [np.linspace(lo[i], up[i], self.grid_steps + 1) for i in free]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(free))
        X = np.repeat(lo[None, :], len(grid), axis=0)
        X[:, free] = grid
        Y = self.network.forward(X)
        chunk = max(1, 4_000_000 // max(1, Y.size))
        best = np.empty(len(self.targets), dtype=np.int64)
        for a in range(0, len(self.targets), chunk):
            d = np.abs(Y[None, :, :] - self.targets[a : a + chunk, None, :]).sum(axis=2)
            best[a : a + chunk] = d.argmin(axis=1)
        xs = X[best].copy()
        for j, t in enumerate(self.targets):
            p = polish(self.network, xs[j], t, lo, up)
            if p.objective <= float(np.abs(self.network.forward(xs[j]) - t).sum()):
                xs[j] = np.clip(p.x, lo, up)
        return SubsetEvaluation(s, self.objective_of(xs), xs, time.perf_counter() - t0, "grid")

    def _milp(self, s: Subset, cutoff: float | None, start) -> SubsetEvaluation:
        t0 = time.perf_counter()
        lo, up = self.box(s)
        stop = threading.Event()
        level = None if cutoff is None else self._prune_level(cutoff)

        def watch(pt) -> None:
            if level is not None and np.isfinite(pt.bound) and pt.bound >= level:
                stop.set()

        res = invert(
            self.network,
            self.targets,
            lo,
            up,
            time_limit=self.time_limit,
            threads=self.threads,
            mip_gap=self.mip_gap,
            start="gradient" if start is None else start,
            seed=self.seed,
            on_progress=watch,
            stop=stop,
        )
        status = res.status
        if stop.is_set() and status != "optimal":
            status = "optimal" if gap_closed(res.gap, self.mip_gap) else "pruned"
        xs = None if res.x is None else np.atleast_2d(res.x)
        return SubsetEvaluation(
            s,
            float(res.objective),
            xs,
            time.perf_counter() - t0,
            "milp",
            float(res.bound),
            float(res.gap),
            status,
        )


def subset_objective(
    network,
    targets,
    lower,
    upper,
    subset: Iterable[int],
    certify: bool = False,
    time_limit: float = 30.0,
    cache: dict | None = None,
    **options,
) -> SubsetEvaluation:
    r"""The continuous inversion of every target restricted to one subset of inputs.

    .. math::

        f(S) = \min_{x^1, \dots, x^k \in B_S} \sum_{j=1}^k \|F(x^j) - t^j\|_1, \qquad
        B_S = \{x : \underline x_i \le x_i \le \overline x_i \ (i \in S),\ x_i = 0 \
        (i \notin S)\}.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
    targets
        One target or a ``(k, outputs)`` matrix of targets.
    lower, upper
        The full design box; inputs outside ``subset`` are fixed at 0.
    subset
        Input indices allowed to be non-zero.
    certify
        ``False``: a fast heuristic (``heuristic="gradient"`` by default: gradient search plus
        exact polishing; or ``"grid"``), no bound; ``True``: the MILP (:func:`nsmlib.invert`) on
        :math:`B_S`, with its dual bound and gap.
    time_limit
        Seconds of the MILP.
    cache
        A dict of earlier evaluations of the same problem (filled in place).
    options
        ``heuristic``, ``threads``, ``mip_gap``, ``budget``, ``grid_steps``, ``seed`` (see
        :class:`SubsetEvaluator`), ``cutoff`` and ``start`` (see
        :meth:`SubsetEvaluator.__call__`).

    Returns
    -------
    SubsetEvaluation
        Objective, designs ``(k, n)``, and with ``certify=True`` bound, gap and status.
    """
    call = {k: options.pop(k) for k in ("cutoff", "start") if k in options}
    ev = SubsetEvaluator(
        network,
        targets,
        lower,
        upper,
        certify=certify,
        time_limit=time_limit,
        cache=cache,
        **options,
    )
    return ev(subset, **call)
