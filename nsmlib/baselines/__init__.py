"""Baselines that the exact MILP is compared with: the neural adjoint
(:mod:`nsmlib.baselines.adjoint`) and the tandem network (:mod:`nsmlib.baselines.tandem`) for
continuous inverse design, and material selection by brute force over subsets and by a genetic
algorithm (:mod:`nsmlib.baselines.selection`)."""

from nsmlib.baselines.adjoint import neural_adjoint
from nsmlib.baselines.selection import (
    HEURISTICS,
    SUBSET_LIMIT,
    SelectionResult,
    SubsetEvaluation,
    SubsetEvaluator,
    brute_force_selection,
    count_subsets,
    genetic_selection,
    subset_objective,
)
from nsmlib.baselines.tandem import TandemModel, train_tandem

__all__ = [
    "HEURISTICS",
    "SUBSET_LIMIT",
    "SelectionResult",
    "SubsetEvaluation",
    "SubsetEvaluator",
    "TandemModel",
    "brute_force_selection",
    "count_subsets",
    "genetic_selection",
    "neural_adjoint",
    "subset_objective",
    "train_tandem",
]
