"""The course as a static site: ``python -m nsmlib.course.book`` (``make book``).

Every numbered notebook under ``notebooks/`` is executed in its quick mode, as a student first
meets it (``QUICK = True``, ``SOLUTIONS = False``: the exercises untried), and converted to one
HTML page with nbconvert.  The hidden solution cells (tagged ``solution``) and papermill's
injected parameters are left out of the pages; plotly figures become static plotly divs that
share one ``plotly.min.js`` beside the pages, and formulas are typeset by the MathJax copied
beside them (from the ``jupyter-server-mathjax`` package), so the site opens from a folder or
any web server with no Jupyter and no network.  ``index.html`` is the course map
(:data:`nsmlib.course.syllabus.SYLLABUS`): every lesson with its introduction, what it teaches,
what it needs, its app and its run times.

The book is built whatever happens: a lesson that fails becomes a page that shows the failing
cell and its error, ``index.html`` is always written and marks it, and :func:`main` exits
non-zero only at the end, after a summary of the lessons that failed.
"""

from __future__ import annotations

import argparse
import contextlib
import html
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
HIDDEN_TAGS = ("solution", "injected-parameters")
#: the first cell of a lesson that failed while the book was built
FAILURE_TAG = "nsm-book-failure"
#: MathJax 2, copied beside the pages by :func:`copy_assets`
MATHJAX_URL = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"
#: the package ships only the STIX-Web fonts (as Jupyter's classic notebook configures them)
MATHJAX_FONTS = (
    '<script type="text/x-mathjax-config">MathJax.Hub.Config({"HTML-CSS": {availableFonts: [],'
    ' preferredFont: null, webFont: "STIX-Web", imageFont: null}});</script>'
)
PLOTLY_MIME = "application/vnd.plotly.v1+json"


def numbered(folder: Path = NOTEBOOKS) -> list[Path]:
    """The course's notebooks, in order (``NN-name.ipynb``)."""
    return sorted(p for p in folder.glob("*.ipynb") if re.match(r"\d\d-", p.name))


@contextlib.contextmanager
def _kernel_env(require_answers: bool = False):
    """The environment the kernel inherits: this checkout's nsmlib first, answers required or
    not; the caller's environment is restored afterwards."""
    saved = dict(os.environ)
    paths = [str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]
    os.environ["PYTHONPATH"] = os.pathsep.join(paths)
    os.environ.setdefault("MPLBACKEND", "Agg")
    os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")
    os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    if require_answers:
        os.environ["NSM_REQUIRE_ANSWERS"] = "1"
    else:
        os.environ.pop("NSM_REQUIRE_ANSWERS", None)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def execute(
    notebook: Path,
    out: Path,
    *,
    timeout: float = 600.0,
    quick: bool = True,
    solutions: bool = False,
) -> float:
    """Run ``notebook`` (in quick mode, with the exercises untried, by default); return the
    seconds it took.  With ``solutions`` the hidden solutions answer the exercises and every
    exercise must be answered, as ``make test`` runs it.

    A failing cell raises papermill's error after the executed notebook, with the error in
    the cell's output, is written to ``out``."""
    import papermill as pm

    t0 = time.perf_counter()
    with _kernel_env(require_answers=solutions):
        pm.execute_notebook(
            str(notebook),
            str(out),
            parameters={"QUICK": quick, "SOLUTIONS": solutions},
            kernel_name="python3",
            cwd=str(notebook.parent),
            execution_timeout=int(timeout),
            progress_bar=False,
            log_output=False,
        )
    return time.perf_counter() - t0


def _failure_of(exc: BaseException) -> str:
    """One line on why a lesson failed (papermill's error names the exception and its text)."""
    name = getattr(exc, "ename", None) or exc.__class__.__name__
    value = getattr(exc, "evalue", None) or str(exc)
    line = f"{name}: {value}".strip().splitlines()
    return line[0][:300] if line else name


def _failed_notebook(source: Path, executed: Path, failure: str) -> dict:
    """The notebook to show for a lesson that failed: what ran, or the unexecuted one, with a
    first cell that says what failed (papermill's own banner marks the failing cell)."""
    nb = None
    if executed.is_file():
        with contextlib.suppress(ValueError, OSError):
            nb = json.loads(executed.read_text(encoding="utf-8"))
    if nb is None:
        nb = json.loads(source.read_text(encoding="utf-8"))
    note = {
        "cell_type": "markdown",
        "id": "nsm-book-failure",
        "metadata": {"tags": [FAILURE_TAG]},
        "source": [
            "<div style='border:2px solid #c0392b;padding:.6em;color:#c0392b'>"
            "<b>This lesson failed while the book was built.</b> "
            f"{html.escape(failure)}. The cells below show what ran, the failing one with its "
            "error.</div>"
        ],
    }
    nb["cells"].insert(0, note)
    return nb


