"""An app's one FigureWidget, watched for a dead browser model; the inversion dashboard on it.

:class:`FigureWatchdog` holds the figure in a box and rebuilds it (data and layout copied) when
a browser view stops applying its edits: plotly's FigureWidget is an anywidget that imports its
own copy of plotly.js; when that takes anywidget more than 2 s on a loaded page, the browser
model drops every later message (the view keeps its first picture).  A fresh widget recovers.
Every app holds one; :class:`Dashboard` (Apps 1 and 3) draws the four panels of
:func:`nsmlib.plots.results.inversion_dashboard` through it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from copy import deepcopy
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib.apps.settings import (
    FIG_HEIGHT,
    FIG_WIDTH,
    FIGURE_ACK_TIMEOUT_S,
    MARKERS_UP_TO,
    MAX_FIGURE_REBUILDS,
    kernel_loop,
)
from nsmlib.plots import hybrid as hp
from nsmlib.plots import results as rp
from nsmlib.plots._widget import figure_widget  # the one crossing into plots._widget
from nsmlib.result import InversionResult, TracePoint


class FigureWatchdog:
    """A FigureWidget in :attr:`box`, replaced when its browser model stops applying edits.

    Parameters
    ----------
    build
        Returns the empty figure (a :class:`plotly.graph_objects.FigureWidget`).
    clicks
        Trace name -> click callback (plotly's ``on_click``), kept across rebuilds.
    timeout_s
        Seconds a browser view may take to acknowledge an edit.
    max_rebuilds
        Rebuilds at most.
    """

    def __init__(
        self,
        build: Callable[[], Any],
        clicks: dict[str, Callable[..., Any]] | None = None,
        timeout_s: float = FIGURE_ACK_TIMEOUT_S,
        max_rebuilds: int = MAX_FIGURE_REBUILDS,
    ) -> None:
        self.clicks = dict(clicks or {})
        self.timeout_s, self.max_rebuilds = float(timeout_s), int(max_rebuilds)
        self.loop = kernel_loop()
        self.rebuilds = 0
        self.box = w.Box()
        self._check_pending = False
        self._install(build())

    def _install(self, fig: Any) -> None:
        fig.add_class("nsm-figure")
        self.index = {tr.name: i for i, tr in enumerate(fig.data)}
        for name, callback in self.clicks.items():
            fig.data[self.index[name]].on_click(callback)
        #: the last trace edit a browser view acknowledged (-1: none ever rendered)
        self.ack_id = -1
        #: when an edit started waiting for its acknowledgement
        self.unacked_since: float | None = None
        fig.observe(self.on_ack, names="_js2py_traceDeltas")
        self.figure = fig
        self.box.children = (fig,)

    def trace(self, name: str) -> Any:
        """The figure's trace named ``name``."""
        return self.figure.data[self.index[name]]

    @contextmanager
    def edit(self) -> Iterator[Any]:
        """``with watchdog.edit() as fig:`` one batch of edits, watched once it is sent."""
        with self.figure.batch_update():
            yield self.figure
        self.sent()

    def sync(self) -> None:
        """Copy the figure's current data and layout into its synced initial state.

        A FigureWidget sends every change made after its creation as a one-off message to the
        views that exist; a view created later (voila connecting after the notebook ran) starts
        from ``_widget_data`` / ``_widget_layout``, which plotly refreshes only when the figure
        itself is displayed.  Nested in an app it never is, so do what its
        ``_repr_mimebundle_`` does.
        """
        fig = self.figure
        try:
            fig._widget_layout = deepcopy(fig._layout_obj._props)
            fig._widget_data = deepcopy(fig._data)
        except AttributeError:  # another plotly version: nothing to do
            pass

    def on_ack(self, change: dict) -> None:
        """A browser view applied trace edit ``trace_edit_id`` (or rendered the figure)."""
        msg = change.get("new")
        if isinstance(msg, dict) and "trace_edit_id" in msg:
            ack = int(msg["trace_edit_id"])
            if ack > self.ack_id:
                self.ack_id = ack
                # progress: restart the clock (acks may trail the edits while a solve streams)
                pending = ack < self._last_edit()
                self.unacked_since = time.perf_counter() if pending else None

    def _last_edit(self) -> int:
        return int(getattr(self.figure, "_last_trace_edit_id", 0))

    def sent(self) -> None:
        """After an edit: start the clock if a browser view has not applied it yet; check."""
        if self.ack_id < 0:
            return  # no browser view ever rendered it (no browser, or not displayed yet)
        if self.ack_id < self._last_edit() and self.unacked_since is None:
            self.unacked_since = time.perf_counter()
        self.check()

    def check(self) -> bool:
        """Rebuild the figure if an edit waited :attr:`timeout_s` for its acknowledgement (a
        check is scheduled on the kernel loop while one waits); ``True`` when it did."""
        since = self.unacked_since
        if since is None or self.rebuilds >= self.max_rebuilds:
            return False
        left = self.timeout_s - (time.perf_counter() - since)
        if left > 0:
            if self.loop is not None and not self._check_pending:
                self._check_pending = True
                self.loop.call_later(left + 0.5, self._scheduled_check)
            return False
        self.rebuilds += 1
        old = self.figure
        old.unobserve(self.on_ack, names="_js2py_traceDeltas")
        self._install(figure_widget(data=list(old.data), layout=old.layout))
        old.close()
        return True

    def _scheduled_check(self) -> None:
        self._check_pending = False
        self.check()


class AppBox(w.VBox):
    """An app's root box: displaying it syncs its figures' state first (see
    :meth:`FigureWatchdog.sync`), so that a view created later shows the figures as they are.

    ``watch``: the figure's watchdog, or a list of them (App 5 has two figures).
    """

    def __init__(
        self,
        children: Sequence[Any],
        watch: FigureWatchdog | Sequence[FigureWatchdog],
        css: str,
    ) -> None:
        super().__init__(list(children), layout=w.Layout(width="100%"))
        self.add_class(css)
        self._watches = [watch] if isinstance(watch, FigureWatchdog) else list(watch)

    def _repr_mimebundle_(self, **kwargs: Any) -> Any:
        for watch in self._watches:
            watch.sync()
        return super()._repr_mimebundle_(**kwargs)


class Dashboard:
    """The inversion dashboard (target, gap, design and residual panels) of Apps 1 and 3.

    Parameters
    ----------
    sources
        Incumbent sources with a marker trace in the gap panel
        (:func:`nsmlib.plots.hybrid.gapwatch_dashboard`); none: the plain dashboard.
    runs
        With ``sources``: empty slots for this many earlier runs' curves under the live ones
        (``run k incumbent`` / ``run k bound``, App 3's run history); 0: none.
    """

    def __init__(self, sources: Sequence[str] = (), runs: int = 0) -> None:
        self.sources = tuple(sources)
        self.runs = int(runs)
        self.watch = FigureWatchdog(self._build)

    def _build(self) -> Any:
        size = {"width": FIG_WIDTH, "height": FIG_HEIGHT}
        if self.sources:
            extra = {"runs": self.runs} if self.runs else {}
            return hp.gapwatch_dashboard(widget=True, sources=self.sources, **extra, **size)
        return rp.inversion_dashboard(None, widget=True, **size)

    @property
    def figure(self) -> Any:
        return self.watch.figure

    def trace(self, name: str) -> Any:
        return self.watch.trace(name)

    def reset(
        self, surrogate: Any, axis: np.ndarray, target: np.ndarray, reference: Any = None
    ) -> None:
        """Axis titles and target of ``surrogate``; no prediction, gap or design (but the
        ``reference`` design)."""
        meta = surrogate.metadata
        name = str(meta.get("output_axis_name") or "output")
        with self.watch.edit() as fig:
            for panel in ("target", "residual"):
                fig.layout[rp.DASHBOARD_PANELS[panel][0]].title.text = name
            fig.layout[rp.DASHBOARD_PANELS["target"][1]].title.text = str(
                meta.get("output_name") or "value"
            )
        self.draw_target(axis, target)
        self.clear_prediction()
        self.draw_gap([])
        self.draw_design(surrogate, None, reference)

    def draw_target(self, axis: np.ndarray, target: np.ndarray) -> None:
        mode = "lines+markers" if axis.size <= MARKERS_UP_TO else "lines"
        with self.watch.edit():
            tr = self.trace(rp.TARGET)
            tr.x, tr.y = axis, target
            tr.mode = mode
            self.trace(rp.PREDICTION).mode = mode

    def clear_prediction(self) -> None:
        with self.watch.edit():
            for name in (rp.PREDICTION, rp.PROCESS, rp.RESIDUAL, rp.DESIGN):
                tr = self.trace(name)
                tr.x, tr.y = [], []

    def draw_prediction(self, res: InversionResult, surrogate: Any, axis: np.ndarray) -> None:
        """The prediction, the process re-simulated at the design, and the residual."""
        sim = None
        if res.x is not None:
            try:
                sim = np.asarray(surrogate.simulate(res.x[None, :]), dtype=float).reshape(-1)
            except Exception:
                sim = None
            if sim is not None and sim.size != axis.size:
                sim = None
        resid = rp.residual_data(res.target, res.prediction, axis)
        with self.watch.edit():
            pred, proc, bars = (self.trace(n) for n in (rp.PREDICTION, rp.PROCESS, rp.RESIDUAL))
            pred.x, pred.y = ([], []) if res.prediction is None else (axis, res.prediction)
            proc.x, proc.y = ([], []) if sim is None else (axis, sim)
            bars.x, bars.y = resid["x"], resid["y"]
            bars.marker.color = resid["colors"]

    def draw_gap(self, trace: list[TracePoint], until: float | None = None) -> None:
        """Incumbent and bound curves (and the improving incumbents by source)."""
        data = rp.gap_trace_data(trace, until=until)
        marks = hp.incumbents_by_source(trace) if self.sources else {}
        with self.watch.edit() as fig:
            inc, bnd = self.trace(rp.INCUMBENT), self.trace(rp.BOUND)
            inc.x, inc.y = data["incumbent_x"], data["incumbent_y"]
            bnd.x, bnd.y = data["bound_x"], data["bound_y"]
            fig.layout.annotations[rp.DASHBOARD_PANELS["gap"][2]].text = rp.gap_title(data)
            for source in self.sources:
                tr = self.trace(hp.marker_name(source))
                d = marks.get(source, {"x": [], "y": []})
                tr.x, tr.y = d["x"], d["y"]

    def draw_design(
        self, surrogate: Any, x: np.ndarray | None, reference: np.ndarray | None = None
    ) -> None:
        """The design ``x`` (and a ``reference`` design) in the surrogate's box."""
        s = surrogate
        props = rp.design_trace_props(
            x, s.lower, s.upper, s.input_names, reference, orientation="v"
        )
        with self.watch.edit() as fig:
            for name in (rp.BOX, rp.REFERENCE, rp.DESIGN):
                self.trace(name).update(props[name])
            fig.layout[rp.DASHBOARD_PANELS["design"][1]].range = props["range"]["range"]

    def show(self, res: InversionResult, surrogate: Any, axis: np.ndarray, reference: Any) -> None:
        """A finished solve: its gap, its prediction (when it has a design) and its design."""
        self.draw_gap(res.trace, until=res.seconds)
        if res.x is not None:
            self.draw_prediction(res, surrogate, axis)
        self.draw_design(surrogate, res.x, reference)
