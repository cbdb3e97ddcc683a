"""Solve a sparse mixed-integer program with HiGHS through highspy, recording a trace.

The solve honours a wall-clock time limit, a thread count and a relative gap; it accepts a
starting solution; it reports every improving incumbent and the dual bound as it rises
(a list of :class:`TracePoint`), can be stopped from outside with a ``threading.Event``, and
always returns the best solution found with its bound and gap.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nsmlib.errors import SolverError
from nsmlib.result import ABS_GAP, TracePoint


@dataclass
class SolveOutput:
    status: str
    values: np.ndarray | None
    objective: float
    bound: float
    seconds: float
    nodes: int = 0
    trace: list[TracePoint] = field(default_factory=list)
    message: str = ""


_BANNER_LOCK = threading.Lock()
_BANNER_DONE = False


def new_highs():
    """A ``highspy.Highs`` with logging off; the banner HiGHS prints on its first construction
    in a process is kept off stdout (which carries ``--json`` output)."""
    import highspy

    global _BANNER_DONE
    with _BANNER_LOCK:
        if not _BANNER_DONE:
            import os
            import sys

            sys.stdout.flush()
            saved = os.dup(1)
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(devnull, 1)
                h = highspy.Highs()
            finally:
                os.dup2(saved, 1)
                os.close(saved)
                os.close(devnull)
            _BANNER_DONE = True
        else:
            h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


_THREADS = threading.local()


def _set_threads(h, threads: int | None) -> None:
    """HiGHS keeps a thread pool per calling thread, sized on its first run there; a solve that
    asks for another size in the same thread resets that pool first (HiGHS refuses to run
    otherwise).  Without ``threads`` HiGHS uses whatever pool the thread has."""
    if not threads:
        return
    h.setOptionValue("threads", int(threads))
    if getattr(_THREADS, "current", None) != int(threads):
        h.resetThreadScheduler(True)
        _THREADS.current = int(threads)


def csr_arrays(A) -> tuple[tuple[int, int], np.ndarray, np.ndarray, np.ndarray]:
    """``(shape, indptr, indices, data)`` of ``A`` in compressed rows, as
    ``scipy.sparse.csr_matrix(A)`` has them: a scipy sparse matrix is converted by scipy, a
    dense array (the small LPs of polishing) by numpy, without importing scipy."""
    if hasattr(A, "tocsr"):
        import scipy.sparse as sp

        A = sp.csr_matrix(A)
        return A.shape, A.indptr, A.indices, A.data
    dense = np.asarray(A)
    if dense.ndim == 1:
        dense = dense[None, :]
    if dense.ndim != 2:
        raise ValueError(f"a constraint matrix must be 2-D, got shape {dense.shape}")
    rows, cols = np.nonzero(dense)
    indptr = np.zeros(dense.shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=dense.shape[0]), out=indptr[1:])
    return dense.shape, indptr, cols, dense[rows, cols]


WITH_START = {"mip_heuristic_run_rins": False, "mip_heuristic_run_rens": False}
"""HiGHS options set when a starting solution is given (``options`` still override them).
From a start that is already good (nsmlib's gradient start is polished on its linear piece),
HiGHS's RINS and RENS sub-MIPs at the root spend most of the solve and rarely improve it.
Measured with one thread and the gradient start on the benchmark's seeded targets (HiGHS 1.16):
the authors' ``photonic_net`` (10 -> [200]*3 -> 201), three unreachable targets, 2.4-2.6 s
instead of 8.4-18.5 s (RENS alone off: 4.0-7.2 s); ``scaling-width-100``'s three gray targets
0.7-2.6 s instead of 1.6-6.5 s; ``spectral-44ink``'s five certified gray and unreachable targets
a geometric mean of 7.8 s instead of 9.5 s, although one of them went from 10.9 to 15.5 s."""

SPARSIFY_SECONDS_PER_NONZERO = 2e-5
"""HiGHS's presolve rule *Sparsify* (bit 14 of ``presolve_rule_off``) is switched off when the
time limit is shorter than this many seconds per nonzero of the constraint matrix: it does not
check the time limit, and on the MILP of the convolutional ``metasurface-8cyl`` (89,000
nonzeros, long equality rows) it alone took 1.4 s of a 1.9 s presolve, under a 0.3 s limit, to
remove 0.1 % of the nonzeros.  Longer solves keep it."""
SPARSIFY_RULE = 1 << 14

_STATUS = {
    "kOptimal": "optimal",
    "kTimeLimit": "time_limit",
    "kInterrupt": "interrupted",
    "kHighsInterrupt": "interrupted",
    "kInfeasible": "infeasible",
    "kUnboundedOrInfeasible": "infeasible",
    "kUnbounded": "unbounded",
    "kIterationLimit": "time_limit",
    "kSolutionLimit": "time_limit",
    "kObjectiveBound": "time_limit",
    "kObjectiveTarget": "time_limit",
}


def _configured_highs(
    time_limit: float,
    threads: int | None,
    mip_gap: float,
    abs_gap: float,
    log: bool,
    chosen: dict,
    options: dict | None,
):
    """A fresh ``highspy.Highs`` with the solve's limits, gaps and options set (``options``
    override ``chosen``, the options nsmlib picks itself)."""
    h = new_highs()
    h.setOptionValue("output_flag", bool(log))
    h.setOptionValue("time_limit", float(max(time_limit, 0.01)))
    h.setOptionValue("mip_rel_gap", float(mip_gap))
    h.setOptionValue("mip_abs_gap", float(abs_gap))
    h.setOptionValue("mip_feasibility_tolerance", 1e-7)
    _set_threads(h, threads)
    for key, value in {**chosen, **(options or {})}.items():
        h.setOptionValue(key, value)
    return h


def _pass_model(
    h,
    c,
    csr: tuple,
    row_lower,
    row_upper,
    col_lower,
    col_upper,
    integrality: np.ndarray,
    offset: float,
) -> None:
    """Hand the model to HiGHS row-wise, as a minimisation; :class:`SolverError` when HiGHS
    rejects it."""
    import highspy

    shape, indptr, indices, data = csr
    status = h.passModel(
        int(len(c)),
        int(shape[0]),
        int(len(data)),
        2,  # rowwise
        1,  # minimise
        float(offset),
        np.asarray(c, dtype=np.float64),
        np.asarray(col_lower, dtype=np.float64),
        np.asarray(col_upper, dtype=np.float64),
        np.asarray(row_lower, dtype=np.float64),
        np.asarray(row_upper, dtype=np.float64),
        indptr.astype(np.int32),
        indices.astype(np.int32),
        data.astype(np.float64),
        integrality,
    )
    if status == highspy.HighsStatus.kError:
        raise SolverError("HiGHS rejected the model")


class _Tracker:
    """The incumbent and the dual bound as a solve sees them, the trace of their changes, and
    the HiGHS callbacks that update them.

    Every callback is wrapped by :meth:`guarded`, so no exception reaches HiGHS; a
    ``KeyboardInterrupt`` is kept in :attr:`raised` and raised again after ``run()``.
    """

    def __init__(
        self,
        on_progress: Callable[[TracePoint], None] | None,
        stop: threading.Event | None,
        inject: Callable[[], tuple[np.ndarray, float, str] | None] | None,
    ) -> None:
        import highspy

        self._ok = highspy.HighsStatus.kOk
        self.trace: list[TracePoint] = []
        self.t0 = time.perf_counter()
        self.state = {"inc": float("inf"), "bound": -float("inf")}
        self.raised: list[BaseException] = []
        self.on_progress = on_progress
        self.stop = stop
        self.inject = inject

    def record(self, inc: float, bound: float, source: str, nodes: int = 0) -> None:
        pt = TracePoint(time.perf_counter() - self.t0, inc, bound, source, int(nodes))
        self.trace.append(pt)
        if self.on_progress is not None:
            try:
                self.on_progress(pt)
            except Exception:  # a broken listener must not kill the solve
                pass

    def guarded(self, fn: Callable) -> Callable:
        """A callback that never lets an exception into HiGHS (which would end the solve as
        ``Solve error``): a ``KeyboardInterrupt`` (a second Ctrl-C) interrupts HiGHS and is
        raised again once ``run()`` has returned."""
        raised = self.raised

        def call(e) -> None:
            if raised:
                e.interrupt()
                return
            try:
                fn(e)
            except KeyboardInterrupt as exc:
                raised.append(exc)
                e.interrupt()

        return call

    def on_improving(self, e) -> None:
        state = self.state
        inc = float(e.data_out.objective_function_value)
        bnd = float(e.data_out.mip_dual_bound)
        if inc < state["inc"] - 1e-12:
            state["inc"] = inc
            state["bound"] = max(state["bound"], bnd)
            self.record(inc, state["bound"], "milp", e.data_out.mip_node_count)

    def on_interrupt(self, e) -> None:
        state = self.state
        bnd = float(e.data_out.mip_dual_bound)
        if np.isfinite(bnd) and bnd > state["bound"] + 1e-9 * max(1.0, abs(bnd)):
            state["bound"] = bnd
            self.record(state["inc"], bnd, "milp", e.data_out.mip_node_count)
        if self.stop is not None and self.stop.is_set():
            e.interrupt()

    def on_simplex(self, e) -> None:
        if self.stop.is_set():
            e.interrupt()

    def on_user_solution(self, e) -> None:
        state = self.state
        try:
            cand = self.inject()
        except Exception:  # a broken source must not kill the solve
            return
        if cand is None:
            return
        vec, obj, source = cand
        if not obj < state["inc"] - 1e-12:
            return
        if e.data_in.setSolution(np.asarray(vec, dtype=np.float64)) == self._ok:
            state["inc"] = float(obj)
            bnd = float(e.data_out.mip_dual_bound)
            if np.isfinite(bnd):
                state["bound"] = max(state["bound"], bnd)
            self.record(float(obj), state["bound"], source, e.data_out.mip_node_count)

    def subscribe(self, h, is_mip: bool) -> None:
        """Subscribe the callbacks this solve needs: the MIP ones for a MIP (the user-solution
        one only with ``inject``), the simplex one only with ``stop``."""
        if is_mip:
            h.cbMipImprovingSolution.subscribe(self.guarded(self.on_improving))
            h.cbMipInterrupt.subscribe(self.guarded(self.on_interrupt))
            if self.inject is not None:
                h.cbMipUserSolution.subscribe(self.guarded(self.on_user_solution))
        if self.stop is not None:
            h.cbSimplexInterrupt.subscribe(self.guarded(self.on_simplex))


def _collect(h, is_mip: bool, tracker: _Tracker) -> SolveOutput:
    """The :class:`SolveOutput` of a HiGHS run that has returned: status, best point, its
    objective, the bound and the trace (closed by a last point when the end changed them)."""
    seconds = time.perf_counter() - tracker.t0
    state, trace = tracker.state, tracker.trace
    model_status = h.modelStatusToString(h.getModelStatus())
    key = str(h.getModelStatus()).split(".")[-1]
    st = _STATUS.get(key, "error")
    info = h.getInfo()
    values = None
    objective = float("inf")
    if info.primal_solution_status == 2:  # kSolutionStatusFeasible
        values = np.asarray(h.getSolution().col_value, dtype=np.float64)
        objective = float(info.objective_function_value)
    if is_mip:
        bound = float(info.mip_dual_bound)
        nodes = int(info.mip_node_count)
    else:
        bound = objective if st == "optimal" else -float("inf")
        nodes = 0
    if st == "optimal" and values is None:
        st = "error"
    if values is not None:
        state["bound"] = max(state["bound"], bound) if np.isfinite(bound) else state["bound"]
        if objective < state["inc"] - 1e-12 or not trace or trace[-1].bound != state["bound"]:
            tracker.record(min(objective, state["inc"]), state["bound"], "milp")
    h.clearCallbacks() if hasattr(h, "clearCallbacks") else None
    return SolveOutput(
        status=st,
        values=values,
        objective=objective,
        bound=bound,
        seconds=seconds,
        nodes=nodes,
        trace=trace,
        message=model_status,
    )


def solve_highs(
    c: np.ndarray,
    A,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    col_lower: np.ndarray,
    col_upper: np.ndarray,
    integrality: np.ndarray,
    offset: float = 0.0,
    time_limit: float = 60.0,
    threads: int | None = None,
    mip_gap: float = 1e-4,
    abs_gap: float = ABS_GAP,
    start: np.ndarray | None = None,
    start_source: str = "start",
    on_progress: Callable[[TracePoint], None] | None = None,
    stop: threading.Event | None = None,
    inject: Callable[[], tuple[np.ndarray, float, str] | None] | None = None,
    log: bool = False,
    options: dict | None = None,
) -> SolveOutput:
    """Minimise ``c.x + offset`` over the mixed-integer set with HiGHS.

    Parameters
    ----------
    A
        Constraint matrix: a scipy sparse matrix or a dense array (:func:`csr_arrays`).
    time_limit
        Wall seconds for HiGHS; the solve returns its best point when it runs out.
    threads
        HiGHS threads (``None`` keeps HiGHS's default).
    mip_gap, abs_gap
        Relative and absolute gap at which HiGHS stops.
    start
        A full column vector handed to HiGHS as a starting solution (with it, the options of
        :data:`WITH_START` apply).
    on_progress
        Called with a :class:`TracePoint` whenever the incumbent or the bound changes.
    stop
        When set, HiGHS is interrupted at its next callback and the best point is returned.
    inject
        Asked for designs whenever HiGHS queries user solutions during the branch-and-bound;
        returns ``(column vector, objective, source)`` or ``None``.  A vector whose objective
        beats the incumbent is handed to HiGHS (``setSolution`` of the callback), and recorded
        in the trace under its ``source``.
    options
        Further HiGHS options by name.
    """
    csr = csr_arrays(A)
    ncol = int(len(c))
    integrality = np.asarray(integrality, dtype=np.int32)
    is_mip = bool(integrality.any())
    chosen = dict(WITH_START if start is not None else {})
    if is_mip and time_limit < SPARSIFY_SECONDS_PER_NONZERO * len(csr[3]):
        chosen["presolve_rule_off"] = SPARSIFY_RULE  # a short solve: keep presolve in time
    h = _configured_highs(time_limit, threads, mip_gap, abs_gap, log, chosen, options)
    _pass_model(h, c, csr, row_lower, row_upper, col_lower, col_upper, integrality, offset)

    tracker = _Tracker(on_progress, stop, inject)
    if start is not None:
        sv = np.asarray(start, dtype=np.float64)
        inc0 = float(c @ sv + offset)
        if is_mip:
            # (HiGHS 1.16 can declare a feasible LP infeasible after setSolution; an LP needs no
            # start anyway)
            h.setSolution(ncol, np.arange(ncol, dtype=np.int32), sv)
            tracker.state["inc"] = inc0
        tracker.record(inc0, tracker.state["bound"], start_source)

    if stop is not None and stop.is_set():
        return SolveOutput(
            "interrupted",
            None,
            float("inf"),
            -float("inf"),
            0.0,
            0,
            tracker.trace,
            "stopped before the solve",
        )
    tracker.subscribe(h, is_mip)
    h.run()
    if tracker.raised:
        h.clearCallbacks() if hasattr(h, "clearCallbacks") else None
        raise tracker.raised[0]
    return _collect(h, is_mip, tracker)
