r"""Material selection by a genetic algorithm over :math:`D`-subsets.

:func:`genetic_selection` evolves a population of :math:`D`-subsets of the candidate inputs whose
fitness is :math:`f(S)` (:class:`~nsmlib.baselines.selection.evaluator.SubsetEvaluator`, lower is
fitter): tournament selection, a crossover that keeps :math:`D` distinct inputs, a mutation that
swaps one input, elitism.  Evaluations are cached per subset, so revisiting a subset is free.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from nsmlib.baselines.selection.brute_force import count_subsets
from nsmlib.baselines.selection.evaluator import Subset, SubsetEvaluation, SubsetEvaluator
from nsmlib.baselines.selection.search import (
    SelectionResult,
    check_candidates,
    check_select,
    progress_bar,
    selection_result,
)
from nsmlib.errors import InputError


def genetic_selection(
    network,
    targets,
    lower,
    upper,
    select: int,
    population: int = 20,
    generations: int = 25,
    mutation: float = 0.3,
    crossover: float = 0.9,
    tournament: int = 3,
    elite: int = 2,
    seed: int = 0,
    candidates: Iterable[int] | None = None,
    progress: bool = True,
    evaluator: SubsetEvaluator | None = None,
    callback: Callable[[int, SelectionResult], None] | None = None,
    **options,
) -> SelectionResult:
    r"""A genetic algorithm over :math:`D`-subsets whose fitness is :math:`f(S)`.

    Each individual is a set :math:`S` of :math:`D` distinct candidate inputs; lower
    :math:`f(S)` is fitter.  Every generation keeps the ``elite`` best individuals and breeds
    the rest: two parents by tournament (the best of ``tournament`` drawn at random), a child
    by crossover with probability ``crossover`` (the parents' common inputs, filled up with
    inputs drawn from the others of either parent, so always :math:`D` distinct inputs;
    otherwise a copy of the first parent), then with probability ``mutation`` one input swapped
    for a candidate not in the child.  Children already in the new generation are mutated again
    (a few tries) to keep the population diverse.  It stops after ``generations`` generations,
    or once every subset has been evaluated.

    Parameters
    ----------
    network, targets, lower, upper
        The problem, as for :func:`subset_objective`.
    select
        :math:`D`, the size of every individual.
    population, generations, mutation, crossover, tournament, elite
        The algorithm's settings.
    seed
        Seed of its :class:`numpy.random.Generator` (the run is deterministic for a seed when
        the fitness is: ``heuristic="grid"`` or ``certify=True``; the gradient heuristic stops
        on a wall-clock budget).
    candidates
        Inputs to choose from (default all).
    progress
        Show a tqdm progress bar over generations.
    evaluator
        A :class:`SubsetEvaluator` to use instead of a new one.
    callback
        Called after each generation with its number and the result so far.
    options
        :class:`SubsetEvaluator` options (``certify``, ``heuristic``, ``budget``, ...), except
        ``seed``, which seeds the algorithm (pass an ``evaluator`` for another gradient seed).

    Returns
    -------
    SelectionResult
        Best subset, objective, designs, ``history`` (best objective per generation), seconds,
        evaluations, ``trace``.
    """
    t0 = time.perf_counter()
    select = check_select(select)
    _check_settings(population, generations, mutation, crossover, tournament, elite)
    ev = evaluator or SubsetEvaluator(network, targets, lower, upper, **options)
    cand = check_candidates(candidates, ev.network.input_size)
    d = min(select, len(cand))
    space = count_subsets(len(cand), d)
    run = _Evolution(t0, ev, cand, d, np.random.default_rng(seed))
    size = min(population, space)
    pop = run.initial(size)
    fit = [run.fitness(s) for s in pop]
    run.history.append(run.best[0])
    for g in progress_bar(range(generations), generations, "genetic algorithm", progress):
        if len(run.evaluated) >= space:
            break
        pop = run.breed(pop, fit, size, elite, tournament, crossover, mutation)
        fit = [run.fitness(s) for s in pop]
        run.history.append(run.best[0])
        if callback is not None:
            callback(g + 1, run.snapshot())
    return run.snapshot()


def _check_settings(
    population: int,
    generations: int,
    mutation: float,
    crossover: float,
    tournament: int,
    elite: int,
) -> None:
    """:class:`InputError` for settings :func:`genetic_selection` cannot run with."""
    if population < 2 or generations < 0 or tournament < 1 or not 0 <= elite < population:
        raise InputError(
            "need population >= 2, generations >= 0, tournament >= 1 and 0 <= elite < population"
        )
    if not (0.0 <= mutation <= 1.0 and 0.0 <= crossover <= 1.0):
        raise InputError("mutation and crossover are probabilities in [0, 1]")


class _Evolution:
    """One run of :func:`genetic_selection`: its generator, the fitness of subsets (every
    evaluation kept in ``evaluated``, the best in ``best``, new ones in ``trace``), the best
    objective per generation (``history``), and the genetic operators on ``d``-subsets of
    ``cand``."""

    def __init__(
        self,
        t0: float,
        ev: SubsetEvaluator,
        cand: list[int],
        d: int,
        rng: np.random.Generator,
    ) -> None:
        self.t0 = t0
        self.ev = ev
        self.cand = cand
        self.d = d
        self.rng = rng
        self.first = ev.evaluations
        self.evaluated: dict[Subset, SubsetEvaluation] = {}
        self.trace: list[tuple[int, float, float]] = []
        self.best: list = [np.inf, None]
        self.history: list[float] = []

    def fitness(self, s: Subset) -> float:
        """:math:`f(S)`, recorded."""
        ev, best = self.ev, self.best
        before = ev.evaluations
        e = ev(s)
        self.evaluated[s] = e
        if e.designs is not None and e.objective < best[0]:
            best[0], best[1] = e.objective, e
        if ev.evaluations > before:
            self.trace.append((ev.evaluations - self.first, time.perf_counter() - self.t0, best[0]))
        return e.objective

    def draw(self) -> Subset:
        """A subset drawn uniformly."""
        return tuple(sorted(int(i) for i in self.rng.choice(self.cand, size=self.d, replace=False)))

    def mutate(self, s: Subset) -> Subset:
        """``s`` with one input swapped for a candidate not in it (``s`` when there is none)."""
        out = [i for i in self.cand if i not in s]
        if not out:
            return s
        child = list(s)
        child[int(self.rng.integers(self.d))] = int(self.rng.choice(out))
        return tuple(sorted(child))

    def cross(self, a: Subset, b: Subset) -> Subset:
        """The parents' common inputs, filled up with inputs drawn from the others."""
        common = sorted(set(a) & set(b))
        rest = sorted(set(a) ^ set(b))
        pick = self.rng.choice(rest, size=self.d - len(common), replace=False) if rest else []
        return tuple(sorted(common + [int(i) for i in pick]))

    def initial(self, size: int) -> list[Subset]:
        """Up to ``size`` distinct subsets drawn at random (at most ``100 size`` draws)."""
        pop: list[Subset] = []
        for _ in range(100 * size):
            if len(pop) == size:
                break
            s = self.draw()
            if s not in pop:
                pop.append(s)
        return pop

    def pick(self, pop: list[Subset], fit: list[float], tournament: int) -> Subset:
        """The fittest of ``tournament`` individuals drawn at random."""
        idx = self.rng.integers(len(pop), size=tournament)
        return pop[min(idx, key=lambda i: (fit[i], pop[i]))]

    def breed(
        self,
        pop: list[Subset],
        fit: list[float],
        size: int,
        elite: int,
        tournament: int,
        crossover: float,
        mutation: float,
    ) -> list[Subset]:
        """The next generation: the ``elite`` fittest, then children of tournament winners
        (crossed with probability ``crossover``, mutated with probability ``mutation``, and
        mutated again, a few tries, while already in the generation)."""
        rng = self.rng
        ranked = sorted(range(len(pop)), key=lambda i: (fit[i], pop[i]))
        new = [pop[i] for i in ranked[:elite]]
        while len(new) < size:
            a, b = self.pick(pop, fit, tournament), self.pick(pop, fit, tournament)
            child = self.cross(a, b) if rng.random() < crossover else a
            if rng.random() < mutation:
                child = self.mutate(child)
            for _ in range(10):
                if child not in new:
                    break
                child = self.mutate(child)
            new.append(child)
        return new

    def snapshot(self) -> SelectionResult:
        """The result so far."""
        return selection_result(
            "genetic",
            self.best[1],
            self.t0,
            self.ev.evaluations - self.first,
            evaluated=dict(self.evaluated),
            history=list(self.history),
            trace=list(self.trace),
            candidates=self.cand,
        )
