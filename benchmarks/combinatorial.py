"""The combinatorial suite (issue #14), by hand: contoning, selection and robustness certificates.

1. **Contoning.** ``--targets`` (16) colours printed by the contoning simulator from seeded
   integer 30-layer stacks (:func:`nsmlib.physics.contoning.sample_counts`), inverted on the
   shipped ``contoning-11ink`` surrogate with ``grid 30, total 30``: nsmlib's branch-and-bound
   (``method="bab"``), HiGHS on nsmlib's MILP (``method="milp"``) and OMLT's formulation
   (``benchmarks/peers.py``) with the same limit, each answer beside the true stack's objective
   and the best of 20,000 random stacks (the issue's baseline).
2. **Selection** (``benchmarks/selection_decomposition.py``) and **robustness**
   (``benchmarks/robustness_bab.py``) are the suite's other two parts: run them by their own
   scripts, which write ``results/selection-<date>.md`` and ``results/robustness-<date>.md``.

    python benchmarks/combinatorial.py                        # 16 targets, 30 s
    python benchmarks/combinatorial.py --targets 4 --time-limit 10 --peers bab,milp

Writes ``benchmarks/results/combinatorial-<date>.md``.  One solver thread throughout; every
objective is re-simulated through the network in float64.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from nsmlib import invert  # noqa: E402
from nsmlib.physics import contoning  # noqa: E402

RANDOM_STACKS = 20_000


def random_best(net, target: np.ndarray, stacks: np.ndarray) -> float:
    return float(np.abs(net.forward(stacks) - target).sum(axis=1).min())


def run_nsmlib(net, target, method: str, time_limit: float) -> dict:
    t0 = time.perf_counter()
    r = invert(net, target, 0.0, 30.0, grid=30, total=30, method=method, time_limit=time_limit,
               threads=1, mip_gap=1e-4)  # fmt: skip
    wall = time.perf_counter() - t0
    ok = r.x is not None and abs(float(np.sum(r.x)) - 30.0) < 1e-6
    obj = float(np.abs(net.forward(r.x) - target).sum()) if ok else float("inf")
    return {"objective": obj, "bound": r.bound, "gap": r.gap, "certified": r.certified,
            "seconds": wall, "method": r.method}  # fmt: skip


def run_omlt(problem, target, time_limit: float) -> dict:
    from peers import omlt_available
    from peers import run_omlt as omlt

    ok, why = omlt_available()
    if not ok:
        return {"objective": None, "note": why}
    t = SimpleNamespace(kind="contoning", index=0, vector=target, design=None)
    row = omlt(problem, t, time_limit)
    return {"objective": row.get("objective"), "bound": row.get("bound"), "gap": row.get("gap"),
            "certified": bool(row.get("certified")), "seconds": row.get("wall_s")}  # fmt: skip


def fmt(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def contoning_table(count: int, time_limit: float, peers: list[str], seed: int) -> list[str]:
    from problems import load_problem

    problem = load_problem("contoning-11ink")
    net = problem.network
    rng = np.random.default_rng(seed)
    stacks = contoning.sample_counts(count, rng)
    targets = contoning.simulate(stacks)
    rand = contoning.sample_counts(RANDOM_STACKS, np.random.default_rng(seed + 1))
    head = "| target | true stack | best of 20,000 random |"
    sep = "|---|---|---|"
    for p in peers:
        head += f" {p} objective | {p} gap | {p} s | {p} certified |"
        sep += "---|---|---|---|"
    lines = [head, sep]
    summary = {p: {"cert": 0, "beats": 0, "secs": []} for p in peers}
    for j, t in enumerate(targets):
        true = float(np.abs(net.forward(stacks[j]) - t).sum())
        best_rand = random_best(net, t, rand)
        line = f"| {j} | {fmt(true)} | {fmt(best_rand)} |"
        for p in peers:
            res = (
                run_omlt(problem, t, time_limit)
                if p == "omlt"
                else run_nsmlib(net, t, p, time_limit)
            )
            obj = res.get("objective")
            cert = bool(res.get("certified"))
            summary[p]["cert"] += cert
            summary[p]["beats"] += obj is not None and obj <= best_rand
            if cert:
                summary[p]["secs"].append(res["seconds"])
            gap = res.get("gap")
            line += (
                f" {fmt(obj)} | {fmt(100 * gap, 3) + ' %' if gap is not None else '-'} |"
                f" {fmt(res.get('seconds'), 3)} | {'yes' if cert else 'no'} |"
            )
        lines.append(line)
        print(line, flush=True)
    lines += ["", "| peer | certified | beats 20,000 random stacks | median s where certified |",
              "|---|---|---|---|"]  # fmt: skip
    for p in peers:
        s = summary[p]
        med = f"{np.median(s['secs']):.1f}" if s["secs"] else "-"
        lines.append(f"| {p} | {s['cert']}/{count} | {s['beats']}/{count} | {med} |")
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=16)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--peers", default="bab,milp,omlt")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    peers = [p for p in args.peers.split(",") if p]
    today = dt.date.today().isoformat()
    out = Path(args.out) if args.out else HERE / "results" / f"combinatorial-{today}.md"
    lines = [
        f"# Combinatorial suite, {today}",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; one solver thread; limit {args.time_limit:g} s "
        "per target and peer; certified means gap <= 1e-4.",
        "",
        f"## Contoning: {args.targets} simulator targets, integer 30-layer stacks of 11 inks",
        "",
        "The paper reports 40 s per target with Gurobi (Fig. 5b).",
        "",
    ]
    lines += contoning_table(args.targets, args.time_limit, peers, args.seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
