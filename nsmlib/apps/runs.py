r"""App 3's run history: the finished runs of one problem, overlaid as in the paper's Fig. 6.

Ansari et al. (2022), Fig. 6, draw the incumbent objective :math:`f(t)` over wall time for the
MILP alone and for the hybrid on the same target: the hybrid's curve drops within seconds,
the MILP's much later.  :class:`RunHistory` keeps every finished (or stopped) run of one
problem (a surrogate and a target) as a :class:`KeptRun`: its mode, its trace of
:class:`~nsmlib.result.TracePoint` and its final status, objective, bound, gap and seconds;
at most :data:`MAX_RUNS`, the oldest dropped first.  Another problem empties it: runs on
another target are not comparable.

:class:`RunsPanel` draws the history into the pre-built slots of the app's
:class:`~nsmlib.apps.figure.Dashboard` (``run k incumbent`` solid, ``run k bound`` dashed,
:func:`nsmlib.plots.hybrid.run_trace_name`; ``k = 1`` the oldest kept run), under the live
run's curves, and lists the runs in a table (``w.HTML`` of CSS class ``nsm-runs``, one
``tr`` per run with ``data-run``, ``data-mode`` and ``data-status``), with a *Clear runs*
button.  No browser is needed to test it::

    history = RunHistory()
    history.add("milp", "MILP alone", result, key=problem_key("demo-peaks-2", target))
    history.runs[0].label(1)   # 'run 1 · MILP alone · optimal 3.7e-14 in 0.42 s'
"""

from __future__ import annotations

import html
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib.apps.settings import fmt, fmt_gap, row_layout
from nsmlib.plots import hybrid as hp
from nsmlib.plots import results as rp
from nsmlib.result import InversionResult, TracePoint

__all__ = [
    "MAX_RUNS",
    "KeptRun",
    "RunHistory",
    "RunsPanel",
    "overlay_data",
    "problem_key",
    "runs_table_html",
    "time_to_best",
]

#: runs kept at most (the figure has this many pairs of overlay slots)
MAX_RUNS = 6


def problem_key(surrogate: str, target: Any) -> tuple[str, tuple[int, ...], bytes]:
    """What makes two runs comparable: the surrogate's name and the exact target."""
    t = np.ascontiguousarray(np.asarray(target, dtype=np.float64))
    return str(surrogate), t.shape, t.tobytes()


def time_to_best(trace: Sequence[TracePoint]) -> float | None:
    """Seconds at which the final best incumbent of ``trace`` was first found (``None``
    without any finite incumbent)."""
    best, at = np.inf, None
    for pt in trace:
        inc = float(pt.incumbent)
        if np.isfinite(inc) and inc < best:
            best, at = inc, float(pt.seconds)
    return at


@dataclass(frozen=True)
class KeptRun:
    """One finished (or stopped) run of the history.

    Attributes
    ----------
    serial
        Its number among the runs since the history was last emptied (from 1); picks its
        colour, which it keeps while older runs are dropped.
    mode, mode_label
        The app's mode (``milp``, ``hybrid``, ``bab``) and its words (``MILP alone``).
    trace
        Its progress events.
    status, objective, bound, gap, seconds
        The result's.
    """

    serial: int
    mode: str
    mode_label: str
    trace: tuple[TracePoint, ...]
    status: str
    objective: float
    bound: float
    gap: float
    seconds: float

    @classmethod
    def of(cls, serial: int, mode: str, mode_label: str, res: InversionResult) -> KeptRun:
        return cls(
            serial=int(serial),
            mode=str(mode),
            mode_label=str(mode_label),
            trace=tuple(res.trace),
            status=str(res.status),
            objective=float(res.objective),
            bound=float(res.bound),
            gap=float(res.gap),
            seconds=float(res.seconds),
        )

    @property
    def best_at(self) -> float | None:
        """Seconds to its best incumbent (:func:`time_to_best`)."""
        return time_to_best(self.trace)

    @property
    def color(self) -> str:
        return hp.RUN_OVERLAY_COLORS[(self.serial - 1) % len(hp.RUN_OVERLAY_COLORS)]

    def label(self, k: int) -> str:
        """``"run 1 · MILP alone · optimal 0.0123 in 4.2 s"`` for the ``k``-th kept run."""
        status = self.status.replace("_", " ")
        found = fmt(self.objective, ".3g") if np.isfinite(self.objective) else "no design"
        return f"run {k} · {self.mode_label} · {status} {found} in {self.seconds:.3g} s"


