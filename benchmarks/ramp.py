"""The paper's gray ramp on ``spectral-4ink`` as one ``nsmlib batch`` per worker count (by hand).

The paper (section 4.1) separates a 901-level perfect gray ramp with Gurobi on up to 30 cores,
about 256 s per target (some 64 hours).  This writes the ramp's targets to a ``.npy`` file and
runs ``nsmlib batch`` on it, once for each ``--workers`` count (a fresh ``LocalCluster`` of that
many single-threaded workers each time, so the counts are measured in the same run), and reports
the wall time, the speed-up over the first count, the certified count and the per-target seconds
into ``benchmarks/results/ramp-<date>.md``.

    python benchmarks/ramp.py --workers 1,2               # all 901 levels, 1 then 2 workers
    python benchmarks/ramp.py --stride 10 --workers 2     # every 10th level
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nsmlib.physics.halftone import gray_ramp
from nsmlib.surrogates import load

HERE = Path(__file__).resolve().parent


def run_batch(name, targets_file, out, workers, time_limit, method, lower, upper) -> float:
    """One ``nsmlib batch`` on a fresh local cluster; returns its wall seconds."""
    cmd = [sys.executable, "-m", "nsmlib", "batch", name, "--targets", str(targets_file),
           "--out", str(out), "--workers", str(workers), "--time-limit", str(time_limit),
           "--threads", "1", "--method", method, "--lower", lower, "--upper", upper]  # fmt: skip
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate", default="spectral-4ink")
    ap.add_argument("--count", type=int, default=901, help="levels of the ramp")
    ap.add_argument("--stride", type=int, default=1, help="solve every N-th level")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per target")
    ap.add_argument("--method", default="bab", help="solve method (bab, milp, auto)")
    ap.add_argument("--workers", default="1,2", help="comma list of worker counts")
    ap.add_argument("--out", default=None, help="markdown file (default results/ramp-<date>.md)")
    args = ap.parse_args()
    s = load(args.surrogate)
    ramp = gray_ramp(s.simulator, count=args.count)[:: args.stride]
    lower, upper = ",".join(map(str, s.lower)), ",".join(map(str, s.upper))
    counts = [int(w) for w in args.workers.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        targets = Path(tmp) / "ramp.npy"
        np.save(targets, ramp)
        for w in counts:
            out = Path(tmp) / f"ramp-{w}.jsonl"
            wall = run_batch(args.surrogate, targets, out, w, args.time_limit, args.method,
                             lower, upper)  # fmt: skip
            res = [json.loads(line) for line in out.read_text().splitlines()]
            rows.append((w, wall, res))
    base = rows[0][1]
    lines = [
        f"# Gray ramp on {args.surrogate} with `nsmlib batch`, {dt.date.today().isoformat()}",
        "",
        f"{len(ramp)} of {args.count} levels (every {args.stride}-th), method `{args.method}`, "
        f"{args.time_limit:g} s per target, one solver thread per Dask worker; "
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}.",
        "",
        f"Command: `python benchmarks/ramp.py --stride {args.stride} --time-limit "
        f"{args.time_limit:g} --method {args.method} --workers {args.workers}`",
        "",
        "| workers | wall s | speed-up | certified | median s per target | max s | "
        "projected for 901 levels |",
        "|---|---|---|---|---|---|---|",
    ]
    for w, wall, res in rows:
        sec = np.array([r["seconds"] for r in res])
        cert = sum(r["status"] == "optimal" for r in res)
        proj = wall * args.count / len(ramp)
        lines.append(
            f"| {w} | {wall:.1f} | {base / wall:.2f} | {cert}/{len(res)} | {np.median(sec):.2f} "
            f"| {sec.max():.2f} | {proj:.0f} s ({proj / 60:.1f} min) |"
        )
    objs = [{r["index"]: r["objective"] for r in res} for _, _, res in rows]
    agree = all(
        abs(objs[0][i] - o[i]) <= 1e-4 * max(1.0, abs(objs[0][i])) for o in objs[1:] for i in o
    )
    lines += [
        "",
        f"Objectives agree across worker counts: {agree}. Wall time includes starting the "
        "cluster and importing nsmlib in each worker.",
        "",
        "The paper: about 256 s per target with Gurobi on up to 30 cores (64 h for 901 levels).",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out) if args.out else HERE / "results" / f"ramp-{dt.date.today()}.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)


if __name__ == "__main__":
    main()
