"""The branch-and-bound side of :class:`nsmlib.problem.InverseProblem`.

``method="bab"`` runs nsmlib's input-splitting branch-and-bound (:mod:`nsmlib.bab`) from a
short polished gradient start; ``method="auto"`` makes it a portfolio: the search for
:data:`BAB_SHARE` of the time limit, then, if it has not certified, HiGHS on the MILP from its
design, keeping the better of the two dual bounds (both hold for every design).
"""

from __future__ import annotations

import time

import numpy as np

from nsmlib.bounds import compute_bounds
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint, relative_gap

BAB_MAX_INPUTS = 8
"""``method="auto"`` picks the branch-and-bound when at most this many inputs are free."""
BAB_SHARE = 0.5
"""Under ``method="auto"``, the branch-and-bound gets this share of the time limit; if it has
not certified by then, the MILP continues from its design and the better bound certifies."""
BAB_START_BUDGET = 1.0
"""Seconds of gradient search for the branch-and-bound's starting design."""


class BabPathMixin:
    """Methods of :class:`~nsmlib.problem.InverseProblem` that run the branch-and-bound."""

    def _milp_after_bab(
        self, first, t0, time_limit, threads, mip_gap, abs_gap, seed, path, solver, stop, log,
        trace, emit, timings,
    ) -> InversionResult:  # fmt: skip
        """The ``auto`` portfolio's second half: the MILP from the branch-and-bound's design,
        for the time left; both dual bounds are valid everywhere, so the better one certifies.
        """
        floor, best = first.bound, first.objective

        def merged(pt: TracePoint) -> None:
            emit(
                TracePoint(
                    pt.seconds, min(pt.incumbent, best), max(pt.bound, floor), pt.source, pt.nodes
                )
            )

        deadline = t0 + float(time_limit)
        xs = np.atleast_2d(first.x)
        res = self._solve_milp(
            t0, deadline, timings, trace, merged, time_limit, threads, mip_gap, abs_gap,
            xs, True, seed, path, solver, stop, log, None,
        )  # fmt: skip
        bound = max(res.bound, floor)
        gap = relative_gap(res.objective, bound, abs_gap)
        status = res.status
        if gap <= max(mip_gap, 1e-9) * 1.0001 and res.x is not None:
            status = "optimal"
        how = "the MILP certified it" if status == "optimal" else "neither certified it"
        message = (
            f"branch-and-bound for {first.seconds:.1f} s ({first.nodes} nodes, gap "
            f"{100 * first.gap:.3g} %), then the MILP from its design; {how} ({res.message})"
        )
        res.status, res.bound, res.gap, res.method = status, bound, gap, "bab+milp"
        res.message, res.tree = message, first.tree
        res.timings["bab"] = first.timings.get("bab", first.seconds)
        return res

    def _root_unstable(self) -> list[int]:
        """Unstable ReLUs per layer under CROWN bounds on the whole box (the root node)."""
        try:
            lo, up = self.space.bound_box()
            return compute_bounds(self.network, lo, up, "crown").unstable_per_layer()
        except Exception:
            return []

    def _prefers_bab(self, hybrid) -> bool:
        """The ``auto`` rule: nsmlib's branch-and-bound for few free inputs (see
        :data:`BAB_MAX_INPUTS`), the MILP otherwise, with a Pyomo model or for the hybrid."""
        free = self.space.n - len(self.space.fixed)
        return not hybrid and self._model is None and free <= BAB_MAX_INPUTS

    def _solve_bab(
        self, t0, time_limit, mip_gap, abs_gap, start, seed, threads, stop, emit, trace, hybrid
    ) -> InversionResult:
        """nsmlib's input-splitting branch-and-bound (:mod:`nsmlib.bab`), fed by the neural
        adjoint's designs when ``hybrid``."""
        stream = self._adjoint_stream(hybrid, seed)
        try:
            return self._run_bab(
                t0, time_limit, mip_gap, abs_gap, start, seed, threads, stop, emit, trace, stream
            )
        finally:
            if stream is not None:
                stream.close()

    def _run_bab(
        self, t0, time_limit, mip_gap, abs_gap, start, seed, threads, stop, emit, trace, stream
    ) -> InversionResult:
        from nsmlib.bab import Tree, branch_and_bound

        xs0 = None
        if isinstance(start, str) and start == "gradient":
            # short: the search finds its own incumbents; the start matters for reachable
            # targets, where a polished gradient design is exact and certifies at once
            budget = max(0.05, min(BAB_START_BUDGET, 0.1 * time_limit))
            xs0, obj0 = self.starting_design(seed=seed, budget=budget)
            if xs0 is not None:
                emit(TracePoint(time.perf_counter() - t0, obj0, -np.inf, "gradient"))
        elif start is not None:
            xs0, obj0 = self._given_start(start)
            if xs0 is not None:
                emit(TracePoint(time.perf_counter() - t0, obj0, -np.inf, "start"))
        offset = time.perf_counter() - t0

        def relay(pt: TracePoint) -> None:
            emit(TracePoint(pt.seconds + offset, pt.incumbent, pt.bound, pt.source, pt.nodes))

        self.live_tree = Tree()  # filled as the search runs (the branching explorer draws it)
        tb = time.perf_counter()
        res = branch_and_bound(
            self.network,
            self.targets,
            self.space,
            time_limit=max(0.05, float(time_limit) - offset),
            mip_gap=mip_gap,
            abs_gap=abs_gap,
            start=xs0,
            on_progress=relay,
            stop=stop,
            seed=seed,
            threads=threads or 1,
            tree=self.live_tree,
            inject=None if stream is None else (lambda: (stream.poll() or (None,))[0]),
        )
        seconds = time.perf_counter() - t0
        if res.status == "infeasible" and res.x is None:
            status = "infeasible"
        else:
            status = res.status
        return self._result(
            status,
            res.x,
            res.bound if res.x is not None else np.inf,
            seconds,
            trace,
            "bab",
            f"{res.message}; {res.nodes} nodes",
            abs_gap=abs_gap,
            binaries=0,
            unstable=self._root_unstable(),
            bounds_method="crown",
            timings={"bab": time.perf_counter() - tb},
            nodes=res.nodes,
            tree=res.tree,
        )