def overlay_data(run: KeptRun) -> dict[str, list[float]]:
    """The run's incumbent and bound step series, extended to its last second
    (:func:`nsmlib.plots.gap.gap_trace_data`), as its overlay curves draw them."""
    return rp.gap_trace_data(list(run.trace), until=run.seconds)


class RunHistory:
    """The finished runs of one problem, oldest first, :attr:`limit` at most.

    Attributes
    ----------
    runs : list of KeptRun
        The kept runs, oldest first.
    key
        The problem they were run on (:func:`problem_key`), ``None`` while empty.
    dropped : int
        Runs dropped (the oldest, beyond :attr:`limit`) since the history was last emptied.
    """

    def __init__(self, limit: int = MAX_RUNS) -> None:
        if limit < 1:
            raise ValueError(f"a run history keeps at least one run, not {limit}")
        self.limit = int(limit)
        self.runs: list[KeptRun] = []
        self.key: Hashable | None = None
        self.dropped = 0
        self._serial = 0

    def __len__(self) -> int:
        return len(self.runs)

    def clear(self) -> None:
        """Forget every run."""
        self.runs, self.key, self.dropped, self._serial = [], None, 0, 0

    def set_problem(self, key: Hashable) -> bool:
        """Runs of problem ``key`` follow: forget the runs of another one; ``True`` when there
        were any."""
        forgot = False
        if self.key is not None and key != self.key:
            forgot = bool(self.runs)
            self.clear()
        self.key = key
        return forgot

    def add(self, mode: str, mode_label: str, res: InversionResult, key: Hashable) -> KeptRun:
        """Keep the result ``res`` of a run in ``mode`` on problem ``key`` (the runs of another
        problem are forgotten first; beyond :attr:`limit` the oldest is dropped)."""
        self.set_problem(key)
        self._serial += 1
        run = KeptRun.of(self._serial, mode, mode_label, res)
        self.runs.append(run)
        while len(self.runs) > self.limit:
            self.runs.pop(0)
            self.dropped += 1
        return run


def runs_table_html(runs: Sequence[KeptRun], limit: int = MAX_RUNS, dropped: int = 0) -> str:
    """The table of the kept runs: mode, status, objective, bound, gap, seconds to the best
    incumbent and seconds; one ``tr.nsm-run`` per run with ``data-run``, ``data-mode`` and
    ``data-status``; a note (``span.nsm-runs-note`` with ``data-kept``, ``data-dropped``)."""
    note = (
        f"<span class='nsm-runs-note' data-kept='{len(runs)}' data-dropped='{int(dropped)}'>"
        f"<b>Runs on this target</b> · {len(runs)} kept of {limit} at most"
    )
    if dropped:
        s = "s" if dropped > 1 else ""
        note += f" · {dropped} older run{s} dropped (only the last {limit} are kept)"
    note += "</span>"
    if not runs:
        hint = (
            "no finished run yet: every finished or stopped run on this target is kept here and "
            "drawn (thin, its bound dashed) under the live one; another surrogate or target "
            "clears the list"
        )
        return f"{note}<div style='color:#666'>{hint}</div>"
    head = "".join(
        f"<th>{h}</th>"
        for h in ("run", "mode", "status", "objective", "bound", "gap", "best at", "seconds")
    )
    rows = []
    for k, r in enumerate(runs, start=1):
        swatch = (
            f"<span style='display:inline-block;width:22px;margin-right:6px;"
            f"border-top:3px solid {r.color};vertical-align:middle'></span>"
        )
        best = "–" if r.best_at is None else f"{r.best_at:.2f} s"
        cells = (
            f"{swatch}{k}",
            html.escape(r.mode_label),
            html.escape(r.status.replace("_", " ")),
            fmt(r.objective),
            fmt(r.bound),
            fmt_gap(r.gap),
            best,
            f"{r.seconds:.2f} s",
        )
        rows.append(
            f"<tr class='nsm-run' data-run='{k}' data-mode='{html.escape(r.mode)}'"
            f" data-status='{html.escape(r.status)}' title='{html.escape(r.label(k))}'>"
            + "".join(f"<td>{c}</td>" for c in cells)
            + "</tr>"
        )
    return (
        f"{note}<table style='border-collapse:collapse;margin-top:4px' cellpadding='3'>"
        f"<tr>{head}</tr>{''.join(rows)}</table>"
    )


