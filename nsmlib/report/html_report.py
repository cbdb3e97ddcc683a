"""A standalone HTML report of an inversion: the certificate, three figures, the design table.

:func:`html_report` returns one HTML page that opens offline: plotly.js is inlined once (in the
first figure), every other figure reuses it, and the page loads no external resource (no CDN, no
font, no stylesheet link).  The figures are the ones of :mod:`nsmlib.plots`:

* target vs the re-simulated prediction :math:`F(x)`
  (:func:`~nsmlib.plots.results.target_vs_prediction`);
* the incumbent and the dual bound against time (:func:`~nsmlib.plots.gap.gap_trace`), when the
  solve recorded a trace;
* the design over its box :math:`[\\ell, u]` (:func:`~nsmlib.plots.design.design_bars`).

Every text that comes from the caller (title, names, messages, notes) is escaped with
:func:`html.escape`.  plotly is imported only when a report is built, so importing
:mod:`nsmlib.report` (and the command line) stays light.

Examples
--------
>>> from nsmlib import invert, surrogates
>>> from nsmlib.report import html_report, write_report
>>> s = surrogates.load("demo-peaks-2")
>>> t = s.network.forward([0.3, 0.7])
>>> res = invert(s.network, t, s.lower, s.upper)  # doctest: +SKIP
>>> page = html_report(res, t, surrogate=s, network=s.network)  # doctest: +SKIP
>>> write_report("report.html", page)  # doctest: +SKIP
"""

from __future__ import annotations

import datetime as _dt
import os
from collections.abc import Sequence
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from nsmlib.errors import InputError
from nsmlib.report.exports import box_vector, context, version

__all__ = ["STATUS_WORDS", "check_report_path", "html_report", "write_report"]

#: result status -> what it means, in plain words (the certificate table's first row)
STATUS_WORDS: dict[str, str] = {
    "optimal": "certified optimal: no design in the box does better than the bound "
    "(within the gap tolerance)",
    "time_limit": "time limit reached: the design is the best found, not certified; the bound "
    "says how much better any design could be",
    "interrupted": "stopped before the end: the design is the best found, not certified",
    "infeasible": "the design constraints admit no design",
    "error": "the solve failed",
}

