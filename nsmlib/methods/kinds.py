"""Problem kinds: which problems a solve method of :data:`nsmlib.methods.METHODS` answers.

A problem says its kind in ``problem.kind``: ``"inverse"`` (:class:`nsmlib.InverseProblem`)
or ``"worst"`` (:class:`nsmlib.methods.worst.WorstCaseProblem`, the worst case of a design
under a perturbation box).  A method says the kinds it answers in its ``kinds`` attribute
(:func:`solves` sets it); a method without one answers inversions only.  The menus of one kind
(``nsmlib robustness --method``) are :func:`methods_for` of it and the registry.
"""

from __future__ import annotations

from collections.abc import Callable

INVERSE, WORST = "inverse", "worst"
KINDS = (INVERSE, WORST)
"""Every problem kind."""


def kind_of(problem) -> str:
    """The kind of ``problem`` (``"inverse"`` when it does not say)."""
    return getattr(problem, "kind", INVERSE)


def kinds_of(method: Callable) -> tuple[str, ...]:
    """The kinds that ``method`` answers (``("inverse",)`` when it does not say)."""
    return tuple(getattr(method, "kinds", (INVERSE,)))


def solves(*kinds: str) -> Callable[[Callable], Callable]:
    """A decorator: the method answers problems of ``kinds``."""
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown problem kind(s) {unknown}; kinds: {', '.join(KINDS)}")

    def mark(method: Callable) -> Callable:
        method.kinds = tuple(kinds)
        return method

    return mark


def methods_for(kind: str, methods: dict[str, Callable]) -> tuple[str, ...]:
    """The names of the methods of ``methods`` (a registry such as
    :data:`nsmlib.methods.METHODS`, as it is now) that answer problems of ``kind``, in
    alphabetical order."""
    return tuple(sorted(name for name, fn in methods.items() if kind in kinds_of(fn)))


__all__ = ["INVERSE", "KINDS", "WORST", "kind_of", "kinds_of", "methods_for", "solves"]
