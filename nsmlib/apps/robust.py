r"""App 5: robust designs, the paper's §4.5 and Fig. 7 as a dashboard.

Pick a shipped surrogate and a target (a held-out simulation, the surrogate's own prediction at
a seeded random design, that prediction perturbed out of reach, or a flat gray for reflectance
surrogates), a tolerance :math:`\epsilon`, a number of candidates :math:`N` and a time limit
per worst case, press *Search*.  Off the widget thread, a neural-adjoint run
(:func:`nsmlib.heuristics.adjoint.adjoint_designs`, every start kept) proposes up to :math:`N`
distinct candidate designs; they appear at once as hollow markers at their nominal error.  Then
the certified worst case of each one (eq. 9),

.. math::

    W_\epsilon(\hat x) = \max_{x \in B} \|F(x) - t\|_1, \qquad
    B = [\max(\underline x, \hat x - \epsilon),\ \min(\overline x, \hat x + \epsilon)],

is computed one after the other (:func:`nsmlib.robustness.worst_case`, one thread each) and
fills the bubble plot as it arrives (:func:`nsmlib.plots.robustness.robust_bubbles`): the
bubble's area is the certified growth ``bound - nominal``, green once certified, orange where
the time limit left a gap.  Of two designs with nearly the same nominal error, the smaller
bubble is the one to fabricate.

Clicking a bubble selects its design: the table shows the design and its worst perturbation
side by side (and the perturbation per input), the spectra panel the target, the design's
prediction and the worst perturbation's prediction.  *Stop* ends the run at once: the worst
cases certified so far are kept, the others stay hollow (a worst case that was running
finishes in the background, within its time limit, before the next run's solves start).

``eps`` is in the surrogate's input units, the same for every input (each input moves by up to
:math:`\pm\epsilon`, clipped to its box); its default is :data:`EPS_FRACTION` of the smallest
input range (0.7 nm of a 70 nm shell, 0.01 of an ink coverage).  Designs are searched and
perturbed in the continuous box: a surrogate's grid, ink selection or sum constraints are not
applied here.

The notebook ``apps/05-robust-designs.ipynb`` only creates and displays
:class:`RobustDesignsApp`; the logic is tested without a browser::

    app = RobustDesignsApp("photonics-4shell", count=4, time_limit=2)
    res = app.run(blocking=True)
    app.select(0)
    assert "worst" in app.details.value
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import ipywidgets as w
import numpy as np
import plotly.graph_objects as go
import traitlets

from nsmlib import robustness, surrogates
from nsmlib.apps.figure import AppBox, FigureWatchdog, figure_widget
from nsmlib.apps.limits import clamp_threads, clamp_time
from nsmlib.apps.robust_search import (
    EPS_FRACTION,
    MAX_COUNT,
    MAX_TIME_LIMIT,
    MIN_STARTS,
    SEARCH_S,
    STARTS_PER_CANDIDATE,
    Live,
    Progress,
    RobustSearch,
    search,
)
from nsmlib.apps.robust_view import (
    DESIGN,
    FIG_HEIGHT,
    FIG_WIDTH,
    TARGET,
    WORST,
    counts_html,
    details_html,
    spectra_figure,
)
from nsmlib.apps.runner import state_html
from nsmlib.apps.settings import Part, fmt, row_layout
from nsmlib.apps.shell import AppShell
from nsmlib.methods import METHODS as SOLVE_METHODS
from nsmlib.plots import robustness as rb

__all__ = [
    "DEFAULT_SURROGATES",
    "EPS_FRACTION",
    "MAX_COUNT",
    "MAX_TIME_LIMIT",
    "METHODS",
    "Progress",
    "RobustDesignsApp",
    "RobustSearch",
    "default_eps",
]

#: the first of these that is shipped is selected first
#: the first shipped one is the default: ``photonics-4shell`` certifies every default worst case
#: (eps 1 % = 0.7 nm, 6 candidates) in under a second each (the whole search: 12.5 s, 6 of 6
#: certified); the convolutional ``metasurface-8cyl`` certified 0 of 6 within 5 s each at its
#: 1 % (gaps 2-8 % at 0.5 %, 0.2-1.2 % at 0.2 %, still 0 of 4 at 12 s each), and 3 of 3 only at
#: eps 0.05 % of its range with 5-10 s each
DEFAULT_SURROGATES = ("photonics-4shell", "metasurface-8cyl")
#: worst-case method -> label: the names of :data:`nsmlib.robustness.METHODS`, the labels of
#: :data:`nsmlib.methods.METHODS` (see :func:`nsmlib.robustness.worst_case`)
METHODS: dict[str, str] = {m: SOLVE_METHODS.label(m) for m in robustness.METHODS}
#: done status -> words of the status line
DONE_WORDS = {
    "optimal": "every worst case certified",
    "time_limit": "some worst cases not certified within the time limit",
    "interrupted": "stopped: the worst cases certified so far are kept",
}
IDLE = (
    "press <b>Search</b>: the neural adjoint proposes N designs, then each one's worst case "
    "within ±eps is certified; click a bubble to see that design and its worst perturbation"
)


def default_eps(s: Any) -> float:
    """:data:`EPS_FRACTION` of the smallest positive input range of surrogate ``s``."""
    span = np.asarray(s.upper, dtype=float) - np.asarray(s.lower, dtype=float)
    span = span[span > 0]
    return float(f"{EPS_FRACTION * (span.min() if span.size else 1.0):.3g}")  # 0.7, not 0.7000…1


class RobustDesignsApp(AppShell):
    """Search candidates, certify each one's worst case, compare them; widget :attr:`widget`.

    Parameters
    ----------
    surrogate
        Shipped surrogate selected first (default: the first of :data:`DEFAULT_SURROGATES`
        that is shipped).
    target
        Initial target: a preset key (``simulated``, ``reachable``, ``unreachable``,
        ``gray-0.45``; default ``simulated``, else ``reachable``) or the target's values.
    eps
        Tolerance in the surrogate's input units, each input moving by up to ``±eps`` (default
        :func:`default_eps`).  A newly selected surrogate gets its own default.
    count
        Candidates :math:`N` of the neural-adjoint search (at most :data:`MAX_COUNT`).
    time_limit
        Seconds per worst case (at most :data:`MAX_TIME_LIMIT`).
    method
        Worst-case method, a key of :data:`METHODS`.
    seed
        Seed of the random presets and of the search's starts.
    threads
        Solver threads of a worst case (1: a served page shares the machine).
    search_s
        Seconds of the neural-adjoint search.

    Attributes
    ----------
    running : bool
        Trait, true while a search runs (follows ``runner.running``).
    state : str
        Trait, ``"idle"``, ``"running"``, ``"done"`` or ``"error"``.
    selected : int
        Trait, the selected candidate (its row ``index``; ``-1``: none).
    result : RobustSearch or None
        The last finished (or stopped) search.
    runner, picker, controls, export
        The shell's parts (see :class:`~nsmlib.apps.shell.AppShell`).
    bubbles, spectra
        The two figures' :class:`~nsmlib.apps.figure.FigureWatchdog`.
    """

    selected = traitlets.Int(-1)
    idle_text = IDLE

    def __init__(
        self,
        surrogate: str | None = None,
        target: Any = None,
        eps: float | None = None,
        count: int = 6,
        time_limit: float = 5.0,
        method: str = "auto",
        seed: int = 0,
        threads: int = 1,
        search_s: float = SEARCH_S,
    ) -> None:
        preset = target if isinstance(target, str) or target is None else None
        super().__init__(
            surrogate,
            surrogates.names(),
            ("simulated", "reachable", "unreachable", "gray"),
            "simulated",
            time_limit=time_limit,
            run_label="Search",
            runner_name="nsm-robust",
            preset=preset,
            seed=seed,
            preferred=DEFAULT_SURROGATES,
            noun="search",
            stop_tip="stop the search; the worst cases certified so far are kept",
        )
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; choose one of {list(METHODS)}")
        self.threads, self.search_s = max(1, int(threads)), float(search_s)
        self._defaults.update(count=int(count), method=method)
        self._eps_given: float | None = None if eps is None else float(eps)
        self._live = Live()
        self._drawn = -1
        self._run: dict[str, Any] = {}
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="nsm-robust-solve")
        c = self.controls
        c.time_limit_slider.description = "s / worst case"
        c.time_limit_slider.max = MAX_TIME_LIMIT
        self._build_settings(count, method)
        c.lock(self.eps_box, self.count_box, self.method_toggle, c.reset_button)
        clicks = {name: self._on_click for name in rb.BUBBLE_TRACES if name != rb.SIZE_KEY}
        self.bubbles = FigureWatchdog(self._bubble_figure, clicks=clicks)
        self.spectra = FigureWatchdog(spectra_figure)
        self.details = w.HTML(layout=w.Layout(margin="4px 0 0 8px", min_height="40px"))
        self.details.add_class("nsm-details")
        self.search_button, self.stop_button, self.reset_button = c.buttons
        self.spectra.box.add_class("nsm-spectra")
        self.bubbles.box.add_class("nsm-bubbles")
        figures = w.HBox(
            [self.bubbles.box, self.spectra.box], layout=w.Layout(flex_flow="row wrap")
        )
        self.widget = AppBox(
            [
                *self.picker.rows(),
                w.HBox([self.eps_box, self.eps_hint], layout=row_layout()),
                w.HBox([self.count_box, self.method_toggle], layout=row_layout()),
                c.row(),
                c.status,
                figures,
                self.details,
                self.export.row,
            ],
            [self.bubbles, self.spectra],
            "nsm-robust-app",
        )
        self._select_first()
        if preset is None and target is not None:
            self.set_target(target)

    def _build_settings(self, count: int, method: str) -> None:
        self.eps_box = w.BoundedFloatText(
            value=1.0,
            min=1e-12,
            max=1.0,
            description="eps",
            layout=w.Layout(width="200px"),
            style={"description_width": "40px"},
        )
        self.eps_box.add_class("nsm-eps")
        self.eps_hint = w.HTML(layout=w.Layout(margin="0 0 0 12px"))
        self.eps_box.observe(lambda _c: self._show_eps_hint(), names="value")
        self.count_box = w.BoundedIntText(
            value=int(np.clip(count, 1, MAX_COUNT)),
            min=1,
            max=MAX_COUNT,
            description="candidates N",
            layout=w.Layout(width="200px"),
            style={"description_width": "95px"},
        )
        self.count_box.add_class("nsm-count")
        self.method_toggle = w.ToggleButtons(
            options=[(label, key) for key, label in METHODS.items()],
            value=method,
            description="worst case by",
            style={"button_width": "auto", "description_width": "100px"},
        )
        self.method_toggle.add_class("nsm-method")

    # ------------------------------------------------------------------------------------------
    # surrogate, target, settings
    # ------------------------------------------------------------------------------------------
    figure = Part("bubbles", "figure", "The bubble plot's FigureWidget.")
    spectra_figure = Part("spectra", "figure", "The spectra panel's FigureWidget.")
    count = Part("count_box", "value", "Candidates of the next search.", settable=True)
    method = Part("method_toggle", "value", "Worst-case method of the next search.", True)

    @property
    def eps(self) -> float:
        """The tolerance of the next search, in input units."""
        return float(self.eps_box.value)

    @eps.setter
    def eps(self, value: float) -> None:
        v = float(value)
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"eps must be a positive number, got {value!r}")
        self.eps_box.value = min(v, self.eps_box.max)

    @property
    def time_limit(self) -> float:
        """Seconds per worst case of the next search (at most :data:`MAX_TIME_LIMIT`)."""
        return min(self.controls.time_limit, MAX_TIME_LIMIT)

    @time_limit.setter
    def time_limit(self, value: float) -> None:
        self.controls.time_limit = float(np.clip(value, 1.0, MAX_TIME_LIMIT))

    def _draw_for_target(self, new_surrogate: bool) -> None:
        s = self.surrogate
        if new_surrogate:
            span = float(np.max(np.asarray(s.upper) - np.asarray(s.lower)))
            self.eps_box.max = max(span, 1e-9)
            self.eps_box.step = default_eps(s) / 10
            given, self._eps_given = self._eps_given, None  # only for the first surrogate
            self.eps = given if given is not None else default_eps(s)
            self._show_eps_hint()
            self._axes(s)
        self._clear()

    def _show_eps_hint(self) -> None:
        s = self.surrogate
        if s is None:
            return
        lo, up = np.asarray(s.lower, dtype=float), np.asarray(s.upper, dtype=float)
        parts = []
        for a, b in sorted({(float(a), float(b)) for a, b in zip(lo, up, strict=True)}):
            pct = 100.0 * self.eps / (b - a) if b > a else np.inf
            parts.append(f"{pct:.3g} % of [{a:g}, {b:g}]")
        self.eps_hint.value = (
            "<span style='color:#555;font-size:90%'>input units: every input may move by "
            f"±eps within its box; eps = {', '.join(parts[:4])}"
            f"{' …' if len(parts) > 4 else ''}</span>"
        )

    def search_options(self) -> dict[str, Any]:
        """What the next :meth:`run` uses (clamped to the server's limits)."""
        count = int(np.clip(self.count, 1, MAX_COUNT))
        return {
            "eps": self.eps,
            "count": count,
            "time_limit": clamp_time(self.time_limit),
            "method": self.method,
            "threads": clamp_threads(self.threads),
            "seed": int(self.picker.seed),
            "starts": max(MIN_STARTS, STARTS_PER_CANDIDATE * count),
            "search_s": clamp_time(min(self.search_s, MAX_TIME_LIMIT)),
        }

    # ------------------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------------------
    @property
    def rows(self) -> list[dict]:
        """The candidates of the running (or last) search, sorted by nominal error (copies)."""
        return self._live.snapshot()[1]

    def _solver(self) -> Any:
        """The search of the current target (see :meth:`~nsmlib.apps.shell.AppShell.run`)."""
        s, target, opts = self.surrogate, self.target, self.search_options()
        net, lo, up = s.network, np.asarray(s.lower, float), np.asarray(s.upper, float)
        live, pool = Live(), self._pool
        self._live, self._drawn, self._run = live, -1, opts

        def solve(on_progress: Any, stop: threading.Event) -> RobustSearch:
            return search(net, target, lo, up, opts, live, pool, on_progress, stop)

        return solve

    def _clear_for_run(self) -> None:
        if self.selected != -1:
            self.selected = -1  # draws the empty plot through _on_selected
        else:
            self._draw_selection([])

    def _reset_settings(self) -> None:
        d = self._defaults
        self.count, self.method = d["count"], d["method"]

    # ------------------------------------------------------------------------------------------
    # selecting
    # ------------------------------------------------------------------------------------------
    def select(self, i: int) -> None:
        """Select candidate ``i`` (its row ``index``): outline it, fill the table and the
        spectra panel."""
        rows = self.rows
        if not 0 <= int(i) < len(rows):
            raise ValueError(f"no candidate {i}; there are {len(rows)}")
        if self.selected != int(i):
            self.selected = int(i)  # draws through _on_selected
        else:
            self._draw_selection(rows)

    @traitlets.observe("selected")
    def _on_selected(self, _change: dict) -> None:
        self._draw_selection(self.rows)

    def _on_click(self, trace: Any, points: Any, _state: Any) -> None:
        inds = list(getattr(points, "point_inds", []) or [])
        data = list(trace.customdata or [])
        if inds and 0 <= inds[0] < len(data) and int(data[inds[0]]) >= 0:
            self.select(int(data[inds[0]]))

    # ------------------------------------------------------------------------------------------
    # rendering
    # ------------------------------------------------------------------------------------------
    def _bubble_figure(self) -> go.FigureWidget:
        eps = self._run.get("eps") or 1.0
        fig = rb.robust_bubbles([], eps, width=FIG_WIDTH, height=FIG_HEIGHT)
        return figure_widget(fig)

    def _redraw(self, force: bool = False) -> list[dict]:
        """The bubble plot of the current rows (when they changed); returns the rows."""
        version, rows = self._live.snapshot()
        if not force and version == self._drawn:
            return rows
        self._drawn = version
        eps = self._run.get("eps") or self.eps
        sel = self.selected if 0 <= self.selected < len(rows) else None
        title = f"{len(rows)} candidates, eps = {eps:g}" if rows else f"eps = {eps:g}"
        new = rb.robust_bubbles(rows, eps, title, sel, width=FIG_WIDTH, height=FIG_HEIGHT)
        with self.bubbles.edit() as fig:
            for tr in new.data:
                old = self.bubbles.trace(tr.name)
                old.update(x=tr.x, y=tr.y, customdata=tr.customdata, text=tr.text)
                old.marker.update(tr.marker.to_plotly_json())
            fig.layout.title = new.layout.title
            fig.layout.xaxis.update(new.layout.xaxis.to_plotly_json())
            fig.layout.annotations = new.layout.annotations
        return rows

    def _axes(self, s: Any) -> None:
        meta = s.metadata
        with self.spectra.edit() as fig:
            fig.layout.xaxis.title.text = str(meta.get("output_axis_name") or "output")
            fig.layout.yaxis.title.text = str(meta.get("output_name") or "value")

    def _clear(self) -> None:
        """Forget the shown search (a new target or surrogate)."""
        self._live, self._drawn, self._run = Live(), -1, {}
        if self.selected != -1:
            self.selected = -1  # draws through _on_selected
        else:
            self._draw_selection([])
        self._render_status()

    def _draw_selection(self, rows: list[dict], outline: bool = True) -> None:
        """The design table and the spectra of the selected candidate (and its outline in
        the bubble plot)."""
        i = self.selected
        row = rows[i] if 0 <= i < len(rows) else None
        if outline:
            self._redraw(force=True)
        axis = self.picker.output_axis
        net = self.surrogate.network
        with self.spectra.edit() as fig:
            tgt, des, wor = (self.spectra.trace(n) for n in (TARGET, DESIGN, WORST))
            tgt.x, tgt.y = axis, self._target
            if row is None:
                des.x, des.y, wor.x, wor.y = [], [], [], []
                fig.layout.title.text = "click a bubble to see its design"
            else:
                des.x, des.y = axis, net.forward(row["design"])
                res = row.get("result")
                wor.x, wor.y = ([], []) if res is None else (axis, res.prediction)
                fig.layout.title.text = f"design {i}: target, prediction, worst perturbation"
        self.details.value = (
            ""
            if row is None
            else details_html(self.surrogate, row, len(rows), self._run.get("eps", self.eps))
        )

    def _draw_live(self, _trace: list, elapsed: float) -> None:
        before = self._drawn
        rows = self._redraw()
        if self._drawn != before and 0 <= self.selected < len(rows):
            self._draw_selection(rows, outline=False)  # its worst case may have arrived
        opts, live = self._run, self._live
        if self.runner.stopping:
            stage = "stopping…"
        elif not rows:
            stage = f"neural-adjoint search for {opts['count']} candidates…"
        elif live.current >= 0:
            stage = f"worst case {live.current + 1} of {len(rows)} (≤ {opts['time_limit']:g} s)…"
        else:
            stage = "finishing…"
        u = self.runner.updates
        self.controls.show(
            f"{state_html('running', updates=u)} · {elapsed:.1f} s · {counts_html(rows)}"
            f" · eps {opts['eps']:g} · <span class='nsm-updates'>update {u}</span>"
            f" · <span style='color:#666'>{stage}</span>"
        )

    def _export_context(self) -> dict[str, Any] | None:
        res = self.result
        return None if res is None else {"search": res, "surrogate": self.surrogate}

    def _draw_result(self, res: RobustSearch) -> None:
        best = res.most_robust()
        if self.selected < 0 and res.rows:
            self.select(best["index"] if best is not None else 0)
        else:
            self._draw_selection(res.rows)  # redraws the bubbles too

    def _done_html(self, res: RobustSearch) -> str:
        u = self.runner.updates
        best = res.most_robust()
        robust = (
            ""
            if best is None
            else f" · most robust: design {best['index']} (bound {fmt(best['bound'], '.5g')})"
        )
        return (
            f"{state_html('done', res.status, u)} ({DONE_WORDS[res.status]})"
            f" · {counts_html(res.rows)}{robust} · eps {res.eps:g} · {res.seconds:.1f} s"
            f" · <span class='nsm-updates'>update {u}</span>"
        )
