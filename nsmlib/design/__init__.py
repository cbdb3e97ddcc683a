"""The design space: the box, selection, grids and linear constraints
(:mod:`nsmlib.design.space`), the targets (:mod:`nsmlib.design.targets`) and the one rule that
moves designs onto the grid (:mod:`nsmlib.design.snap`)."""

from nsmlib.design.snap import snap_designs
from nsmlib.design.space import DesignSpace, InfeasibleDesignError, as_design_space
from nsmlib.design.targets import check_targets

__all__ = [
    "DesignSpace",
    "InfeasibleDesignError",
    "as_design_space",
    "check_targets",
    "snap_designs",
]
