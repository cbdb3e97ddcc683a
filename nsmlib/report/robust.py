r"""Reports of a robust-design search (App 5): its candidates as JSON, CSV and one HTML page.

A search ranks candidate designs :math:`\hat x` by their certified worst case within
:math:`\epsilon` (eq. 9),
:math:`W_\epsilon(\hat x) = \max_{\|x - \hat x\|_\infty \le \epsilon} \|F(x) - t\|_1`: each row
holds the nominal error, the worst case attained, the bound no perturbation exceeds, the gap and
the status (``optimal`` = certified).  The page draws them as the paper's Fig. 7
(:func:`nsmlib.plots.robustness.robust_bubbles`), plotly.js inlined once.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from html import escape
from typing import Any

import numpy as np

from nsmlib.report.exports import clean, csv_table, exact_number, version
from nsmlib.report.html_report import figure_divs, format_number, gap_text, html_table, page

__all__ = ["robust_csv", "robust_json", "robust_report"]

#: the fields of a row, in the order of the tables
FIELDS = ("index", "objective", "worst", "bound", "gap", "status", "seconds", "method")


def _names(search: Any, names: Sequence[str] | None) -> list[str]:
    n = len(search.rows[0]["design"]) if search.rows else 0
    return list(names) if names is not None and len(names) == n else [f"x{i}" for i in range(n)]


def robust_json(search: Any, *, input_names: Sequence[str] | None = None,
                surrogate: str | None = None) -> str:  # fmt: skip
    """One JSON object: the search's settings and one entry per candidate (design by name)."""
    names = _names(search, input_names)
    rows = [
        {**{k: r.get(k) for k in FIELDS}, "design": dict(zip(names, r["design"], strict=True))}
        for r in search.rows
    ]
    doc = {
        "surrogate": surrogate,
        "status": search.status,
        "eps": search.eps,
        "method": search.method,
        "time_limit": search.time_limit,
        "seconds": search.seconds,
        "search_seconds": search.search_seconds,
        "target": np.asarray(search.target, dtype=float),
        "candidates": rows,
        "nsmlib_version": version(),
    }
    return json.dumps(clean(doc), allow_nan=False)


def robust_csv(search: Any, *, input_names: Sequence[str] | None = None) -> str:
    """One CSV table: a row per candidate, its fields then its design, one column per input."""
    names = _names(search, input_names)
    body = []
    for r in search.rows:
        cells = [r.get(k) for k in FIELDS]
        body.append(
            [v if isinstance(v, str | int) or v is None else exact_number(v) for v in cells]
            + [exact_number(v) for v in r["design"]]
        )
    return csv_table([*FIELDS, *names], body)


def robust_report(search: Any, *, title: str = "", input_names: Sequence[str] | None = None,
                  surrogate: str | None = None) -> str:  # fmt: skip
    """One standalone HTML page of the search: its settings, the bubble plot, the table."""
    from nsmlib.plots.robustness import robust_bubbles

    names = _names(search, input_names)
    heading = title or f"Robust designs{': ' + surrogate if surrogate else ''}"
    certified = sum(r.get("status") == "optimal" for r in search.rows)
    settings = html_table(
        ["", ""],
        [
            ["status", search.status],
            ["eps (every input moves by up to)", format_number(search.eps)],
            ["candidates", len(search.rows)],
            ["worst cases certified", certified],
            ["method of the worst cases", search.method],
            ["time limit per worst case (s)", format_number(search.time_limit)],
            ["seconds (search / in all)", f"{search.search_seconds:.1f} / {search.seconds:.1f}"],
        ],
    )
    fig = robust_bubbles(search.rows, search.eps) if search.rows else None
    parts = [f"<h1>{escape(heading)}</h1>", "<h2>Search</h2>", settings]
    if fig is not None:
        for sec, div in figure_divs([("Candidates (the paper's Fig. 7)", fig)]):
            parts += [f"<h2>{escape(sec)}</h2>", div]
    rows = [
        [r["index"], format_number(r["objective"]), format_number(r.get("worst")),
         format_number(r.get("bound")), gap_text(r.get("gap")), r.get("status", ""),
         ", ".join(f"{n} {v:.4g}" for n, v in zip(names, r["design"], strict=True))]
        for r in search.rows
    ]  # fmt: skip
    header = ["design", "nominal error", "worst attained", "bound", "gap", "status", "inputs"]
    parts += ["<h2>Candidates</h2>", html_table(header, rows)]
    return page(heading, parts)
