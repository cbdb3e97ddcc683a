"""The lessons' run times on a busy machine: the times of the course map and the README.

Every numbered notebook runs as ``make test`` runs it (its quick mode, the exercises answered
by the hidden solutions) beside ``--load`` CPU-bound processes (default 2, as in a lab on a
2-core machine), one after another.  Prints the wall seconds of each, the slowest cells, and
writes ``results/course-<date>.md``.  Run by hand:

    .venv/bin/python benchmarks/course_times.py                 # quick, 2 busy processes
    .venv/bin/python benchmarks/course_times.py --full 03,08    # full runs of two lessons
    .venv/bin/python benchmarks/course_times.py --load 0 12     # lesson 12 on a quiet machine
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nsmlib.course.book import execute, numbered  # noqa: E402
from nsmlib.course.load import busy  # noqa: E402
from nsmlib.course.syllabus import lesson  # noqa: E402

LIMIT_S = 60.0
"""A lesson's quick run fits a lab when it takes at most this on a loaded 2-core machine."""


def run_one(path: Path, out: Path, *, quick: bool) -> tuple[float, list[tuple[float, str]]]:
    """Run one lesson; its wall seconds and its cells' (seconds, first line), slowest first."""
    wall = execute(path, out, timeout=3600.0, quick=quick, solutions=True)
    cells = []
    for cell in json.loads(out.read_text(encoding="utf-8"))["cells"]:
        d = cell.get("metadata", {}).get("papermill", {}).get("duration")
        if cell["cell_type"] == "code" and d:
            first = "".join(cell["source"]).strip().splitlines()[:1]
            cells.append((float(d), first[0][:70] if first else ""))
    return wall, sorted(cells, reverse=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("lessons", nargs="?", default="", help="lesson numbers, e.g. 08,12")
    ap.add_argument("--load", type=int, default=2, help="busy processes beside (default 2)")
    ap.add_argument("--full", action="store_true", help="the full runs, not the quick ones")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--keep", type=Path, default=None, help="keep the executed notebooks here")
    args = ap.parse_args(argv)
    wanted = {x.strip().zfill(2) for x in args.lessons.split(",") if x.strip()}
    paths = [p for p in numbered() if not wanted or p.name[:2] in wanted]
    mode = "full" if args.full else "quick"
    rows = []
    with tempfile.TemporaryDirectory() as tmp, busy(args.load):
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for path in paths:
            try:
                wall, cells = run_one(path, folder / path.name, quick=not args.full)
                status = "ok"
            except Exception as exc:  # a failing lesson is reported, the others still run
                wall, cells, status = float("nan"), [], f"failed: {type(exc).__name__}"
            row = lesson(path.name[:2])
            slow = "; ".join(f"{s:.0f} s `{c}`" for s, c in cells[:3])
            over = " (over 60 s)" if not args.full and wall > LIMIT_S else ""
            mapped = f"map: {row.quick} quick, {row.full} full" if row else "no row"
            print(f"{path.name}: {wall:6.1f} s {status}{over}  [{mapped}]")
            print(f"    slowest cells: {slow}", flush=True)
            rows.append((path.name, wall, status, slow))
    total = sum(w for _, w, _, _ in rows if w == w)
    print(f"total {total:.0f} s over {len(rows)} lessons ({mode}, {args.load} busy processes)")
    day = dt.date.today().isoformat()
    out = args.out or REPO / "benchmarks" / "results" / f"course-{mode}-{day}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        f"# The lessons' {mode} runs beside {args.load} busy processes ({day})",
        "",
        f"{os.cpu_count()} cores; as `make test` runs them (solutions on). Total {total:.0f} s.",
        "",
        "| lesson | wall s | status | slowest cells |",
        "|---|---|---|---|",
        *(f"| {n} | {w:.1f} | {s} | {c} |" for n, w, s, c in rows),
    ]
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0 if all(s == "ok" for _, _, s, _ in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
