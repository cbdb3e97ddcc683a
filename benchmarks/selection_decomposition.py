"""Material selection on the painting (the paper's section 4.2): decomposition against HiGHS.

Six pixels of a seeded synthetic painting (:func:`nsmlib.physics.halftone.synthetic_painting`,
printed by the 44-ink library simulator with one pair of inks) are the targets of
``invert("spectral-44ink", targets, select=2)``: at most 2 of the 44 inks for all pixels together.
Each seed is solved by

* ``decomposition`` (:mod:`nsmlib.methods.decomposition`: every one of the 946 pairs bounded by
  batched CROWN, the survivors by the branch-and-bound), and
* ``milp`` (HiGHS on the shared-selection MILP), with the same time limit;

and a **grid search over the true pair**: the surrogate on a fine 2-D grid of the two true inks'
coverages, each pixel's best grid point (an upper bound that knows the answer; a certified
method should be no worse).  The paper reports 4,998 s for its painting experiment with Gurobi.

    python benchmarks/selection_decomposition.py                    # seed 0, 60 s
    python benchmarks/selection_decomposition.py --seeds 0,1,2 --time-limit 60
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from nsmlib import InverseProblem
from nsmlib.physics.halftone import sample_targets, synthetic_painting
from nsmlib.physics.halftone.model import library_simulator
from nsmlib.surrogates import load

HERE = Path(__file__).resolve().parent
SURROGATE = "spectral-44ink"
PAPER = "4,998 s (Gurobi, the paper's painting experiment)"


def painting_case(seed: int, pixels: int):
    """``(targets, true ink pair)`` of the seeded painting."""
    painting = synthetic_painting(library_simulator(), seed=seed)
    targets, _ = sample_targets(painting, pixels, seed=seed)
    return targets, tuple(sorted(int(i) for i in painting.inks))


def grid_search(network, targets, pair, steps: int) -> tuple[float, float]:
    r"""``(objective, seconds)`` of the best point of a ``steps x steps`` grid of the pair's
    coverages in :math:`[0, 1]^2`, per pixel, summed over pixels."""
    t0 = time.perf_counter()
    g = np.linspace(0.0, 1.0, steps)
    a, b = np.meshgrid(g, g, indexing="ij")
    X = np.zeros((a.size, network.input_size))
    X[:, pair[0]], X[:, pair[1]] = a.ravel(), b.ravel()
    Y = network.forward(X)
    best = [float(np.abs(Y - t).sum(axis=1).min()) for t in targets]
    return float(sum(best)), time.perf_counter() - t0


def solve(network, targets, method: str, time_limit: float) -> dict:
    """One certified solve of the shared selection: its row of the table."""
    t0 = time.perf_counter()
    res = InverseProblem(network, targets, 0, 1, select=2).solve(
        method=method, time_limit=time_limit, threads=1
    )
    return {
        "method": res.method,
        "status": res.status,
        "selected": tuple(res.selected or ()),
        "objective": res.objective,
        "bound": res.bound,
        "gap": res.gap,
        "seconds": time.perf_counter() - t0,
        "message": res.message,
    }


def _row(seed, r, pair, names) -> str:
    inks = " + ".join(names[i] for i in r["selected"]) or "-"
    hit = "yes" if tuple(sorted(r["selected"])) == pair else "no"
    bound = f"{r['bound']:.4g}" if np.isfinite(r["bound"]) else "-"
    gap = f"{100 * r['gap']:.3g} %" if np.isfinite(r["gap"]) else "-"
    return (
        f"| {seed} | {r['method']} | {r['status']} | {inks} | {hit} | {r['objective']:.4g} | "
        f"{bound} | {gap} | {r['seconds']:.1f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0", help="comma list of painting seeds")
    ap.add_argument("--pixels", type=int, default=6, help="target pixels per painting")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per solve")
    ap.add_argument("--grid", type=int, default=401, help="grid points per coverage")
    ap.add_argument("--out", default=None, help="markdown file (default results/selection-...)")
    args = ap.parse_args()
    s = load(SURROGATE)
    names = list(s.input_names)
    head = [
        "| seed | method | status | inks | true pair | objective | bound | gap | seconds |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows, notes = list(head), []
    print("\n".join(head), flush=True)
    for seed in (int(v) for v in args.seeds.split(",")):
        targets, pair = painting_case(seed, args.pixels)
        for method in ("decomposition", "milp"):
            r = solve(s.network, targets, method, args.time_limit)
            rows.append(_row(seed, r, pair, names))
            print(rows[-1], flush=True)
            notes.append(f"- seed {seed}, {method}: {r['message']}")
        obj, sec = grid_search(s.network, targets, pair, args.grid)
        grid = {"method": f"grid {args.grid}² on the true pair", "status": "-",
                "selected": pair, "objective": obj, "bound": np.nan, "gap": np.nan,
                "seconds": sec}  # fmt: skip
        rows.append(_row(seed, grid, pair, names))
        print(rows[-1], flush=True)
    date = dt.date.today().isoformat()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    text = "\n".join(
        [
            f"# Material selection on the painting, {date}",
            "",
            f"`{SURROGATE}`, {args.pixels} pixels per seeded painting, D = 2 of 44 inks shared by "
            f"all pixels, {args.time_limit:g} s per solve, one solver thread; {cores} cores, "
            f"{platform.machine()}, Python {sys.version.split()[0]}, "
            f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '-')}.",
            "",
            f"Command: `python benchmarks/selection_decomposition.py --seeds {args.seeds} "
            f"--time-limit {args.time_limit:g} --grid {args.grid}`",
            "",
            *rows,
            "",
            "Objective: the sum over pixels of the L1 spectral error of the surrogate at the "
            "design, re-simulated. The grid row evaluates the surrogate on a grid of the true "
            "pair's coverages (it knows the answer and certifies nothing).",
            f"The paper: {PAPER}.",
            "",
            "Messages:",
            "",
            *notes,
            "",
        ]
    )
    out = Path(args.out) if args.out else HERE / "results" / f"selection-{date}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"\nwritten to {out}")


if __name__ == "__main__":
    main()
