"""What the server adds to voila's routes and pages: plotly's widget code as a file, template
files that answer 404 (not 500) to a malformed path, pages that load nothing from outside the
server, and an access log without the token."""

from __future__ import annotations

import os
import re
from collections.abc import AsyncIterator
from typing import Any

from .redact import install_log_scrubber, log_request

#: where the server offers plotly's widget code (from the server root); the kernels learn it
#: from ``NSM_PLOTLY_WIDGET`` (:mod:`nsmlib.plots._widget`)
PLOTLY_WIDGET_PATH = "nsm/static/widgetbundle.js"
#: JupyterLab extensions the pages do not load
EXTENSION_DENYLIST = ["jupyterlab-plotly"]
#: seconds a browser may keep it (the URL carries plotly's version)
PLOTLY_WIDGET_CACHE_S = 7 * 24 * 3600

#: ``/voila/templates/<template>/static/<file>``, the only form voila's handler can serve
TEMPLATE_FILE = re.compile(r"[A-Za-z0-9_-]+/static/[^?#]+")

#: a stylesheet or script the page would fetch from another host: voila's ``lab`` template
#: (``share/jupyter/voila/templates/lab/index.html.j2``) links Font Awesome 5 from
#: cdn.jsdelivr.net, its tree and error pages (``templates/base/page.html``) Font Awesome 4.
#: The pages need neither: voila's own bundle carries Font Awesome Free 5.15.4 (its CSS in
#: ``templates/base/static/1807.voila.js``, its fonts served from ``/voila/static/``), which is
#: why the icons showed offline.
EXTERNAL_ASSET = re.compile(
    r"<link\b[^>]*\bhref=\"(?:https?:)?//[^\"]*\"[^>]*>\s*"
    r"|<script\b[^>]*\bsrc=\"(?:https?:)?//[^\"]*\"[^>]*>\s*</script>\s*",
    re.IGNORECASE,
)


def plotly_widget_file() -> str:
    """The path of plotly's widget bundle (``package_data/widgetbundle.js``)."""
    import plotly

    return os.path.join(os.path.dirname(plotly.__file__), "package_data", "widgetbundle.js")


def strip_external_assets(html: str) -> str:
    """``html`` without its ``<link href=//...>`` and ``<script src=//...>`` tags to other
    hosts (:data:`EXTERNAL_ASSET`)."""
    if "//" not in html:
        return html
    return EXTERNAL_ASSET.sub("", html)


def _plotly_route(voila_app: Any) -> tuple:
    from jupyter_server.utils import url_path_join
    from tornado import web

    folder, name = os.path.split(plotly_widget_file())

    class PlotlyWidgetHandler(web.StaticFileHandler):
        def get_cache_time(self, path, modified, mime_type):  # noqa: ANN001, ANN201
            return PLOTLY_WIDGET_CACHE_S

        def set_extra_headers(self, path):  # noqa: ANN001, ANN201
            self.set_header("Content-Type", "text/javascript; charset=utf-8")

    route = url_path_join(voila_app.server_url, PLOTLY_WIDGET_PATH.replace(name, f"({name})"))
    return (route.replace(".js)", r"\.js)"), PlotlyWidgetHandler, {"path": folder})


def _template_file_handler() -> type:
    """voila's ``TemplateStaticFileHandler`` answering 404 to what it cannot serve: its
    ``parse_url_path`` asserts the ``<template>/static/<file>`` form (``ValueError`` or
    ``AssertionError``, a 500 and a traceback in the log, for anything else)."""
    from tornado import web
    from voila.static_file_handler import TemplateStaticFileHandler

    class TemplateFileHandler(TemplateStaticFileHandler):
        async def get(self, path: str, include_body: bool = True) -> None:  # noqa: D102
            if not TEMPLATE_FILE.fullmatch(path or ""):
                raise web.HTTPError(404)
            try:
                await super().get(path, include_body=include_body)
            except (ValueError, AssertionError) as exc:
                raise web.HTTPError(404) from exc

    return TemplateFileHandler


def install_server_hooks(plotly_route: bool = True) -> None:
    """Patch voila's application once (idempotent; ``plotly_route`` may be turned on or off
    on each call, before the server starts):

    - ``Voila.init_handlers``: serve plotly's widget bundle at :data:`PLOTLY_WIDGET_PATH`
      (that file only; when ``plotly_route``), ``/voila/templates/...`` answers 404 to a
      malformed path, the access log goes through :func:`nsmlib.serve.redact.log_request`
      and the log handlers through :class:`nsmlib.serve.redact.ScrubFilter`;
    - ``VoilaHandler.get_generator`` and ``BaseVoilaHandler.render_template``: every page
      (apps, the preheated pool's, the tree, error pages) without stylesheets or scripts from
      other hosts (:func:`strip_external_assets`): voila's templates link Font Awesome from
      cdn.jsdelivr.net (``templates/lab/index.html.j2``, ``templates/base/page.html``).

    Without the widget route every ``FigureWidget`` of every page carries the 5 MB bundle in
    its widget state, sent over the kernel websocket and parsed from JSON before the page
    shows; with it the page imports the file once and the browser caches it (measured in
    ``benchmarks/results/serve-*.md``).
    """
    from voila.app import Voila
    from voila.handler import BaseVoilaHandler, VoilaHandler
    from voila.static_file_handler import TemplateStaticFileHandler

    Voila._nsm_plotly_route = plotly_route
    if getattr(Voila, "_nsm_hooked", False):
        return
    plain_handlers = Voila.init_handlers
    template_handler = _template_file_handler()

    def init_handlers(self):  # noqa: ANN001, ANN202
        handlers = [
            (h[0], template_handler, *h[2:]) if h[1] is TemplateStaticFileHandler else h
            for h in plain_handlers(self)
        ]
        if getattr(Voila, "_nsm_plotly_route", False):
            handlers.insert(0, _plotly_route(self))
        app = getattr(self, "app", None)  # the tornado application, made just before
        if app is not None:
            app.settings["log_function"] = log_request
        install_log_scrubber()
        return handlers

    plain_generator = VoilaHandler.get_generator

    async def get_generator(self, path=None) -> AsyncIterator[str]:  # noqa: ANN001
        async for html in plain_generator(self, path=path):
            yield strip_external_assets(html) if isinstance(html, str) else html

    plain_render = BaseVoilaHandler.render_template

    def render_template(self, name, **ns):  # noqa: ANN001, ANN202
        html = plain_render(self, name, **ns)
        return strip_external_assets(html) if isinstance(html, str) else html

    Voila.init_handlers = init_handlers
    VoilaHandler.get_generator = get_generator
    BaseVoilaHandler.render_template = render_template
    Voila._nsm_hooked = True
