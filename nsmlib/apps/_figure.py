"""The app's one FigureWidget: target, prediction, gap trace and design panels."""

import time
from typing import Any

import numpy as np

from nsmlib.apps._settings import (
    FIG_HEIGHT,
    FIG_WIDTH,
    FIGURE_ACK_TIMEOUT_S,
    MARKERS_UP_TO,
    MAX_FIGURE_REBUILDS,
    _sync_figure_state,
)
from nsmlib.plots import results as rp
from nsmlib.result import InversionResult
from nsmlib.solvers.highs import TracePoint


class FigureMixin:
    """Drawing and browser-sync of the app's figure."""

    @property
    def widget(self) -> Any:
        """The whole app, ready to display (its figure's current state synced first)."""
        _sync_figure_state(self.figure)
        return self._root

    def _repr_mimebundle_(self, **kwargs: Any) -> dict:
        return self.widget._repr_mimebundle_(**kwargs)

    def _trace(self, name: str) -> Any:
        return self.figure.data[self._trace_index[name]]

    def _draw_target(self) -> None:
        mode = "lines+markers" if self.output_axis.size <= MARKERS_UP_TO else "lines"
        with self.figure.batch_update():
            tr = self._trace(rp.TARGET)
            tr.x, tr.y = self.output_axis, self.target
            tr.mode = mode
            self._trace(rp.PREDICTION).mode = mode
        self._note_figure_sent()

    def _clear_prediction(self) -> None:
        with self.figure.batch_update():
            for name in (rp.PREDICTION, rp.PROCESS, rp.RESIDUAL, rp.DESIGN):
                tr = self._trace(name)
                tr.x, tr.y = [], []
        self._note_figure_sent()

    def _draw_prediction(self, res: InversionResult) -> None:
        axis = self.output_axis
        sim = None
        if res.x is not None:
            try:
                sim = np.asarray(self.surrogate.simulate(res.x[None, :]), dtype=float).reshape(-1)
            except Exception:
                sim = None
            if sim is not None and sim.size != axis.size:
                sim = None
        resid = rp.residual_data(res.target, res.prediction, axis)
        with self.figure.batch_update():
            pred, proc, bars = (self._trace(n) for n in (rp.PREDICTION, rp.PROCESS, rp.RESIDUAL))
            if res.prediction is None:
                pred.x, pred.y = [], []
            else:
                pred.x, pred.y = axis, res.prediction
            if sim is None:
                proc.x, proc.y = [], []
            else:
                proc.x, proc.y = axis, sim
            bars.x, bars.y = resid["x"], resid["y"]
            bars.marker.color = resid["colors"]
        self._note_figure_sent()

    def _draw_gap(self, trace: list[TracePoint], until: float | None = None) -> None:
        data = rp.gap_trace_data(trace, until=until)
        with self.figure.batch_update():
            inc, bnd = self._trace(rp.INCUMBENT), self._trace(rp.BOUND)
            inc.x, inc.y = data["incumbent_x"], data["incumbent_y"]
            bnd.x, bnd.y = data["bound_x"], data["bound_y"]
            self.figure.layout.annotations[rp.DASHBOARD_PANELS["gap"][2]].text = rp.gap_title(data)
        self._note_figure_sent()

    def _draw_design(self, x: np.ndarray | None) -> None:
        s = self.surrogate
        props = rp.design_trace_props(
            x, s.lower, s.upper, s.input_names, self.preset_design, orientation="v"
        )
        yaxis = rp.DASHBOARD_PANELS["design"][1]
        with self.figure.batch_update():
            for name in (rp.BOX, rp.REFERENCE, rp.DESIGN):
                self._trace(name).update(props[name])
            self.figure.layout[yaxis].range = props["range"]["range"]
        self._note_figure_sent()

    # -- figure watchdog -------------------------------------------------------------------
    def _new_figure(self, source: Any = None) -> Any:
        """The app's single FigureWidget (four panels, see :func:`rp.inversion_dashboard`).

        Parameters
        ----------
        source
            A figure to copy (data and layout) instead of the empty dashboard.
        """
        import plotly.graph_objects as go

        if source is None:
            fig = rp.inversion_dashboard(None, widget=True, width=FIG_WIDTH, height=FIG_HEIGHT)
        else:
            fig = go.FigureWidget(data=list(source.data), layout=source.layout)
        fig.add_class("nsm-figure")
        self._trace_index = {tr.name: i for i, tr in enumerate(fig.data)}
        self._fig_ack_id = -1
        self._fig_unacked_since: float | None = None
        fig.observe(self._on_figure_ack, names="_js2py_traceDeltas")
        return fig

    def _on_figure_ack(self, change: dict) -> None:
        """A browser view of the figure applied trace edit ``trace_edit_id`` (or rendered)."""
        msg = change.get("new")
        if isinstance(msg, dict) and "trace_edit_id" in msg:
            ack = int(msg["trace_edit_id"])
            if ack > self._fig_ack_id:
                self._fig_ack_id = ack
                # progress: restart the clock (acks may trail the edits while a solve streams)
                pending = ack < getattr(self.figure, "_last_trace_edit_id", 0)
                self._fig_unacked_since = time.perf_counter() if pending else None

    def _note_figure_sent(self) -> None:
        """Start the clock on an edit the browser has not acknowledged yet; check the figure."""
        if self._fig_ack_id < 0:
            return  # no browser view ever rendered it (no browser, or not displayed yet)
        if self._fig_ack_id < getattr(self.figure, "_last_trace_edit_id", 0):
            if self._fig_unacked_since is None:
                self._fig_unacked_since = time.perf_counter()
        self._check_figure()

    def _check_figure(self) -> None:
        """Replace the FigureWidget if its browser model stopped applying updates.

        plotly's FigureWidget is an anywidget that imports its own copy of plotly.js; when that
        takes anywidget more than 2 s on a loaded page, the browser model drops every later
        message (the view keeps its first picture).  A fresh widget recovers.
        """
        since = self._fig_unacked_since
        if since is None or time.perf_counter() - since < FIGURE_ACK_TIMEOUT_S:
            return
        if self.figure_rebuilds >= MAX_FIGURE_REBUILDS:
            return
        self.figure_rebuilds += 1
        old = self.figure
        old.unobserve(self._on_figure_ack, names="_js2py_traceDeltas")
        new = self._new_figure(source=old)
        self.figure = new
        self._figure_box.children = (new,)
        old.close()

    def _draw_axes(self) -> None:
        meta = self.surrogate.metadata
        name = str(meta.get("output_axis_name") or "output")
        value = str(meta.get("output_name") or "value")
        with self.figure.batch_update():
            for panel in ("target", "residual"):
                self.figure.layout[rp.DASHBOARD_PANELS[panel][0]].title.text = name
            self.figure.layout[rp.DASHBOARD_PANELS["target"][1]].title.text = value

    def _reset_result_figures(self) -> None:
        self._draw_axes()
        self._draw_target()
        self._clear_prediction()
        self._draw_gap([])
        self._draw_design(None)
        self.details.value = ""
        self._render_status()

    # ------------------------------------------------------------------------------------------
    # callbacks (widget thread)
    # ------------------------------------------------------------------------------------------
