"""Export of a finished result from an app: JSON, CSV, a standalone HTML report, PNG.

Pressing a button builds the file in the kernel (:mod:`nsmlib.report`) and offers it as a
download link (a ``data:`` URL with the ``download`` attribute: no file is written on the
server, nothing else is served).  PNG pictures come from each figure's camera button, drawn
by the browser at the figure's size.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable
from typing import Any

import ipywidgets as w

from nsmlib.apps.settings import row_layout

#: what each export button makes: key -> (label, MIME type)
KINDS: dict[str, tuple[str, str]] = {
    "json": ("JSON", "application/json"),
    "csv": ("CSV", "text/csv"),
    "html": ("HTML report", "text/html"),
}


def data_link(filename: str, text: str, mime: str) -> str:
    """An ``<a download>`` link holding ``text`` as a base64 ``data:`` URL."""
    payload = base64.b64encode(text.encode("utf-8")).decode("ascii")
    name = html.escape(filename, quote=True)
    return (
        f"<a class='nsm-download' data-file='{name}' download='{name}' "
        f"href='data:{mime};charset=utf-8;base64,{payload}'>{html.escape(filename)}</a>"
    )


def safe_stem(name: str) -> str:
    """``name`` as a file-name stem (letters, digits, ``._-``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_")[:60] or "result"


def result_context(result: Any, surrogate: Any, title: str) -> dict[str, Any] | None:
    """What :class:`ExportBar` exports of a finished ``result`` (``None`` before one): the
    result, its own target, the surrogate and the report's ``title``."""
    if result is None or result.target is None:
        return None
    return {"result": result, "target": result.target, "surrogate": surrogate, "title": title}


class ExportBar:
    """Buttons JSON / CSV / HTML report and the links they make.

    Parameters
    ----------
    context
        ``context()`` -> ``None`` before a result, else a dict with ``result``, ``target``,
        ``surrogate`` (a :class:`~nsmlib.surrogates.Surrogate`) and optionally ``title`` and
        ``notes`` (for the report); or, for App 5, ``search`` (a
        :class:`~nsmlib.apps.robust_search.RobustSearch`) and ``surrogate``.
    """

    def __init__(self, context: Callable[[], dict[str, Any] | None]) -> None:
        self.context = context
        self.buttons: dict[str, w.Button] = {}
        for key, (label, _) in KINDS.items():
            b = w.Button(description=label, layout=w.Layout(width="120px"), disabled=True)
            b.add_class(f"nsm-export-{key}")
            b.on_click(lambda _b, k=key: self.make(k))
            self.buttons[key] = b
        self.links = w.HTML()
        self.links.add_class("nsm-export-links")
        hint = w.HTML(
            "<span style='color:#666;font-size:90%'>PNG: the camera icon above each figure</span>"
        )
        self.row = w.HBox(
            [w.HTML("<b>Export</b>&nbsp;"), *self.buttons.values(), hint, self.links],
            layout=row_layout(margin="6px 0 0 0"),
        )
        self.row.add_class("nsm-export")

    def refresh(self) -> None:
        """Enable the buttons when there is a result; drop links of an older one."""
        ready = self.context() is not None
        for b in self.buttons.values():
            b.disabled = not ready
        self.links.value = ""

    def files(self, key: str) -> dict[str, str]:
        """The files of export ``key``: ``{file name: text}`` (empty before a result)."""
        from nsmlib import report

        ctx = self.context()
        if ctx is None:
            return {}
        if "search" in ctx:
            return _search_files(key, ctx)
        res, target, s = ctx["result"], ctx["target"], ctx["surrogate"]
        names, axis = list(s.input_names), list(map(float, s.output_axis))
        stem = safe_stem(s.name)
        if key == "json":
            text = report.result_json(
                res, target, input_names=names, output_axis=axis, surrogate=s.name
            )
            return {f"{stem}-result.json": text}
        if key == "csv":
            tables = report.result_csv(res, target, input_names=names, output_axis=axis)
            return {f"{stem}-{part}.csv": text for part, text in tables.items()}
        if key == "html":
            text = report.html_report(
                res,
                target,
                title=ctx.get("title") or f"{s.name}: inverse design",
                input_names=names,
                output_axis=axis,
                lower=s.lower,
                upper=s.upper,
                surrogate=s.name,
                network=s.network,
                notes=ctx.get("notes"),
            )
            return {f"{stem}-report.html": text}
        raise ValueError(f"unknown export {key!r}; one of {list(KINDS)}")

    def make(self, key: str) -> dict[str, str]:
        """Build export ``key`` and show its download links; returns the files."""
        try:
            files = self.files(key)
        except Exception as exc:  # say so beside the buttons instead of a traceback
            self.links.value = (
                f"<span style='color:#c33'>export failed: {html.escape(str(exc))}</span>"
            )
            return {}
        mime = KINDS[key][1]
        self.links.value = " ".join(data_link(n, t, mime) for n, t in files.items())
        return files


def _search_files(key: str, ctx: dict[str, Any]) -> dict[str, str]:
    """The files of export ``key`` of a robust-design search (:mod:`nsmlib.report.robust`)."""
    from nsmlib import report

    search, s = ctx["search"], ctx["surrogate"]
    names, stem = list(s.input_names), safe_stem(s.name)
    if key == "json":
        return {f"{stem}-robust.json": report.robust_json(search, input_names=names,
                                                          surrogate=s.name)}  # fmt: skip
    if key == "csv":
        return {f"{stem}-robust.csv": report.robust_csv(search, input_names=names)}
    if key == "html":
        title = ctx.get("title") or f"{s.name}: robust designs (eps {search.eps:g})"
        text = report.robust_report(search, title=title, input_names=names, surrogate=s.name)
        return {f"{stem}-robust-report.html": text}
    raise ValueError(f"unknown export {key!r}; one of {list(KINDS)}")
