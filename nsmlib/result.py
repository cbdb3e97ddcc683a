"""The result of a solve: the design, its re-simulated prediction, the certificate, the trace.

:class:`TracePoint` is one progress event and :func:`relative_gap` the gap every method reports;
both live here because every method, the plots and the apps read them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ABS_GAP = 1e-6

STATUSES = ("optimal", "time_limit", "interrupted", "infeasible", "error")
"""The values of :attr:`InversionResult.status`: ``interrupted`` is a solve stopped from
outside (Ctrl-C, a ``stop`` event, an app's Stop button) before it certified, with the best
design found so far; ``time_limit`` one that ran out of time."""


@dataclass
class TracePoint:
    """One progress event of a solve.

    Attributes
    ----------
    seconds
        Wall seconds since the start of the pipeline.
    incumbent
        Objective of the best design known at that moment (``inf`` before the first).
    bound
        Dual bound at that moment (``-inf`` before the first).
    source
        Where the incumbent came from: ``milp`` (HiGHS's own search), ``adjoint`` (a neural
        adjoint design handed to HiGHS), ``gradient``/``start`` (the starting design),
        ``polish``, ``enumeration`` or ``bab`` (:mod:`nsmlib.bab`).
    nodes
        Branch-and-bound nodes explored so far (0 where unknown).
    """

    seconds: float
    incumbent: float
    bound: float
    source: str = "milp"
    nodes: int = 0

    @property
    def gap(self) -> float:
        """Relative gap of this moment (:func:`relative_gap`)."""
        return relative_gap(self.incumbent, self.bound)

    def as_dict(self) -> dict:
        return {
            "seconds": float(self.seconds),
            "incumbent": _finite_or_none(self.incumbent),
            "bound": _finite_or_none(self.bound),
            "gap": _finite_or_none(self.gap),
            "nodes": int(self.nodes),
            "source": self.source,
        }


def _finite_or_none(v: float) -> float | None:
    return float(v) if v is not None and np.isfinite(v) else None


def relative_gap(incumbent: float, bound: float, abs_gap: float = ABS_GAP) -> float:
    r"""Relative gap :math:`(f - \underline f) / \max(|f|, 10^{-9})`, zero when within ``abs_gap``.

    Infinite when there is no incumbent.
    """
    if incumbent is None or not np.isfinite(incumbent):
        return float("inf")
    if bound is None or not np.isfinite(bound):
        return float("inf")
    diff = max(incumbent - bound, 0.0)
    if diff <= abs_gap:
        return 0.0
    return diff / max(abs(incumbent), 1e-9)


@dataclass(eq=False)
class InversionResult:
    r"""A design with its certificate.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance), ``time_limit``, ``interrupted`` (stopped from
        outside: Ctrl-C or a ``stop`` event; the best design so far, its bound and gap),
        ``infeasible`` or ``error`` (:data:`STATUSES`).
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
        The method that answered: ``milp``, ``bab``, ``bab+milp`` or ``enumeration`` (the
        exact ones), ``adjoint`` or ``tandem`` (heuristics).
    selected
        With a selection constraint: the inputs that are non-zero in the answer.
    nodes
        Branch-and-bound nodes explored (HiGHS's or :mod:`nsmlib.bab`'s).
    tree
        The recorded search tree of :mod:`nsmlib.bab` (``method="bab"`` only).
    forward_error
        How far the method's own output values at the returned design (the MILP's :math:`y`,
        the search's forward pass) are from :math:`F(x)` re-simulated: the largest absolute
        difference over all outputs (``None`` without a design); round-off on exact solves.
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
    forward_error: float | None = None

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
            "forward_error": num(self.forward_error),
            "trace": [p.as_dict() for p in self.trace],
        }
        if self.selected is not None:
            out["selected"] = list(self.selected)
        return out

    def summary(self) -> str:
        g = "-" if not np.isfinite(self.gap) else f"{100 * self.gap:.3g} %"
        note = " (stopped: the best design so far)" if self.status == "interrupted" else ""
        return (
            f"{self.status}{note}: objective {self.objective:.6g}, bound {self.bound:.6g}, "
            f"gap {g}, {self.seconds:.2f} s, {self.binaries} binaries"
        )


__all__ = ["ABS_GAP", "STATUSES", "InversionResult", "TracePoint", "relative_gap"]