PLOTLY_CONFIG = {"displaylogo": False, "responsive": True}
"""plotly's figure options in the report (no logo: it links to plotly.com)."""

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1100px; color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ddd; padding: 0.3em 0.7em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.status-optimal { color: #2ca02c; font-weight: bold; }
.status-other { color: #d62728; font-weight: bold; }
.note { background: #fff8e1; border-left: 4px solid #ffb300; padding: 0.5em 1em; }
footer { margin-top: 2.5em; color: #777; font-size: 0.85em; border-top: 1px solid #ddd;
         padding-top: 0.5em; }
"""


# --------------------------------------------------------------------------------------------
# text pieces
# --------------------------------------------------------------------------------------------


def format_number(v: Any, spec: str = ".6g") -> str:
    """A number as text; an en dash for a missing or non-finite one."""
    if v is None:
        return "–"
    f = float(v)
    return format(f, spec) if np.isfinite(f) else "–"


def gap_text(gap: Any) -> str:
    """A relative gap as a percentage; an en dash for a missing or non-finite one."""
    if gap is None or not np.isfinite(gap):
        return "–"
    return f"{100 * float(gap):.4g} %"


def html_table(header: Sequence[str], body: Sequence[Sequence[Any]], numeric_from: int = 1) -> str:
    """An HTML table; every cell escaped, cells from column ``numeric_from`` right-aligned."""
    head = "".join(f"<th>{escape(str(h))}</th>" for h in header)
    lines = []
    for row in body:
        cells = "".join(
            f'<td class="num">{escape(str(v))}</td>'
            if j >= numeric_from
            else f"<td>{escape(str(v))}</td>"
            for j, v in enumerate(row)
        )
        lines.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(lines)}</tbody></table>"


def _certificate(result: Any, surrogate: str | None) -> str:
    status = str(result.status)
    words = STATUS_WORDS.get(status, status.replace("_", " "))
    css = "status-optimal" if status == "optimal" else "status-other"
    unstable = [int(u) for u in result.unstable]
    per_layer = ", ".join(map(str, unstable)) if unstable else "–"
    timings = (
        "; ".join(f"{k} {format_number(v, '.3g')} s" for k, v in result.timings.items()) or "–"
    )
    rows = [
        ("objective ‖F(x) − t‖₁", format_number(result.objective)),
        ("bound (no design does better)", format_number(result.bound)),
        ("gap", gap_text(result.gap)),
        ("binary variables", str(int(result.binaries))),
        ("unstable ReLUs per hidden layer", f"{per_layer} ({sum(unstable)} in all)"),
        ("method", str(result.method)),
        ("bound method", str(result.bounds_method)),
        ("branch-and-bound nodes", str(int(result.nodes))),
        ("forward error |y − F(x)|", format_number(result.forward_error, ".3g")),
        ("wall time", f"{format_number(result.seconds, '.3g')} s"),
        ("timings", timings),
    ]
    if surrogate:
        rows.insert(0, ("surrogate", surrogate))
    if result.selected is not None:
        rows.append(("selected inputs", ", ".join(map(str, result.selected))))
    if result.message:
        rows.append(("message", str(result.message)))
    body = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in rows)
    head = (
        f'<tr><th>status</th><td><span class="{css}">{escape(status)}</span>: '
        f"{escape(words)}</td></tr>"
    )
    return f'<table class="certificate">{head}{body}</table>'


def _design_table(c: dict, lo: np.ndarray | None, hi: np.ndarray | None, units: Any) -> str:
    x, names = c["x"], c["names"]
    m = 0 if x is None else x.shape[0]
    header = ["input", *(["unit"] if units else [])]
    header += [*(["lower", "upper"] if lo is not None and hi is not None else [])]
    header += ["value"] if m == 1 else [f"value (target {r + 1})" for r in range(m)]
    body = []
    for i, n in enumerate(names):
        row: list[Any] = [n, *([units[i]] if units else [])]
        if lo is not None and hi is not None:
            row += [format_number(lo[i]), format_number(hi[i])]
        row += [format_number(x[r, i]) for r in range(m)]
        body.append(row)
    return html_table(header, body, numeric_from=2 if units else 1)


def _prediction_table(c: dict) -> str:
    t, p, res, axis = c["target"], c["prediction"], c["residual"], c["axis"]
    m = max((a.shape[0] for a in (t, p) if a is not None), default=0)
    several = m > 1
    body = []
    for r in range(m):
        for k, a in enumerate(axis):
            cells = [format_number(mat[r, k]) if mat is not None else "–" for mat in (t, p, res)]
            body.append([*([r + 1] if several else []), format_number(a), *cells])
    header = [*(["target #"] if several else []), "axis", "target", "prediction F(x)", "residual"]
    return html_table(header, body, numeric_from=0)


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


def _figures(
    result: Any, c: dict, lo: Any, hi: Any, axis_name: str, value_name: str
) -> list[tuple[str, Any]]:
    """``(section heading, plotly figure)`` pairs, in page order."""
    from nsmlib.plots.design import design_bars
    from nsmlib.plots.gap import gap_trace
    from nsmlib.plots.results import target_vs_prediction

    t, p, x = c["target"], c["prediction"], c["x"]
    m = max((a.shape[0] for a in (t, p, x) if a is not None), default=0)
    label = (lambda r: f" (target {r + 1} of {m})") if m > 1 else (lambda r: "")
    out: list[tuple[str, Any]] = []
    for r in range(m if (t is not None or p is not None) else 0):
        fig = target_vs_prediction(
            None,
            c["axis"],
            target=None if t is None else t[min(r, len(t) - 1)],
            prediction=None if p is None else p[r],
            axis_name=axis_name,
            value_name=value_name,
            title=None,
        )
        out.append((f"Target vs re-simulated prediction{label(r)}", fig))
    if result.trace:
        out.append(("Incumbent and bound over time", gap_trace(result.trace)))
    for r in range(0 if x is None else x.shape[0]):
        lower = x[r] if lo is None else lo
        upper = x[r] if hi is None else hi
        fig = design_bars(x[r], lower, upper, c["names"], title=None)
        out.append((f"Design in its box{label(r)}", fig))
    return out


def figure_divs(figures: list[tuple[str, Any]]) -> list[tuple[str, str]]:
    """Each figure as a ``<div>``; plotly.js inlined in the first one only."""
    import plotly.io as pio

    return [
        (
            heading,
            pio.to_html(
                fig,
                include_plotlyjs=i == 0,
                full_html=False,
                config=PLOTLY_CONFIG,
                default_width="100%",
                div_id=f"nsmlib-figure-{i}",
            ),
        )
        for i, (heading, fig) in enumerate(figures)
    ]


# --------------------------------------------------------------------------------------------
# the page
# --------------------------------------------------------------------------------------------


def html_report(
    result: Any,
    target: Any,
    *,
    title: str = "",
    input_names: Sequence[str] | None = None,
    output_axis: Any = None,
    lower: Any = None,
    upper: Any = None,
    surrogate: Any = None,
    network: Any = None,
    notes: str | Sequence[str] | None = None,
) -> str:
    """One standalone HTML page describing ``result``.

    Parameters
    ----------
    result
        An :class:`~nsmlib.result.InversionResult` (``x`` may be ``None``: the page says that
        no design was found).
    target
        The target :math:`t` (``None``: the result's own ``target``).
    title
        Page heading (default ``"Inversion report"``, with the surrogate's name).
    input_names, output_axis
        Names of the inputs and x values of the outputs (default: the surrogate's, else
        ``x0, x1, ...`` and ``0..K-1``).
    lower, upper
        The design box, numbers or one value per input (default: the surrogate's); without a
        box the design figure shows the values alone.
    surrogate
        A :class:`~nsmlib.surrogates.Surrogate` (names, axis, box, units) or just a name.
    network
        With it the prediction drawn is :math:`F(x)` re-simulated here
        (``network.forward(x)``); without it the result's ``prediction``.
    notes
        A paragraph, or several, shown under the heading.

    Returns
    -------
    str
        The page: certificate table (numbers with six significant digits), figures, design
        table, a collapsed prediction table, and a footer with the date and nsmlib's version.
    """
    c = context(result, target, input_names, output_axis, surrogate, network)
    sur = c["surrogate_object"]
    meta = getattr(sur, "metadata", {}) or {}
    n = len(c["names"])
    lo = box_vector(lower if lower is not None or sur is None else sur.lower, n)
    hi = box_vector(upper if upper is not None or sur is None else sur.upper, n)
    units = (
        meta.get("input_units")
        if meta.get("input_units") and len(meta["input_units"]) == n
        else None
    )
    axis_name = str(meta.get("output_axis_name") or "output")
    value_name = str(meta.get("output_name") or "value")
    heading = title or (
        f"Inversion report: {c['surrogate']}" if c["surrogate"] else "Inversion report"
    )

    parts = [f"<h1>{escape(heading)}</h1>"]
    for para in [notes] if isinstance(notes, str) else list(notes or []):
        parts.append(f"<p>{escape(str(para))}</p>")
    parts += ["<h2>Certificate</h2>", _certificate(result, c["surrogate"])]
    if c["x"] is None:
        parts.append(
            '<p class="note">No design found: '
            f"{escape(STATUS_WORDS.get(str(result.status), str(result.status)))}.</p>"
        )
    for sec, div in figure_divs(_figures(result, c, lo, hi, axis_name, value_name)):
        parts += [f"<h2>{escape(sec)}</h2>", div]
    parts.append("<h2>Design</h2>")
    if c["x"] is None:
        parts.append("<p>No design to show.</p>")
    else:
        parts.append(_design_table(c, lo, hi, units))
    if c["target"] is not None or c["prediction"] is not None:
        parts += [
            "<details><summary>Target and prediction, output by output</summary>",
            _prediction_table(c),
            "</details>",
        ]
    return page(heading, parts)


def page(heading: str, parts: Sequence[str]) -> str:
    """The standalone page around ``parts`` (HTML already escaped), with a dated footer."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    footer = f"<footer>Generated {escape(stamp)} by nsmlib {escape(version())}.</footer>"
    body = "\n".join(parts)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{escape(heading)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f"{body}\n{footer}\n</body>\n</html>\n"
    )


def check_report_path(path: str | os.PathLike) -> Path:
    """``path`` as a :class:`~pathlib.Path`, checked to be writable before any work is done.

    Raises
    ------
    InputError
        If the folder is missing or read-only, or ``path`` is a folder or a read-only file.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise InputError(f"cannot write the report {p}: it is a folder")
    if not parent.is_dir():
        raise InputError(f"cannot write the report {p}: no folder {parent}")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"cannot write the report {p}: permission denied")
    return p


def write_report(path: str | os.PathLike, html_text: str) -> Path:
    """Write ``html_text`` (UTF-8) to ``path`` and return the path.

    Raises
    ------
    InputError
        If the file cannot be written (see :func:`check_report_path`).
    """
    p = check_report_path(path)
    try:
        p.write_text(html_text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the report {p}: {exc.strerror or exc}") from exc
    return p
