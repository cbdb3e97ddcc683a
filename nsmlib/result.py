"""The result of an inversion: the design, its re-simulated prediction, the certificate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nsmlib.solvers.highs import TracePoint, relative_gap


@dataclass(eq=False)
class InversionResult:
    r"""A design with its certificate.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance), ``time_limit``, ``interrupted``, ``infeasible`` or
        ``error``.
    x
        The best design found (``None`` only if no feasible design exists or none was found).
    prediction
        :math:`F(x)` re-simulated through the network in float64, never the MILP's variables.
    objective
        :math:`\|F(x) - t\|_1` of that re-simulated prediction.
    bound
        The solver's dual bound: no design in the feasible set does better.
    gap
        ``(objective - bound) / max(|objective|, 1e-9)``, 0 when within the absolute tolerance.
    seconds
        Wall time of the whole pipeline (bounds, start, build, solve).
    binaries
        Number of binary variables of the MILP.
    unstable
        Unstable ReLUs per hidden layer under the bounds used.
    trace
        ``(seconds, incumbent, bound, source)`` during the solve, seconds from the pipeline start.
    method
        The exact method that answered: ``milp`` or ``enumeration``.
    selected
        With a selection constraint: the inputs that are non-zero in the answer.
    nodes
        Branch-and-bound nodes explored (HiGHS's or :mod:`nsmlib.bab`'s).
    tree
        The recorded search tree of :mod:`nsmlib.bab` (``method="bab"`` only).
    """

    status: str
    x: np.ndarray | None
    prediction: np.ndarray | None
    objective: float
    bound: float
    gap: float
    seconds: float
    binaries: int
    unstable: list[int]
    trace: list[TracePoint] = field(default_factory=list)
    method: str = "milp"
    bounds_method: str = "auto"
    target: np.ndarray | None = None
    milp_objective: float | None = None
    timings: dict = field(default_factory=dict)
    message: str = ""
    selected: list[int] | None = None
    nodes: int = 0
    tree: object | None = None

    @property
    def certified(self) -> bool:
        return self.status == "optimal"

    def residual(self) -> np.ndarray | None:
        if self.prediction is None or self.target is None:
            return None
        return self.prediction - self.target

    def to_dict(self) -> dict:
        """A JSON-ready dictionary (the ``--json`` output of ``nsmlib invert``)."""

        def num(v):
            return float(v) if v is not None and np.isfinite(v) else None

        def arr(a):
            return None if a is None else np.asarray(a, dtype=float).tolist()

        out = {
            "status": self.status,
            "x": arr(self.x),
            "prediction": arr(self.prediction),
            "objective": num(self.objective),
            "bound": num(self.bound),
            "gap": num(self.gap),
            "seconds": float(self.seconds),
            "binaries": int(self.binaries),
            "unstable": [int(u) for u in self.unstable],
            "method": self.method,
            "nodes": int(self.nodes),
            "bounds_method": self.bounds_method,
            "timings": {k: float(v) for k, v in self.timings.items()},
            "message": self.message,
            "trace": [p.as_dict() for p in self.trace],
        }
        if self.selected is not None:
            out["selected"] = list(self.selected)
        return out

    def summary(self) -> str:
        g = "-" if not np.isfinite(self.gap) else f"{100 * self.gap:.3g} %"
        return (
            f"{self.status}: objective {self.objective:.6g}, bound {self.bound:.6g}, gap {g}, "
            f"{self.seconds:.2f} s, {self.binaries} binaries"
        )


__all__ = ["InversionResult", "TracePoint", "relative_gap"]
