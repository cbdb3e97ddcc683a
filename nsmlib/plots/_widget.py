"""Plotly figure widgets that fetch plotly's widget code once, as a file, where the workbench
server offers it.

A ``plotly.graph_objects.FigureWidget`` (an anywidget) carries its whole front-end code,
plotly.js included (5 MB), in its state: every figure of every page sends it again over the
kernel websocket, and the browser parses it out of a JSON message.  Served by ``make app`` or
``make serve`` (:mod:`nsmlib.serve`, which sets ``NSM_PLOTLY_WIDGET``), the figures carry a
three-line module instead that imports the same code from the server, once per page and then
from the browser's cache.  Anywhere else (JupyterLab, a plain voila) they are plain
FigureWidgets.
"""

from __future__ import annotations

import json
import os
from functools import cache
from typing import Any

#: the environment variable naming the URL path (from the server root) of the widget code
ENV = "NSM_PLOTLY_WIDGET"

#: the module a served figure carries: plotly's widget, imported from the server
_SHIM = """\
const cfg = document.getElementById("jupyter-config-data");
let base = "/";
try { base = JSON.parse(cfg.textContent).baseUrl || "/"; } catch (e) {}
const url = new URL(base.replace(/\\/?$/, "/") + %s, window.location.origin).href;
const widget = await import(url);
export default widget.default;
"""


def widget_class() -> type:
    """``FigureWidget``, or its served variant when ``NSM_PLOTLY_WIDGET`` names the code."""
    path = os.environ.get(ENV, "").strip().lstrip("/")
    if not path:
        import plotly.graph_objects as go

        return go.FigureWidget
    return _served_class(path)


@cache
def _served_class(path: str) -> type:
    import plotly
    import plotly.graph_objects as go

    url = f"{path}?v={plotly.__version__}"  # a new plotly is fetched anew

    class ServedFigureWidget(go.FigureWidget):
        """A FigureWidget whose front-end code is imported from the server."""

        _esm = _SHIM % json.dumps(url)

    return ServedFigureWidget


def figure_widget(*args: Any, **kwargs: Any) -> Any:
    """A figure widget (``FigureWidget(*args, **kwargs)``) of :func:`widget_class`."""
    return widget_class()(*args, **kwargs)
