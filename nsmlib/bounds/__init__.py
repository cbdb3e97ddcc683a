"""Bound methods, in a registry: :data:`BOUND_METHODS` (a :class:`nsmlib.registry.Registry`)
maps a name to a function ``(network, lower, upper, **options) -> NetworkBounds``, with a menu
label and a one-line description that the command line, the apps and the README show.

``auto`` (the default)
    CROWN, then LP tightening from there under a time budget (default 5 s): on the paper's
    photonic nets it removes dozens of unstable neurons in under a second; on deep
    unregularised nets it would cost minutes for almost nothing, so the budget stops it and the
    rest keep CROWN's bounds (on the metasurface net's small robustness boxes, 81 unstable
    neurons instead of interval bounds' 5,586).
``ibp``
    interval bound propagation (:mod:`nsmlib.bounds.interval`), microseconds.
``crown``
    backward linear relaxation (CROWN) intersected with interval bounds, in numpy float64
    (:mod:`nsmlib.bounds.crown`, no torch), milliseconds, much tighter than ``ibp`` on deep
    nets.
``lp``
    LP tightening of every unstable neuron (:mod:`nsmlib.bounds.lp`).
``milp``
    the paper's Algorithm 1 (:mod:`nsmlib.bounds.milp`): interval, then LP, then one MILP per
    neuron still unstable, with the design constraints, keeping the dual bound.

A method added in Python (``BOUND_METHODS.add(name, fn, label, description)``, or
``@BOUND_METHODS.register(...)``) is a choice of ``nsmlib invert --bounds``, ``nsmlib bounds
--method`` and App 1's bound picker with no other edit.

The costly methods (``lp``, ``milp``) are cached on disk (:mod:`nsmlib.bounds.cache`), keyed by
the network's weights, the box, the design constraints and the options: tightening is a one-time
cost per setup.
"""

from __future__ import annotations

from nsmlib.bounds.base import NetworkBounds, check_box
from nsmlib.bounds.interval import interval_bounds
from nsmlib.bounds.lp import lp_bounds
from nsmlib.bounds.milp import milp_bounds
from nsmlib.errors import InputError
from nsmlib.registry import Registry

AUTO_BUDGET = 5.0


def crown_bounds(network, lower, upper, **kw) -> NetworkBounds:
    """CROWN bounds (:func:`nsmlib.bounds.crown.crown_bounds`, numpy float64); its module is
    imported on first use."""
    from nsmlib.bounds import crown

    return crown.crown_bounds(network, lower, upper, **kw)


def auto_bounds(network, lower, upper, time_budget: float | None = None, **kw) -> NetworkBounds:
    """CROWN, then LP tightening from it; ``time_budget`` (default :data:`AUTO_BUDGET`)
    covers both: CROWN's layers past it get interval bounds, and the LPs get what is left."""
    import time

    t0 = time.perf_counter()
    budget = time_budget or AUTO_BUDGET
    start = crown_bounds(network, lower, upper, time_budget=budget)
    kw.pop("start", None)
    left = budget - (time.perf_counter() - t0)
    stop = kw.get("stop")
    if left <= 0.0 or (stop is not None and stop.is_set()):  # no LP fits: CROWN's bounds
        start.method, start.info = "auto", {"lps": 0, "stabilised": 0, "complete": False}
        start.info["crown_seconds"] = round(start.seconds, 3)
        start.seconds = time.perf_counter() - t0
        return start
    b = lp_bounds(network, lower, upper, time_budget=left, start=start, **kw)
    b.method = "auto"
    b.seconds = time.perf_counter() - t0
    b.info["crown_seconds"] = round(start.seconds, 3)
    if not start.info.get("complete", True):
        b.info["complete"] = False
    return b


BOUND_METHODS = Registry("bound method")
"""The bound methods: name -> ``(network, lower, upper, **options) -> NetworkBounds``, each
with a menu label and a one-line description."""
BOUND_METHODS.add(
    "auto",
    auto_bounds,
    "auto",
    f"CROWN, then LP tightening for at most {AUTO_BUDGET:g} s (the default)",
)
BOUND_METHODS.add(
    "ibp", interval_bounds, "interval", "interval bound propagation: instant, loose on deep nets"
)
BOUND_METHODS.add(
    "crown",
    crown_bounds,
    "CROWN",
    "backward linear relaxation (CROWN), intersected with interval bounds: milliseconds, "
    "tighter than interval",
)
BOUND_METHODS.add(
    "lp", lp_bounds, "LP", "one LP per unstable neuron, layer by layer: tighter, seconds"
)
BOUND_METHODS.add(
    "milp",
    milp_bounds,
    "MILP (Alg. 1)",
    "the paper's Algorithm 1: interval, LP, then one MILP per neuron still unstable, with the "
    "design constraints, keeping the dual bound",
)
CACHED = ("lp", "milp")


def compute_bounds(
    network, lower=0.0, upper=1.0, method: str = "auto", cache: bool = True, **options
) -> NetworkBounds:
    """Pre-activation bounds of ``network`` on the box ``[lower, upper]`` by ``method``.

    Parameters
    ----------
    cache
        Reuse (and store) results of the costly methods from the on-disk cache (not when
        ``start`` bounds are given: the result then depends on them).
    options
        Passed to the method (``time_budget``, ``space``, ``t_max``, ``client``, ``progress``;
        ``start`` for ``"milp"``: box bounds to tighten from, see :func:`milp_bounds`).
    """
    fn = BOUND_METHODS.get(method)
    if fn is None:
        raise InputError(
            f"unknown bound method {method!r}; choose one of {', '.join(BOUND_METHODS)}"
        )
    if cache and method in CACHED and options.get("start") is None:
        from nsmlib.bounds.cache import cached

        return cached(fn, network, lower, upper, method, options)
    return fn(network, lower, upper, **options)


__all__ = [
    "BOUND_METHODS",
    "NetworkBounds",
    "check_box",
    "compute_bounds",
    "crown_bounds",
    "interval_bounds",
    "lp_bounds",
    "milp_bounds",
]
