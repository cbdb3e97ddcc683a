"""App 1's target sliders: one vertical slider per output component."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import ipywidgets as w
import numpy as np

from nsmlib.apps.settings import REFRESH_S, SLIDER_WIDTH, kernel_loop
from nsmlib.apps.typed import TypedEntry


def slider_limits(output_range: tuple[float, float]) -> tuple[float, float]:
    """The sliders' range: the output range with 15 % margins, rounded."""
    lo, hi = output_range
    span = max(hi - lo, 1e-9)
    q = 10.0 ** np.floor(np.log10(span) - 1)
    return float(np.floor((lo - 0.15 * span) / q) * q), float(np.ceil((hi + 0.15 * span) / q) * q)


class TargetSliders:
    """The target, one slider per output in :attr:`box`.

    The exact values live in :attr:`values` (a slider view may echo a value back rounded in its
    last digit); code moves the sliders with :meth:`move`.  A slider moved by hand changes its
    value, then calls ``on_edit()`` at once and ``on_draw()`` at most every
    :data:`~nsmlib.apps.settings.REFRESH_S` seconds.
    """

    def __init__(self, on_edit: Callable[[], None], on_draw: Callable[[], None]) -> None:
        self.on_edit, self.on_draw = on_edit, on_draw
        self.loop = kernel_loop()
        self.sliders: list[w.FloatSlider] = []
        self.values = np.zeros(0)
        self._output_range = (0.0, 1.0)
        self._last_draw = 0.0
        self._draw_pending = False
        self.box = w.HBox(
            layout=w.Layout(
                flex_flow="row nowrap",  # one row; many outputs scroll sideways
                overflow="auto hidden",
                padding="4px 0 0 0",
                border="1px solid #e0e0e0",
                width="fit-content",
                max_width="100%",
                min_height="200px",
            )
        )
        self.box.add_class("nsm-sliders")
        #: what became of a value typed out of range (under the sliders)
        self.message = w.HTML()
        self.message.add_class("nsm-typed-message")
        self.entries: list[TypedEntry] = []

    def build(self, values: np.ndarray, surrogate: Any, axis: np.ndarray, rng: tuple) -> None:
        """New sliders, born at ``values`` (a view may echo its first value back, and an echo
        of a placeholder would read as an edit); ``rng``: the surrogate's output range."""
        for s in self.sliders:
            s.unobserve(self._on_change, names="value")
            s.close()
        for e in self.entries:
            e.text.close()
        self.values = np.asarray(values, dtype=np.float64).reshape(-1).copy()
        self._output_range = rng
        vmin, vmax = self._limits(self.values)
        lo, hi = rng
        fmt = f".{max(2, 1 - int(np.floor(np.log10(max(hi - lo, 1e-9)))))}f"
        axis_name = surrogate.metadata.get("output_axis_name", "output")
        self.sliders, self.entries = [], []
        self.message.value = ""
        digits = int(fmt[1:-1])
        lo_int = max(abs(vmin), abs(vmax), 1.0)
        chars = digits + 2 + int(np.floor(np.log10(lo_int))) + 1  # sign, integer part, point
        entry_width = f"{8 * chars + 14}px"  # the widest value shown, never clipped
        for i, (a, v) in enumerate(zip(axis, self.values, strict=True)):
            sl = w.FloatSlider(
                value=float(v),
                min=vmin,
                max=vmax,
                step=None,  # any value: a preset's exact values must not be rounded
                orientation="vertical",
                readout=False,  # a typed value goes through the box under it (said if clamped)
                readout_format=fmt,
                continuous_update=True,
                description=str(i),
                tooltip=f"t[{i}] at {axis_name} {a:.4g}",
                layout=w.Layout(width=SLIDER_WIDTH, height="150px"),
            )
            sl.add_class("nsm-target-slider")
            sl.observe(self._on_change, names="value")
            self.sliders.append(sl)
            self.entries.append(
                TypedEntry(sl, fmt=fmt, width=entry_width, message=self.message, name=f"t[{i}]")
            )
        self.box.children = tuple(
            w.VBox([sl, e.text], layout=w.Layout(align_items="center", margin="0 1px"))
            for sl, e in zip(self.sliders, self.entries, strict=True)
        )

    def _limits(self, values: np.ndarray) -> tuple[float, float]:
        vmin, vmax = slider_limits(self._output_range)
        return min(vmin, float(np.min(values))), max(vmax, float(np.max(values)))

    def move(self, values: np.ndarray) -> None:
        """Move the sliders to ``values`` (their range widens to hold them); no edit."""
        self.values = np.array(values, dtype=np.float64)
        lo, hi = self._limits(self.values)
        for sl, v in zip(self.sliders, self.values, strict=True):
            if lo < sl.min or hi > sl.max:
                sl.min, sl.max = min(sl.min, lo), max(sl.max, hi)
            sl.value = float(v)  # its observer finds the value it holds: no edit

    def _on_change(self, change: dict) -> None:
        slider = change["owner"]
        try:
            i = self.sliders.index(slider)
        except ValueError:  # a slider of a previous surrogate
            return
        new = float(change["new"])
        if abs(new - self.values[i]) <= 1e-9 * max(1.0, abs(slider.max - slider.min)):
            return  # code moving it, or a view echoing the value in float round-off
        self.values[i] = new
        self.on_edit()
        self._schedule_draw()

    def _schedule_draw(self) -> None:
        """Call ``on_draw`` now, or once :data:`REFRESH_S` after the last call."""
        now = time.perf_counter()
        wait = self._last_draw + REFRESH_S - now
        if self.loop is None or wait <= 0:
            self._last_draw = now
            self.on_draw()
        elif not self._draw_pending:
            self._draw_pending = True
            self.loop.call_later(wait, self._deferred_draw)

    def _deferred_draw(self) -> None:
        self._draw_pending = False
        self._last_draw = time.perf_counter()
        self.on_draw()
