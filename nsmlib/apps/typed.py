"""A slider's typed value, said when out of range (never clamped in silence).

A slider's own readout clamps a typed value in the browser, before the kernel sees it, so an
entry of ``1e9`` becomes the upper limit without a word.  :class:`TypedEntry` replaces that
readout by a text box the kernel reads: a number in range moves the slider, one out of range
moves it to the nearest limit *and says so* in :attr:`TypedEntry.message` ("1e9 is above the
upper limit 1; set to 1"), anything else is refused with a message and the value kept.
"""

from __future__ import annotations

import html
from collections.abc import Callable
from typing import Any

import ipywidgets as w


def _num(v: float) -> str:
    return format(float(v), ".6g")


def check_typed(text: str, lo: float, hi: float, integer: bool = False) -> tuple[float | None, str]:
    """The value of the typed ``text`` within ``[lo, hi]`` and the message saying what was
    done with it (``""`` for a number in range; ``None`` for no number at all).  With
    ``integer``, a value between whole numbers is rounded to the nearest and said."""
    raw = str(text).strip()
    try:
        v = float(raw)
    except ValueError:
        return None, f"{raw!r} is not a number; value kept"
    if v != v:  # NaN
        return None, f"{raw!r} is not a number; value kept"
    if integer and lo <= v <= hi and v != round(v):
        n = int(round(v))
        return float(n), f"{raw} is not a whole number; set to {n}"
    if v > hi:
        return float(hi), f"{raw} is above the upper limit {_num(hi)}; set to {_num(hi)}"
    if v < lo:
        return float(lo), f"{raw} is below the lower limit {_num(lo)}; set to {_num(lo)}"
    return v, ""


class TypedEntry:
    """A text box showing and setting ``slider``'s value; out of range values are said.

    Parameters
    ----------
    slider
        The slider (its own readout is turned off); an :class:`ipywidgets.IntSlider` takes
        whole numbers only (``fmt`` ``"d"`` shows them).
    fmt
        Format of the value shown in the box.
    width
        Width of the box (wide enough for the longest value shown, sign included).
    message
        Where the message goes (an :class:`ipywidgets.HTML`, shared by several entries; a new
        one beside the box when ``None``).
    name
        How the message names the value (e.g. ``"t[3]"``).
    on_message
        Called with each message written.
    """

    def __init__(
        self,
        slider: w.FloatSlider | w.IntSlider,
        fmt: str = ".6g",
        width: str = "64px",
        message: w.HTML | None = None,
        name: str = "",
        on_message: Callable[[str], Any] | None = None,
    ) -> None:
        self.slider, self.fmt, self.name = slider, fmt, name
        self.integer = isinstance(slider, w.IntSlider)
        slider.readout = False
        self.text = w.Text(
            value=self._format(slider.value),
            continuous_update=False,  # read on Enter or when the box loses focus
            layout=w.Layout(width=width),
        )
        self.text.add_class("nsm-typed")
        self.message = message if message is not None else w.HTML()
        self.message.add_class("nsm-typed-message")
        self.on_message = on_message
        self._busy = False
        self.text.observe(self._on_text, names="value")
        slider.observe(self._on_slider, names="value")
        w.dlink((slider, "disabled"), (self.text, "disabled"))

    def _on_slider(self, change: dict) -> None:
        if not self._busy:
            self._show(change["new"])

    def _format(self, value: float) -> str:
        return format(int(value) if self.integer else float(value), self.fmt)

    def _show(self, value: float) -> None:
        self._busy = True
        try:
            self.text.value = self._format(value)
        finally:
            self._busy = False

    def _on_text(self, change: dict) -> None:
        if self._busy:
            return
        self.type(change["new"])

    def type(self, text: str) -> str:
        """Enter ``text`` as typed into the box; returns the message (``""`` when in range)."""
        sl = self.slider
        value, msg = check_typed(text, sl.min, sl.max, integer=self.integer)
        if value is not None:
            self._busy = True
            try:
                sl.value = int(value) if self.integer else value
            finally:
                self._busy = False
        self._show(sl.value)
        prefix = f"{self.name}: " if self.name and msg else ""
        self.say(prefix + msg)
        return msg

    def say(self, msg: str) -> None:
        self.message.value = f"<span style='color:#d62728'>{html.escape(msg)}</span>" if msg else ""
        if self.on_message is not None:
            self.on_message(msg)