def _plotly_to_html(nb: dict) -> int:
    """Replace plotly's JSON outputs by static divs (plotly.js comes once per page); count."""
    import plotly.io as pio

    count = 0
    for cell in nb["cells"]:
        for o in cell.get("outputs", []):
            data = o.get("data", {})
            if PLOTLY_MIME in data:
                fig = pio.from_json(json.dumps(data.pop(PLOTLY_MIME)), skip_invalid=True)
                data["text/html"] = pio.to_html(fig, include_plotlyjs=False, full_html=False)
                count += 1
    return count


_SKIP_TAGS = (FAILURE_TAG, "papermill-error-cell-tag")
#: display math first, then inline math: spans markdown must not touch
_MATH = re.compile(r"\$\$.+?\$\$|\\\[.+?\\\]|\$[^$\n]+?\$", re.S)


def _title_and_intro(nb: dict) -> tuple[str, str]:
    """The lesson's title and its introduction: the rest of its first markdown cell, whole."""
    for cell in nb["cells"]:
        tags = cell.get("metadata", {}).get("tags", [])
        if cell["cell_type"] == "markdown" and not set(tags) & set(_SKIP_TAGS):
            text = "".join(cell["source"]).strip().splitlines()
            title = text[0].lstrip("# ").strip() if text else ""
            return title, "\n".join(text[1:]).strip()
    return "", ""


def markdown_html(text: str) -> str:
    """Markdown as HTML, its formulas kept verbatim for MathJax (markdown would read the
    ``_`` and ``*`` of ``$a_i * b_j$`` as emphasis)."""
    import mistune

    spans: list[str] = []

    def keep(m: re.Match) -> str:
        spans.append(m.group(0))
        return f"NSMMATH{len(spans) - 1}X"

    body = mistune.html(_MATH.sub(keep, text))
    return re.sub(r"NSMMATH(\d+)X", lambda m: html.escape(spans[int(m.group(1))]), body)


def _mathjax_script(url: str) -> str:
    """What nbconvert's template puts in a page's head for MathJax 2, loaded from ``url``."""
    from nbconvert.exporters import HTMLExporter

    return MATHJAX_FONTS + (
        HTMLExporter(template_name="lab", mathjax_url=url)
        .environment.from_string("{% from 'mathjax.html.j2' import mathjax %}{{ mathjax(url) }}")
        .render(url=url)
    )


def page(executed: dict) -> tuple[str, int]:
    """One executed notebook as a standalone HTML page (no solution cells); figures counted."""
    import nbformat
    from nbconvert import HTMLExporter
    from nbconvert.preprocessors import TagRemovePreprocessor

    nb = json.loads(json.dumps(executed))
    figures = _plotly_to_html(nb)
    node = nbformat.reads(json.dumps(nb), as_version=4)
    exporter = HTMLExporter(template_name="lab", mathjax_url=MATHJAX_URL)
    exporter.register_preprocessor(
        TagRemovePreprocessor(remove_cell_tags=set(HIDDEN_TAGS), enabled=True), enabled=True
    )
    body, _ = exporter.from_notebook_node(node)
    # require.js (for widgets, which the pages do not have) would capture plotly.js as an AMD
    # module; plotly.js then comes once, from beside the page
    body = re.sub(r"<script[^>]*require\.min\.js[^>]*></script>", "", body)
    script = '<script src="plotly.min.js" charset="utf-8"></script>'
    body = body.replace("</head>", f"{script}\n</head>", 1)
    body = body.replace("<!-- Load mathjax -->", f"{MATHJAX_FONTS}\n<!-- Load mathjax -->", 1)
    return body, figures


def index(lessons: list[dict]) -> str:
    """The course map: per lesson its introduction (markdown), what it teaches and needs, its
    app, its run times (the course's measured quick and full runs, and this build's quick run)
    and the student time."""
    from nsmlib.course.syllabus import lesson as syllabus_row

    rows = []
    for x in lessons:
        row = syllabus_row(x["number"])
        failed = x.get("failed")
        ran = "failed" if failed else x["seconds"]
        learn, needs, app, quick, full, student = (
            (row.learn, row.needs, row.app, row.quick, row.full, row.student) if row else ("",) * 6
        )
        status = (
            f"<p class='failed'>This lesson failed in this build: {html.escape(failed)}</p>"
            if failed
            else ""
        )
        rows.append(
            f"<tr><td>{html.escape(x['number'])}</td>"
            f"<td><a href='{html.escape(x['page'])}'>{html.escape(x['title'])}</a></td>"
            f"<td>{html.escape(learn)}</td><td>{html.escape(needs)}</td>"
            f"<td>{html.escape(app)}</td><td>{html.escape(quick)}</td>"
            f"<td>{html.escape(full)}</td><td>{html.escape(student)}</td>"
            f"<td>{html.escape(str(ran))}</td></tr>"
            f"<tr class='intro'><td></td><td colspan='8'>{status}"
            f"<details><summary>Introduction</summary>{markdown_html(x['intro'])}</details>"
            "</td></tr>"
        )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>MINID Workbench: the course"
        "</title><style>body{font-family:sans-serif;max-width:78em;margin:2em auto}"
        "td{vertical-align:top;padding:.3em .6em}th{text-align:left}"
        "tr.intro td{border-bottom:1px solid #ddd;font-size:.95em}"
        ".failed{color:#c0392b;font-weight:bold}</style>"
        f"{_mathjax_script(MATHJAX_URL)}</head><body><h1>MINID Workbench: the course</h1>"
        "<p>Mixed-integer neural inverse design (Ansari, Seidel, Babaei, ACM TOG 2022), one "
        "lesson per page, executed in quick mode. The exercises are left for you: open the "
        "notebooks in Jupyter (<code>make lab</code>) to try them. Run times: a 2-core "
        "machine, one solver thread; the quick run beside two CPU-bound processes (a class "
        "server in a lab), the full run on the quiet machine. Student time: an estimate of "
        "reading, running and trying the exercises.</p>"
        "<p><a href='../docs/index.html'>The API reference</a> (<code>make docs</code>).</p>"
        "<table><thead><tr><th>#</th><th>lesson</th><th>you learn</th><th>needs</th>"
        "<th>app</th><th>quick run, busy</th><th>full run</th><th>student</th>"
        "<th>this build, quick (s)</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table></body></html>"
    )


