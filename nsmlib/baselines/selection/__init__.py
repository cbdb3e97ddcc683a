r"""Baselines for material selection: brute force over subsets and a genetic algorithm.

Material selection (the paper's eq. 6) asks for designs :math:`x^1, \dots, x^k`, one per target
:math:`t^j`, that together use at most :math:`D` of the :math:`K` inputs (inks, materials):

.. math::

    \min_{S \subseteq \{1..K\},\ |S| \le D} \; f(S), \qquad
    f(S) = \min_{x^1, \dots, x^k \in B_S} \; \sum_{j=1}^k \|F(x^j) - t^j\|_1,

where :math:`B_S` is the design box :math:`\underline x \le x \le \overline x` restricted to
:math:`S` (:math:`x_i = 0` for :math:`i \notin S`).  :func:`nsmlib.invert` with ``select=D``
solves it as one MILP with shared binaries :math:`q`; the baselines here instead search over
subsets :math:`S` and run a **continuous inversion** for each candidate, as in the paper's
comparison (section 4.2.1):

* :func:`subset_objective` evaluates :math:`f(S)`: by a fast heuristic (the library's batched
  gradient search polished exactly on its linear piece, or a dense grid over :math:`B_S`
  polished the same way), or certified, by the MILP on :math:`B_S` (objective, dual bound, gap)
  (:mod:`nsmlib.baselines.selection.evaluator`);
* :func:`brute_force_selection` evaluates every :math:`D`-subset (for small :math:`\binom KD`);
  certified, the minimum over subsets of the dual bounds is a bound for the whole selection
  problem, and a subset's MILP stops as soon as its bound shows it cannot beat the best design
  known (pruning) (:mod:`nsmlib.baselines.selection.brute_force`);
* :func:`genetic_selection` evolves a population of :math:`D`-subsets: tournament selection, a
  crossover that keeps :math:`D` distinct inputs, a mutation that swaps one input, elitism
  (:mod:`nsmlib.baselines.selection.genetic`).

Both searches return a :class:`SelectionResult` (:mod:`nsmlib.baselines.selection.search`).
Every evaluation is cached per subset (:class:`SubsetEvaluator`), so a search never runs the
same continuous inversion twice; ``evaluations`` counts the inversions actually run.

Examples
--------
>>> from nsmlib import random_mlp
>>> from nsmlib.baselines import brute_force_selection, genetic_selection
>>> net = random_mlp([5, 8, 8, 4], seed=0)
>>> targets = net.forward([[0.2, 0, 0.7, 0, 0], [0.9, 0, 0.1, 0, 0]])
>>> bf = brute_force_selection(net, targets, 0.0, 1.0, 2, progress=False)
>>> bf.subset
(0, 2)
>>> ga = genetic_selection(net, targets, 0.0, 1.0, 2, progress=False)  # doctest: +SKIP
"""

from nsmlib.baselines.selection.brute_force import (
    SUBSET_LIMIT,
    brute_force_selection,
    count_subsets,
)
from nsmlib.baselines.selection.evaluator import (
    GRID_POINT_LIMIT,
    HEURISTICS,
    Subset,
    SubsetEvaluation,
    SubsetEvaluator,
    subset_objective,
)
from nsmlib.baselines.selection.genetic import genetic_selection
from nsmlib.baselines.selection.search import SelectionResult

__all__ = [
    "GRID_POINT_LIMIT",
    "HEURISTICS",
    "SUBSET_LIMIT",
    "SelectionResult",
    "Subset",
    "SubsetEvaluation",
    "SubsetEvaluator",
    "brute_force_selection",
    "count_subsets",
    "genetic_selection",
    "subset_objective",
]
