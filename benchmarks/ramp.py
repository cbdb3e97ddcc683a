"""The paper's gray ramp on ``spectral-4ink``, certified target by target (run by hand).

The paper (section 4.1) separates a 901-level perfect gray ramp with Gurobi on up to 30 cores,
about 256 s per target (some 64 hours).  This runs nsmlib's branch-and-bound (and, with
``--peers milp``, HiGHS on the MILP beside it, alternating) on every ``--stride``-th level and
prints the median and total seconds, the certified count and the projected time for all 901
levels; a markdown table goes to ``benchmarks/results/ramp-<date>.md``.

    python benchmarks/ramp.py --jobs 2           # every level, bab only, both cores
    python benchmarks/ramp.py --stride 10 --peers bab,milp --time-limit 30

With ``--jobs N`` the levels are shared among N worker processes, one solver thread each (the
issue's "2 cores" budget is ``--jobs 2``); the wall time of the whole ramp is printed too.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from nsmlib import InverseProblem
from nsmlib.physics.halftone import gray_ramp
from nsmlib.surrogates import load

HERE = Path(__file__).resolve().parent


def solve_level(job: tuple[str, int, int, float, list[str]]) -> dict[str, tuple]:
    """One ramp level with every peer (alternating order); seconds, certified, objective, gap."""
    name, count, idx, time_limit, peers = job
    s = load(name)
    target = gray_ramp(s.simulator, count=count)[idx]
    out = {}
    for peer in peers if idx % 2 == 0 else peers[::-1]:
        t0 = time.perf_counter()
        r = InverseProblem(s.network, target, s.lower, s.upper).solve(
            time_limit=time_limit, threads=1, method=peer
        )
        out[peer] = (time.perf_counter() - t0, r.certified, r.objective, r.gap)
    return out


def _warm(name: str) -> None:
    s = load(name)
    InverseProblem(s.network, np.full(s.network.output_size, 0.3), s.lower, s.upper).solve(
        time_limit=5, threads=1, method="bab"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate", default="spectral-4ink")
    ap.add_argument("--count", type=int, default=901, help="levels of the ramp")
    ap.add_argument("--stride", type=int, default=1, help="solve every N-th level")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per target")
    ap.add_argument("--peers", default="bab", help="comma list of bab, milp")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default=None, help="markdown file (default results/ramp-<date>.md)")
    args = ap.parse_args()
    s = load(args.surrogate)
    ramp = gray_ramp(s.simulator, count=args.count)
    picked = np.arange(0, len(ramp), args.stride)
    peers = [p.strip() for p in args.peers.split(",") if p.strip()]
    rows: dict[str, list[tuple[float, bool, float, float]]] = {p: [] for p in peers}
    jobs = [(args.surrogate, args.count, int(i), args.time_limit, peers) for i in picked]
    t_wall = time.perf_counter()
    if args.jobs > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        ctx = mp.get_context("spawn")
        with ProcessPoolExecutor(args.jobs, mp_context=ctx, initializer=_warm,
                                 initargs=(args.surrogate,)) as pool:  # fmt: skip
            done = pool.map(solve_level, jobs)
            for out in tqdm(done, total=len(jobs), desc=f"{args.surrogate} gray ramp"):
                for peer, row in out.items():
                    rows[peer].append(row)
    else:
        _warm(args.surrogate)
        t_wall = time.perf_counter()
        for job in tqdm(jobs, desc=f"{args.surrogate} gray ramp"):
            for peer, row in solve_level(job).items():
                rows[peer].append(row)
    wall = time.perf_counter() - t_wall
    proj_wall = wall * args.count / len(picked)
    lines = [
        f"# Gray ramp on {args.surrogate}, {dt.date.today().isoformat()}",
        "",
        f"{len(picked)} of {args.count} levels (every {args.stride}-th), "
        f"{args.time_limit:g} s per target, one solver thread in each of {args.jobs} "
        f"process(es); {os.cpu_count()} cores, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}.",
        "",
        f"Command: `python benchmarks/ramp.py --stride {args.stride} --time-limit "
        f"{args.time_limit:g} --peers {args.peers} --jobs {args.jobs}`",
        "",
        f"Wall time of the whole run: {wall:.1f} s; projected for all {args.count} levels: "
        f"{proj_wall:.0f} s ({proj_wall / 60:.1f} min).",
        "",
        "| solver | certified | median s | max s | sum of s | one core, projected for all levels |",
        "|---|---|---|---|---|---|",
    ]
    for peer, rr in rows.items():
        sec = np.array([r[0] for r in rr])
        cert = sum(r[1] for r in rr)
        proj = float(np.mean(sec) * args.count)
        lines.append(
            f"| {peer} | {cert}/{len(rr)} | {np.median(sec):.2f} | {sec.max():.2f} | "
            f"{sec.sum():.1f} | {proj:.0f} ({proj / 60:.1f} min) |"
        )
    if {"bab", "milp"} <= set(rows):
        agree = [
            abs(a[2] - b[2]) <= 1e-4 * max(1.0, abs(a[2]))
            for a, b in zip(rows["bab"], rows["milp"], strict=True)
            if a[1] and b[1]
        ]
        lines += ["", f"Both certified {len(agree)} levels; objectives agree on {sum(agree)}."]
    lines += ["", "The paper: about 256 s per target with Gurobi on up to 30 cores (64 h)."]
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out) if args.out else HERE / "results" / f"ramp-{dt.date.today()}.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)


if __name__ == "__main__":
    main()