def copy_assets(out: Path) -> None:
    """plotly.js and MathJax beside the pages: the site needs no network."""
    import shutil

    import jupyter_server_mathjax
    import plotly

    bundle = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    (out / "plotly.min.js").write_bytes(bundle.read_bytes())
    mathjax = Path(jupyter_server_mathjax.__file__).parent / "static"
    shutil.copytree(mathjax, out / "mathjax", dirs_exist_ok=True)


def build(
    out: Path,
    notebooks: list[Path] | None = None,
    *,
    execute_notebooks: bool = True,
    timeout: float = 600.0,
    log=print,
) -> list[dict]:
    """Build the site into ``out``; return one record per lesson (``failed``: why it failed,
    or ``None``).

    With ``execute_notebooks=False`` the pages show the committed notebooks unexecuted (a fast
    preview of the text and code).  A lesson that fails still gets its page, showing the
    failing cell and its error; ``index.html`` is always written.
    """
    notebooks = numbered() if notebooks is None else notebooks
    out.mkdir(parents=True, exist_ok=True)
    copy_assets(out)
    lessons = []
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm comes with the project's dependencies
        tqdm = None
    it = tqdm(notebooks, desc="book", unit="lesson") if tqdm else notebooks
    with tempfile.TemporaryDirectory(prefix="nsm-book-") as tmp:
        for nb_path in it:
            seconds, failed = None, None
            if execute_notebooks:
                target = Path(tmp) / nb_path.name
                t0 = time.perf_counter()
                try:
                    seconds = round(execute(nb_path, target, timeout=timeout), 1)
                    nb = json.loads(target.read_text(encoding="utf-8"))
                except Exception as exc:  # the lesson's own failure: shown, never fatal
                    failed = _failure_of(exc)
                    seconds = round(time.perf_counter() - t0, 1)
                    nb = _failed_notebook(nb_path, target, failed)
            else:
                nb = json.loads(nb_path.read_text(encoding="utf-8"))
            body, figures = page(nb)
            name = nb_path.with_suffix(".html").name
            (out / name).write_text(body, encoding="utf-8")
            title, intro = _title_and_intro(nb)
            lessons.append({"number": nb_path.name[:2], "page": name, "title": title,
                            "intro": intro, "seconds": seconds if seconds is not None else "-",
                            "figures": figures, "failed": failed})  # fmt: skip
            done = f", {seconds} s" if seconds is not None else ""
            log(f"{name}: {'FAILED (' + failed + ')' if failed else f'{figures} figures'}{done}")
            # the map so far, so that a stopped build still has one
            (out / "index.html").write_text(index(lessons), encoding="utf-8")
    (out / "index.html").write_text(index(lessons), encoding="utf-8")
    return lessons


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nsmlib.course.book", description=__doc__)
    ap.add_argument("--out", type=Path, default=REPO / "build" / "book", help="site folder")
    ap.add_argument("notebooks", nargs="*", type=Path, help="notebooks (default: all numbered)")
    ap.add_argument("--no-execute", action="store_true", help="convert without running")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per cell")
    args = ap.parse_args(argv)
    missing = [str(p) for p in args.notebooks if not p.is_file()]
    if missing:
        print(f"no such notebook: {', '.join(missing)}", file=sys.stderr)
        return 2
    lessons = build(
        args.out,
        [p.resolve() for p in args.notebooks] or None,
        execute_notebooks=not args.no_execute,
        timeout=args.timeout,
    )
    failed = [x for x in lessons if x["failed"]]
    print(f"{len(lessons)} lessons in {args.out / 'index.html'}, {len(failed)} failed")
    for x in failed:
        print(f"  {x['page']}: {x['failed']}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
