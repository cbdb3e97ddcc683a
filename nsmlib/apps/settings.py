"""Settings and small helpers shared by the apps: number formats, the row layout, the kernel's
event loop, the design table and :class:`Part` (an attribute served by one of an app's parts)."""

import html
from typing import Any

import ipywidgets as w
import numpy as np

DEFAULT_TIME_LIMIT = 20.0
#: seconds between two figure / status refreshes while solving (at most 10 per second)
REFRESH_S = 0.1
FIG_WIDTH = 1220
FIG_HEIGHT = 760
#: seconds the browser may take to apply a figure update before the figure is rebuilt
FIGURE_ACK_TIMEOUT_S = 4.0
MAX_FIGURE_REBUILDS = 3
SLIDER_WIDTH = "34px"
#: outputs drawn with markers up to this many points, as plain lines beyond
MARKERS_UP_TO = 60
RANGE_SAMPLES = 512
RANGE_SEED = 12345


def fmt(v: float | None, spec: str = ".6g") -> str:
    """``v`` formatted by ``spec``, a dash where it is missing or not finite."""
    if v is None or not np.isfinite(v):
        return "–"
    return format(float(v), spec)


def fmt_gap(gap: float | None) -> str:
    """A relative gap in per cent (two decimals), a dash where it is missing or not finite."""
    if gap is None or not np.isfinite(gap):
        return "–"
    return f"{100.0 * gap:.2f} %"


def kernel_loop() -> Any:
    """The IPython kernel's event loop (runs on the main thread), or ``None`` outside one."""
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    ip = get_ipython()
    loop = getattr(getattr(ip, "kernel", None), "io_loop", None)
    return loop if hasattr(loop, "add_callback") else None


def row_layout(**kw: Any) -> w.Layout:
    """A row of widgets: centred, wrapping onto the next line where it is too wide."""
    return w.Layout(align_items="center", flex_flow="row wrap", **kw)


def design_table(s: Any, x: Any, reference: Any = None, note: str = "") -> str:
    """A table of the design ``x`` (and a ``reference`` design) of surrogate ``s`` in its box,
    ``note`` in small print under it."""
    rows = "".join(
        f"<tr><td>{html.escape(name)}</td><td><b>{'–' if x is None else f'{x[i]:.6g}'}</b></td>"
        + ("" if reference is None else f"<td>{reference[i]:.4g}</td>")
        + f"<td>[{s.lower[i]:g}, {s.upper[i]:g}]</td></tr>"
        for i, name in enumerate(s.input_names)
    )
    ref = "" if reference is None else "<th>preset design</th>"
    return (
        "<table style='border-collapse:collapse' cellpadding='3'>"
        f"<tr><th>input</th><th>design</th>{ref}<th>box</th></tr>{rows}</table>"
        f"<div style='color:#555;margin-top:6px;font-size:90%'>{note}</div>"
    )


class Part:
    """An app's attribute served by one of its parts: ``surrogate = Part("picker",
    "surrogate")`` reads ``app.picker.surrogate`` (and writes it where ``settable``)."""

    def __init__(self, part: str, name: str, doc: str = "", settable: bool = False) -> None:
        self.part, self.name, self.settable = part, name, settable
        self.__doc__ = doc or f"``{part}.{name}``"

    def __get__(self, obj: Any, owner: Any = None) -> Any:
        return self if obj is None else getattr(getattr(obj, self.part), self.name)

    def __set__(self, obj: Any, value: Any) -> None:
        if not self.settable:
            raise AttributeError(f"{self.name} is read-only")
        setattr(getattr(obj, self.part), self.name, value)
