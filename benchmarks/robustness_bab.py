"""Certified worst cases (the paper's eq. 9) on the authors' photonic net: the input-splitting
branch-and-bound against the MILP (run by hand, never by ``make test``)::

    OMP_NUM_THREADS=1 python benchmarks/robustness_bab.py [--quick] [--time-limit S]
                                                          [--designs N] [--eps 0.02,0.05]

For every tolerance and seeded design, ``nsmlib.robustness.worst_case`` runs with
``method="bab"`` and with ``method="milp"`` (one thread, the same time limit, mip gap 1e-4) on
``../shared/paper-nets/photonic_net_smallertst.onnx`` (4 -> 100 -> 100 -> 201, inputs in
[0, 1]).  Design ``j``: ``x_t ~ U(0.1, 0.9)^4`` from seed ``j``, the target ``t = F(x_t)``, and
the design ``x_t`` plus ``N(0, 0.02)`` noise (a near-optimal inversion, as in the paper).  The
report ``benchmarks/results/robustness-<date>.md`` holds the machine, the command and one row
per case: certified?, seconds, whether the two answers agree, and the MILP / bab time ratio.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import shlex
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
NET = HERE.parents[1] / "shared" / "paper-nets" / "photonic_net_smallertst.onnx"
EPS = (0.02, 0.04, 0.05, 0.06, 0.08)
AGREE = 1e-4  # both certified within a 1e-4 relative gap


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="eps 0.05, 1 design, 10 s limits")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds (default 30)")
    ap.add_argument("--designs", type=int, default=None, help="designs per eps (default 3)")
    ap.add_argument("--eps", default=None, help="comma list (default 0.02,0.04,0.05,0.06,0.08)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    args.time_limit = args.time_limit or (10.0 if args.quick else 30.0)
    args.designs = args.designs or (1 if args.quick else 3)
    if args.eps:
        args.eps = [float(e) for e in args.eps.split(",")]
    else:
        args.eps = [0.05] if args.quick else list(EPS)
    date = dt.date.today().isoformat()
    name = f"robustness{'-quick' if args.quick else ''}-{date}.md"
    args.out = args.out or HERE / "results" / name
    return args


def design(net, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Design ``j`` and its target (seeded)."""
    rng = np.random.default_rng(j)
    x_t = rng.uniform(0.1, 0.9, net.input_size)
    return np.clip(x_t + rng.normal(0.0, 0.02, net.input_size), 0.0, 1.0), net.forward(x_t)


def agreement(a, b) -> str:
    """``yes``: both certified, equal within the gap; ``consistent``: each design under the
    other's bound (``same worst``: and equal within the gap); ``NO``: a design above the
    other's certificate (a bug)."""
    if a.objective > b.bound + 1e-9 * (1 + b.bound) or b.objective > a.bound + 1e-9 * (1 + a.bound):
        return "NO"
    same = abs(a.objective - b.objective) <= AGREE * max(a.objective, b.objective)
    if a.status == "optimal" and b.status == "optimal" and same:
        return "yes"
    return "consistent, same worst" if same else "consistent"


def row(eps: float, j: int, bab, milp) -> dict:
    ratio = milp.seconds / max(bab.seconds, 1e-9)
    return {
        "eps": eps,
        "design": j,
        "bab": bab.status == "optimal",
        "bab_s": bab.seconds,
        "bab_value": bab.objective,
        "bab_gap": bab.gap,
        "milp": milp.status == "optimal",
        "milp_s": milp.seconds,
        "milp_value": milp.objective,
        "milp_gap": milp.gap,
        "agree": agreement(bab, milp),
        "ratio": f"{ratio:.3g}" if milp.status == "optimal" else f">= {ratio:.3g}",
    }


def table(rows: list[dict]) -> list[str]:
    out = [
        "| eps | design | bab certified? | bab s | milp certified? | milp s | values agree? "
        "| ratio (milp s / bab s) | bab worst | milp worst | milp final gap |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['eps']:g} | {r['design']} | {'yes' if r['bab'] else 'no'} | "
            f"{r['bab_s']:.2f} | {'yes' if r['milp'] else 'no'} | {r['milp_s']:.1f} | "
            f"{r['agree']} | {r['ratio']} | {r['bab_value']:.6g} | {r['milp_value']:.6g} | "
            f"{100 * r['milp_gap']:.3g} % |"
        )
    return out


def machine() -> str:
    """The machine line of the report, from the suite's description of the machine."""
    sys.path.insert(0, str(HERE.parent))
    from benchmarks.suite import machine as describe

    m = describe()
    return (
        f"{m['cores']} cores, {m['cpu']}; Python {m['python']}, highspy {m['highspy']}, "
        f"torch {m['torch']}, nsmlib {m['nsmlib']}"
    )


def main(argv=None) -> int:
    args = parse_args(argv)
    if not NET.is_file():
        print(f"{NET} is absent: nothing to run", file=sys.stderr)
        return 0
    from nsmlib.io import read_network
    from nsmlib.robustness import worst_case

    net = read_network(NET)
    rows = []
    lines = table([])
    print("\n".join(lines), flush=True)
    for eps in args.eps:
        for j in range(args.designs):
            x0, t = design(net, j)
            opts = dict(time_limit=args.time_limit, threads=1, seed=j)
            bab = worst_case(net, x0, t, eps, method="bab", **opts)
            milp = worst_case(net, x0, t, eps, method="milp", **opts)
            rows.append(row(eps, j, bab, milp))
            print(table(rows)[-1], flush=True)
    n_bab = sum(r["bab"] for r in rows)
    n_milp = sum(r["milp"] for r in rows)
    worst_bab_s = max(r["bab_s"] for r in rows)
    report = [
        f"# Robustness: branch-and-bound vs MILP, {dt.date.today().isoformat()}",
        "",
        f"- machine: {machine()}",
        f"- command: `OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '?')} python "
        f"{shlex.join(['benchmarks/robustness_bab.py', *(argv or sys.argv[1:])])}`",
        f"- network: `{NET.name}` (4 -> 100 -> 100 -> 201), box [0, 1]^4; one thread; mip gap "
        f"1e-4; time limit {args.time_limit:g} s per case and method (everything included)",
        "- design j: x_t ~ U(0.1, 0.9)^4 from seed j, target t = F(x_t), design x_t + N(0, 0.02)",
        f"- certified: bab {n_bab}/{len(rows)}, milp {n_milp}/{len(rows)}; slowest bab run "
        f"{worst_bab_s:.2f} s",
        "- values agree: `yes` both certified and equal within 1e-4; `consistent` each design "
        "lies under the other's bound (one did not certify), `same worst` when the two worst "
        "designs found are equal within 1e-4 too; `NO` a contradiction",
        "- the paper reports about 64 s per design with Gurobi for its robustness experiment",
        "",
        *table(rows),
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(report))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
