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
    _candidates,
    _check_select,
    _progress,
    _result,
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
    select = _check_select(select)
    if population < 2 or generations < 0 or tournament < 1 or not 0 <= elite < population:
        raise InputError(
            "need population >= 2, generations >= 0, tournament >= 1 and 0 <= elite < population"
        )
    if not (0.0 <= mutation <= 1.0 and 0.0 <= crossover <= 1.0):
        raise InputError("mutation and crossover are probabilities in [0, 1]")
    ev = evaluator or SubsetEvaluator(network, targets, lower, upper, **options)
    cand = _candidates(candidates, ev.network.input_size)
    d = min(select, len(cand))
    space = count_subsets(len(cand), d)
    rng = np.random.default_rng(seed)
    first = ev.evaluations
    evaluated: dict[Subset, SubsetEvaluation] = {}
    trace: list[tuple[int, float, float]] = []
    best: list = [np.inf, None]

    def fitness(s: Subset) -> float:
        before = ev.evaluations
        e = ev(s)
        evaluated[s] = e
        if e.designs is not None and e.objective < best[0]:
            best[0], best[1] = e.objective, e
        if ev.evaluations > before:
            trace.append((ev.evaluations - first, time.perf_counter() - t0, best[0]))
        return e.objective

    def draw() -> Subset:
        return tuple(sorted(int(i) for i in rng.choice(cand, size=d, replace=False)))

    def mutate(s: Subset) -> Subset:
        out = [i for i in cand if i not in s]
        if not out:
            return s
        child = list(s)
        child[int(rng.integers(d))] = int(rng.choice(out))
        return tuple(sorted(child))

    def cross(a: Subset, b: Subset) -> Subset:
        common = sorted(set(a) & set(b))
        rest = sorted(set(a) ^ set(b))
        pick = rng.choice(rest, size=d - len(common), replace=False) if rest else []
        return tuple(sorted(common + [int(i) for i in pick]))

    size = min(population, space)
    pop: list[Subset] = []
    for _ in range(100 * size):
        if len(pop) == size:
            break
        s = draw()
        if s not in pop:
            pop.append(s)
    fit = [fitness(s) for s in pop]
    history = [best[0]]

    def snapshot() -> SelectionResult:
        return _result(
            "genetic",
            best[1],
            t0,
            ev.evaluations - first,
            evaluated=dict(evaluated),
            history=list(history),
            trace=list(trace),
            candidates=cand,
        )

    def pick() -> Subset:
        idx = rng.integers(len(pop), size=tournament)
        return pop[min(idx, key=lambda i: (fit[i], pop[i]))]

    for g in _progress(range(generations), generations, "genetic algorithm", progress):
        if len(evaluated) >= space:
            break
        ranked = sorted(range(len(pop)), key=lambda i: (fit[i], pop[i]))
        new = [pop[i] for i in ranked[:elite]]
        while len(new) < size:
            a, b = pick(), pick()
            child = cross(a, b) if rng.random() < crossover else a
            if rng.random() < mutation:
                child = mutate(child)
            for _ in range(10):
                if child not in new:
                    break
                child = mutate(child)
            new.append(child)
        pop = new
        fit = [fitness(s) for s in pop]
        history.append(best[0])
        if callback is not None:
            callback(g + 1, snapshot())
    return snapshot()
