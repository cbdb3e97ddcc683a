"""Scale-out on Dask, measured (by hand): per-task overhead, efficiency by task size, Alg. 1.

1. A :class:`~distributed.LocalCluster` of N single-threaded workers (N = 1 .. the cores) runs
   batches of tasks that each burn a fixed amount of CPU (0 to 1 s).  For every size it reports
   the wall time, the efficiency ``(tasks x size / N) / wall`` and, from the empty tasks, the
   per-task overhead: tasks shorter than a few times that overhead should be batched (as the
   brute-force selection does, :data:`nsmlib.baselines.selection.brute_force.BATCH` subsets
   per task).
2. The paper's Algorithm 1 (MILP bound tightening, one task per neuron) on ``spectral-4ink``
   with 1 .. N workers.

    python benchmarks/scaleout.py                  # writes results/scaleout-<date>.md
    python benchmarks/scaleout.py --t-max 1 --sizes 0,0.01,0.1
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import time
from pathlib import Path

import numpy as np

from nsmlib.bounds import compute_bounds
from nsmlib.scaleout import client_for, run_tasks
from nsmlib.surrogates import load

HERE = Path(__file__).resolve().parent


def burn(seconds: float) -> float:
    """A task of ``seconds`` of CPU work."""
    t0 = time.process_time()
    x = 0.0
    while time.process_time() - t0 < seconds:
        x += 1.0
    return x


def task_table(max_workers: int, sizes: list[float], tasks: int) -> list[str]:
    lines = [
        "| workers | task s | tasks | wall s | per task ms | efficiency |",
        "|---|---|---|---|---|---|",
    ]
    for n in range(1, max_workers + 1):
        with client_for(workers=n) as client:
            client.submit(burn, 0.0).result()  # warm
            for size in sizes:
                m = tasks if size < 0.05 else max(2 * n, int(tasks * 0.05 / size))
                t0 = time.perf_counter()
                for _ in run_tasks(burn, [size] * m, client):
                    pass
                wall = time.perf_counter() - t0
                eff = (m * size / n) / wall if size > 0 else float("nan")
                lines.append(
                    f"| {n} | {size:g} | {m} | {wall:.3f} | {1000 * wall / m:.2f} | "
                    f"{'-' if size == 0 else f'{eff:.2f}'} |"
                )
    return lines


def alg1_table(t_max: float, counts: list[int]) -> list[str]:
    """Alg. 1 on ``spectral-4ink`` with each worker count; the first count is the baseline.

    Bounds are equal across counts where every neuron's MILP finishes within ``t_max``; a solve
    stopped by its limit keeps a timing-dependent (always sound) dual bound."""
    s = load("spectral-4ink")
    lines = [
        "| workers | wall s | speed-up | MILP neurons | finished within t_max | "
        "largest bound difference to the first row |",
        "|---|---|---|---|---|---|",
    ]
    first = base = None
    for n in counts:
        with client_for(workers=n) as client:
            t0 = time.perf_counter()
            b = compute_bounds(
                s.network, s.lower, s.upper, "milp", t_max=t_max, cache=False, client=client
            )
            wall = time.perf_counter() - t0
        if first is None:
            first, base = b, wall
        pairs = zip(first.lower + first.upper, b.lower + b.upper, strict=True)
        diff = max(float(np.max(np.abs(x - y))) for x, y in pairs)
        lines.append(
            f"| {n} | {wall:.1f} | {base / wall:.2f} | {b.info['milp_neurons']} | "
            f"{b.info['milp_optimal']} | {diff:.3g} |"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="0,0.001,0.01,0.1,1", help="task seconds, comma list")
    ap.add_argument("--tasks", type=int, default=200, help="tasks per short size")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="most workers")
    ap.add_argument("--t-max", type=float, default=0.5, help="seconds per MILP in Alg. 1")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    sizes = [float(v) for v in args.sizes.split(",")]
    lines = [
        f"# Scale-out on Dask, {dt.date.today().isoformat()}",
        "",
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}; LocalCluster of single-threaded worker processes on "
        "127.0.0.1, started fresh for each worker count.",
        "",
        f"Command: `python benchmarks/scaleout.py --sizes {args.sizes} --tasks {args.tasks} "
        f"--workers {args.workers} --t-max {args.t_max:g}`",
        "",
        "## Tasks of a fixed size",
        "",
        *task_table(args.workers, sizes, args.tasks),
        "",
        "## Algorithm 1 (MILP bound tightening) on spectral-4ink",
        "",
        *alg1_table(args.t_max, list(range(1, args.workers + 1))),
        "",
        "The paper spends 3.64 h of bound precomputation on a 256-core cluster for its "
        "metasurface net.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out) if args.out else HERE / "results" / f"scaleout-{dt.date.today()}.md"
    out.write_text(text)


if __name__ == "__main__":
    main()