class RunsPanel:
    """The run history drawn under the live run of ``dashboard`` and listed in a table.

    Parameters
    ----------
    dashboard
        The app's :class:`~nsmlib.apps.figure.Dashboard`, built with ``runs=limit`` slots.
    limit
        Runs kept at most.
    on_clear
        Called after the *Clear runs* button emptied the history.

    Attributes
    ----------
    history : RunHistory
    table : ipywidgets.HTML
        The table (CSS class ``nsm-runs``).
    clear_button : ipywidgets.Button
        *Clear runs* (CSS class ``nsm-clear-runs``).
    box : ipywidgets.VBox
        The button and the table.
    """

    def __init__(
        self, dashboard: Any, limit: int = MAX_RUNS, on_clear: Callable[[], Any] | None = None
    ) -> None:
        slots = int(getattr(dashboard, "runs", 0))
        if slots < limit:
            raise ValueError(f"the dashboard has {slots} run slots, the history keeps {limit}")
        self.dashboard = dashboard
        self.history = RunHistory(limit)
        self.on_clear = on_clear
        self.table = w.HTML(layout=w.Layout(margin="0 0 0 8px"))
        self.table.add_class("nsm-runs")
        self.clear_button = w.Button(
            description="Clear runs",
            icon="trash",
            tooltip="forget the kept runs (their curves and rows)",
            layout=w.Layout(width="auto"),
        )
        self.clear_button.add_class("nsm-clear-runs")
        self.clear_button.on_click(lambda _b: self._clear_clicked())
        self.box = w.VBox(
            [self.table, w.HBox([self.clear_button], layout=row_layout(margin="4px 0 0 8px"))],
            layout=w.Layout(margin="4px 0 8px 0"),
        )
        self.render()

    @property
    def runs(self) -> list[KeptRun]:
        return list(self.history.runs)

    def keep(self, mode: str, mode_label: str, res: InversionResult, key: Hashable) -> KeptRun:
        """Keep a finished run, draw it and list it."""
        run = self.history.add(mode, mode_label, res, key)
        self.render()
        return run

    def set_problem(self, key: Hashable) -> bool:
        """The app's problem is ``key`` now: forget the runs of another one."""
        cleared = self.history.set_problem(key)
        if cleared:
            self.render()
        return cleared

    def clear(self) -> None:
        """Forget every run (the problem too)."""
        self.history.clear()
        self.render()

    def _clear_clicked(self) -> None:
        self.clear()
        if self.on_clear is not None:
            self.on_clear()

    def render(self) -> None:
        """Fill the overlay slots (one batch of edits) and the table."""
        h = self.history
        runs = h.runs
        with self.dashboard.watch.edit():
            for k in range(1, self.dashboard.runs + 1):
                run = runs[k - 1] if k <= len(runs) else None
                data = overlay_data(run) if run is not None else None
                for key in ("incumbent", "bound"):
                    tr = self.dashboard.trace(hp.run_trace_name(k, key))
                    if run is None:
                        tr.x, tr.y = [], []
                        continue
                    tr.x, tr.y = data[f"{key}_x"], data[f"{key}_y"]
                    tr.line.color = run.color
                    label = html.escape(run.label(k))
                    tr.hovertemplate = f"{label}<br>{key} · %{{x:.2f}} s: %{{y:.6g}}<extra></extra>"
        self.table.value = runs_table_html(runs, h.limit, h.dropped)
