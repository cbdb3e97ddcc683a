"""The result of a solve: the design, its re-simulated prediction, the certificate, the trace.

:class:`TracePoint` is one progress event and :func:`relative_gap` the gap every method reports;
:class:`Certificate` is what every certified answer states (status, objective, bound, gap,
seconds, nodes) with the gap rule in one place (:meth:`Certificate.gap_of`); the answers of the
branch-and-bound searches, of the robustness check and :class:`InversionResult` extend it.  They
live here because every method, the plots and the apps read them.
"""

from __future__ import annotations

import threading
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


MINIMISE, MAXIMISE = 1, -1
"""The sense of a certificate: a minimum has its bound below the objective, a maximum (the worst
case of :mod:`nsmlib.robustness`) above."""

CERTIFICATE_FIELDS = ("status", "objective", "bound", "gap", "seconds", "nodes")
"""The fields every :class:`Certificate` has."""


@dataclass(eq=False)
class Certificate:
    r"""What a certified answer states.

    Attributes
    ----------
    status
        ``optimal`` (gap within tolerance), ``time_limit``, ``interrupted`` (stopped from
        outside), ``infeasible`` or ``error`` (:data:`STATUSES`).
    objective
        The objective of the best design found (re-simulated).
    bound
        No design does better: a lower bound of a minimum, an upper bound of a maximum.
    gap
        :meth:`gap_of` of ``objective`` and ``bound``.
    seconds
        Wall time.
    nodes
        Nodes (boxes, LPs, subsets' boxes) the search bounded.
    """

    status: str
    objective: float
    bound: float
    gap: float
    seconds: float
    nodes: int
    # no defaults here: a dataclass takes a restated field's default from its bases

    @property
    def certified(self) -> bool:
        return self.status == "optimal"

    @staticmethod
    def gap_of(
        objective: float, bound: float, abs_gap: float = ABS_GAP, sense: int = MINIMISE
    ) -> float:
        r"""The gap rule: :func:`relative_gap` of the objective over the bound for a minimum,
        of the bound over the objective for a maximum (:math:`(\beta - f) / \max(|\beta|,
        10^{-9})`, as the worst case has always reported it)."""
        if sense == MAXIMISE:
            return relative_gap(bound, objective, abs_gap)
        return relative_gap(objective, bound, abs_gap)

    def certificate_dict(self) -> dict:
        """The shared fields, JSON-ready (non-finite numbers as ``None``)."""
        return {
            "status": self.status,
            "objective": _finite_or_none(self.objective),
            "bound": _finite_or_none(self.bound),
            "gap": _finite_or_none(self.gap),
            "seconds": float(self.seconds),
            "nodes": int(self.nodes),
        }


_DECORATING = threading.Lock()


def certificate(cls=None, /, **options):
    """:func:`dataclasses.dataclass` for a subclass of :class:`Certificate` that keeps its own
    positional order.

    A dataclass puts a base's fields first; the answers are built positionally
    (``InversionResult("error", None, None, ...)``), so each subclass restates the shared fields
    where its order has them (every one of :data:`CERTIFICATE_FIELDS`, checked here) and
    inherits their meaning, :attr:`~Certificate.certified` and the gap rule.  ``options`` go to
    :func:`~dataclasses.dataclass`.
    """

    def wrap(klass):
        if not issubclass(klass, Certificate):
            raise TypeError(f"{klass.__name__} does not extend Certificate")
        own = klass.__dict__.get("__annotations__", {})
        missing = [name for name in CERTIFICATE_FIELDS if name not in own]
        if missing:
            raise TypeError(f"{klass.__name__} must restate the certificate fields {missing}")
        with _DECORATING:  # the base's fields are hidden while the subclass's are made
            saved = Certificate.__dict__["__dataclass_fields__"]
            delattr(Certificate, "__dataclass_fields__")
            try:
                return dataclass(klass, **options)
            finally:
                Certificate.__dataclass_fields__ = saved

    return wrap if cls is None else wrap(cls)


@certificate(eq=False)
class InversionResult(Certificate):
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


__all__ = [
    "ABS_GAP",
    "CERTIFICATE_FIELDS",
    "MAXIMISE",
    "MINIMISE",
    "STATUSES",
    "Certificate",
    "InversionResult",
    "TracePoint",
    "certificate",
    "relative_gap",
]
