"""The benchmark suite (issue #6): nsmlib against its peers on the paper's architectures.

Run by hand, never by ``make test``::

    python benchmarks/suite.py [--quick] [--long] [--time-limit S] [--problems a,b,...]
                               [--peers omlt,milp,bab,adjoint,gurobi] [--targets N]

Every peer solves the same problems and targets in the same run, in alternating order from one
target to the next.  The report (``benchmarks/results/suite-<date>.md``, raw rows in the ``.json``
beside it; ``suite-quick-<date>`` for ``--quick``) holds the machine and versions, per-problem
medians per peer, the nsmlib / OMLT wall-time ratio where both certify, a cross-check of the
optimal objectives of every pair of certifying peers, the paper's table beside ours, and
pass/fail lines for the issue's targets.  See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks import paper, peers, problems  # noqa: E402
from benchmarks.targets import NSMLIB_PEERS, check_targets  # noqa: E402

QUICK_PROBLEMS = (
    "demo-peaks-2",
    "spectral-4ink",
    "photonics-4shell",
    "scaling-width-100",
    "paper:photonic_net_smallertst",
)
LONG_PROBLEM = "spectral-8ink"
LONG_LIMIT = 600.0
AGREE = 1e-5
SGM_SHIFT = 1.0  # seconds, as Mittelmann's


def machine() -> dict:
    """Cores, CPU, the versions of the solvers and libraries, and ``git describe`` of this
    checkout as ``nsmlib``."""
    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def ver(pkg):
        try:
            return metadata.version(pkg)
        except metadata.PackageNotFoundError:
            return "absent"

    try:
        commit = (
            subprocess.run(
                ["git", "describe", "--always", "--dirty"],
                cwd=HERE.parent,
                capture_output=True,
                text=True,
                timeout=10,
                env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},  # never write the index
            ).stdout.strip()
            or "?"
        )
    except (OSError, subprocess.SubprocessError):
        commit = "?"
    return {
        "cores": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "highspy": ver("highspy"),
        "pyomo": ver("pyomo"),
        "torch": ver("torch"),
        "omlt": ver("omlt"),
        "gurobipy": ver("gurobipy"),
        "nsmlib": commit,
    }


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1 target per kind, a few problems")
    ap.add_argument(
        "--long",
        action="store_true",
        help=f"give {LONG_PROBLEM}'s gray targets {LONG_LIMIT:g} s (the 1 %% gap target)",
    )
    ap.add_argument(
        "--long-peers", default="milp,bab", help="peers that get the long limit (default milp,bab)"
    )
    ap.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="seconds per target and peer, whole pipeline (default 60, quick 10)",
    )
    ap.add_argument(
        "--targets",
        type=int,
        default=None,
        help="targets of each kind per problem (default 3, quick 1)",
    )
    ap.add_argument(
        "--problems", default=None, help="comma-separated names (default: all; quick: a small set)"
    )
    ap.add_argument("--peers", default="omlt,milp,bab,adjoint,gurobi")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="report path (default benchmarks/results/...)")
    ap.add_argument(
        "--summarise",
        default=None,
        metavar="PATH.json",
        help="print the per-peer summary of a saved run's JSON and exit (solves nothing)",
    )
    args = ap.parse_args(argv)
    args.time_limit = args.time_limit or (10.0 if args.quick else 60.0)
    args.targets = args.targets or (1 if args.quick else 3)
    return args


def select_problems(spec: str | None, quick: bool) -> tuple[list[str], list[str]]:
    """Names to run and notes on those skipped."""
    avail = problems.all_names()
    if spec is None:
        names = [n for n in QUICK_PROBLEMS] if quick else avail
    else:
        names = [s.strip() for s in spec.split(",") if s.strip()]
    run, notes = [], []
    for n in names:
        if n.startswith("paper:") and n not in avail:
            notes.append(f"{n}: skipped, ../shared/paper-nets absent")
        elif n not in avail:
            notes.append(f"{n}: skipped, no such problem (choose from {', '.join(avail)})")
        else:
            run.append(n)
    return run, notes


def run(args) -> tuple[list[dict], list[str]]:
    from tqdm import tqdm

    names, notes = select_problems(args.problems, args.quick)
    chosen = [p.strip() for p in args.peers.split(",") if p.strip()]
    active = []
    for name in chosen:
        if name not in peers.PEERS:
            notes.append(f"peer {name}: unknown (choose from {', '.join(peers.PEERS)})")
            continue
        ok, why = peers.PEERS[name][1]()
        if ok:
            active.append(name)
        else:
            notes.append(f"peer {name}: skipped, {why}")
    long_peers = {p.strip() for p in args.long_peers.split(",")}
    peers.warm_up(active)
    work = []
    for prob in problems.iter_problems(names):
        for t in problems.make_targets(prob, args.targets, args.seed):
            work.append((prob, t))
    rows: list[dict] = []
    bar = tqdm(total=len(work) * len(active), unit="solve", dynamic_ncols=True)
    for j, (prob, t) in enumerate(work):
        order = active if j % 2 == 0 else active[::-1]
        for name in order:
            limit = args.time_limit
            if args.long and prob.name == LONG_PROBLEM and t.kind == "gray" and name in long_peers:
                limit = LONG_LIMIT
            bar.set_description(f"{prob.name} {t.kind}#{t.index} {name}")
            try:
                r = peers.PEERS[name][0](prob, t, limit)
            except Exception as exc:  # a failing peer is a row, not a crash
                r = peers.row(
                    prob, t, name, status="error", note=f"{type(exc).__name__}: {exc}"[:120]
                )
            r["time_limit"] = limit
            rows.append(r)
            bar.update(1)
            tqdm.write(line(r))
    bar.close()
    return rows, notes


def fmt(v, unit="") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "inf" if not np.isfinite(v) else f"{v:.3g}{unit}"
    return str(v)


def pct(v) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{100 * v:.3g} %"


def line(r: dict) -> str:
    return (
        f"{r['problem']:<30} {r['kind']:<11} #{r['index']} {r['peer']:<8} {r['status']:<12} "
        f"obj {fmt(r['objective']):>9} gap {pct(r['gap']):>8} wall {fmt(r['wall_s'], ' s'):>8} "
        f"1% {fmt(r['t_gap1_s'], ' s'):>8} cert {fmt(r['t_cert_s'], ' s'):>8} {r['note']}"
    )


def med(vals) -> float | None:
    """Median where ``None`` counts as never reached (``inf``); ``None`` for no values."""
    vals = [np.inf if v is None else float(v) for v in vals]
    return float(np.median(vals)) if vals else None


def groups(rows: list[dict]) -> dict:
    out: dict = {}
    for r in rows:
        if r["status"] == "skipped":
            continue
        out.setdefault((r["problem"], r["kind"], r["peer"]), []).append(r)
    return out


def summary_table(rows: list[dict]) -> list[str]:
    cols = [
        "problem",
        "shape",
        "kind",
        "peer",
        "certified",
        "wall s",
        "to 1 % s",
        "to cert s",
        "final gap",
        "build s",
        "binaries",
        "unstable per layer",
    ]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    first = {}
    for r in rows:
        first.setdefault(r["problem"], len(first))
    order = list(peers.PEERS)

    def key(item):
        (prob, kind, peer), _ = item
        return (first[prob], problems.KINDS.index(kind), order.index(peer))

    for (prob, kind, peer), rs in sorted(groups(rows).items(), key=key):
        cert = sum(bool(r["certified"]) for r in rs)
        gaps = [r["gap"] for r in rs]
        builds = [r["build_s"] for r in rs if r["build_s"] is not None]
        cells = [
            prob,
            rs[0]["shape"],
            kind,
            peer,
            "heuristic" if peer == "adjoint" else f"{cert}/{len(rs)}",
            fmt(med([r["wall_s"] for r in rs])),
            fmt(med([r["t_gap1_s"] for r in rs])),
            fmt(med([r["t_cert_s"] for r in rs])),
            pct(med(gaps)),
            fmt(med(builds)) if builds else "-",
            fmt(rs[0]["binaries"]),
            "-" if rs[0]["unstable"] is None else str(rs[0]["unstable"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def by_target(rows: list[dict]) -> dict:
    out: dict = {}
    for r in rows:
        out.setdefault((r["problem"], r["kind"], r["index"]), {})[r["peer"]] = r
    return out


def ratios(rows: list[dict], ours: str = "milp", theirs: str = "omlt") -> dict:
    """``problem -> [wall ratio per target both certify]``."""
    out: dict = {}
    for (prob, _, _), pr in by_target(rows).items():
        a, b = pr.get(ours), pr.get(theirs)
        if a and b and a["certified"] and b["certified"]:
            out.setdefault(prob, []).append(a["wall_s"] / max(b["wall_s"], 1e-9))
    return out


def _secs(v) -> float:
    return float("inf") if v is None else float(v)


def bab_vs_milp(rows: list[dict]) -> list[str]:
    """Per problem: inputs, certified counts and median seconds to a certificate of ``bab``
    and ``milp`` (``inf`` where not certified), and their ratio where both certify."""
    out = [
        "| problem | inputs | bab certified | bab s to cert | milp certified | milp s to cert "
        "| bab / milp (both certify) |",
        "|---|---|---|---|---|---|---|",
    ]
    per: dict = {}
    for (prob, _, _), pr in by_target(rows).items():
        a, b = pr.get("bab"), pr.get("milp")
        if a and b:
            per.setdefault(prob, []).append((a, b))
    for prob, pairs in per.items():
        shape = pairs[0][0].get("shape", "")
        inputs = shape.split("-")[0] if shape else "?"
        sec = [(_secs(a["t_cert_s"]), _secs(b["t_cert_s"])) for a, b in pairs]
        both = [x / max(y, 1e-9) for (x, y), (a, b) in zip(sec, pairs, strict=True)
                if a["certified"] and b["certified"]]  # fmt: skip
        fell = {a["note"] for a, _ in pairs if a.get("note")}
        note = f" (bab answered by: {', '.join(sorted(fell))})" if fell else ""
        n_a = sum(a["certified"] for a, _ in pairs)
        n_b = sum(b["certified"] for _, b in pairs)
        ratio = f"{np.median(both):.3g}" if both else "-"
        t_a, t_b = np.median([x for x, _ in sec]), np.median([y for _, y in sec])
        out.append(
            f"| {prob}{note} | {inputs} | {n_a}/{len(pairs)} | {t_a:.3g} "
            f"| {n_b}/{len(pairs)} | {t_b:.3g} | {ratio} |"
        )
    return out


def shifted_geomean(times, shift: float = SGM_SHIFT) -> float:
    """The shifted geometric mean ``exp(mean(log(t_i + shift))) - shift`` (``nan`` for none).

    The shift damps the many tiny times that a plain geometric mean would let dominate, as in
    Mittelmann's MILP benchmarks (shift 1 s, an unsolved case at twice the time limit):

    >>> shifted_geomean([0.0, 0.0])
    0.0
    >>> round(shifted_geomean([1.0, 3.0]), 6)  # sqrt(2 * 4) - 1
    1.828427
    >>> round(shifted_geomean([0.5, 30.0], shift=0.0), 6)  # the plain geometric mean
    3.872983
    """
    t = np.asarray(list(times), float)
    if t.size == 0:
        return float("nan")
    assert np.all(t >= 0.0), "times must be >= 0"
    return float(np.exp(np.mean(np.log(t + shift))) - shift)


def time_to_certify(r: dict, time_limit: float) -> float:
    """Seconds to a certified optimum (``certified``: status optimal within the 1e-4 gap), an
    unsolved target counted at twice its time limit (the row's own, else ``time_limit``)."""
    if r["certified"] and r["t_cert_s"] is not None:
        return float(r["t_cert_s"])
    return 2.0 * float(r.get("time_limit") or time_limit)


def sgm_summary(rows: list[dict], time_limit: float, refs=("omlt", "gurobi")) -> list[str]:
    """Mittelmann's summary per peer: targets run, solved (certified), the shifted geometric
    mean of the time to certify (shift 1 s, unsolved at twice the limit) and its ratio to each
    reference peer's on the targets both ran.  Heuristic peers (no certificate) are left out."""
    times: dict = {}
    for r in rows:
        if r["status"] in ("skipped", "heuristic"):
            continue
        key = (r["problem"], r["kind"], r["index"])
        times.setdefault(r["peer"], {})[key] = (time_to_certify(r, time_limit), r["certified"])
    order = [p for p in peers.PEERS if p in times] + sorted(set(times) - set(peers.PEERS))
    present = [ref for ref in refs if ref in times]
    cols = ["peer", "targets", "solved", "sgm s"] + [f"sgm / {ref}" for ref in present]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for peer in order:
        mine = times[peer]
        cells = [
            peer,
            str(len(mine)),
            str(sum(ok for _, ok in mine.values())),
            f"{shifted_geomean(t for t, _ in mine.values()):.3g}",
        ]
        for ref in present:
            both = sorted(set(mine) & set(times[ref]))
            if not both:
                cells.append("-")
                continue
            a = shifted_geomean(mine[k][0] for k in both)
            b = shifted_geomean(times[ref][k][0] for k in both)
            cells.append(f"{a / b:.3g} (n={len(both)})" if b > 0 else "-")
        out.append("| " + " | ".join(cells) + " |")
    return out


SGM_NOTE = (
    "Solved: certified (status optimal, gap <= 1e-4 after re-simulation). sgm: the shifted "
    f"geometric mean exp(mean(log(t + {SGM_SHIFT:g}))) - {SGM_SHIFT:g} of the seconds to a "
    "certificate over the peer's targets, an unsolved one (time limit, error, size limit) at "
    "twice its time limit. sgm / omlt, sgm / gurobi: the same ratio on the n targets both "
    "ran (< 1: faster than the reference). Heuristic peers (adjoint) have no certificate and "
    "are left out."
)


def cross_check(rows: list[dict]) -> list[str]:
    """Warnings where two certifying peers disagree on the optimum by more than 1e-5."""
    warn = []
    for (prob, kind, idx), pr in by_target(rows).items():
        cert = [r for r in pr.values() if r["certified"]]
        for i, a in enumerate(cert):
            for b in cert[i + 1 :]:
                d = abs(a["objective"] - b["objective"])
                if d <= AGREE:
                    continue
                lo_a, lo_b = a["bound"] or 0.0, b["bound"] or 0.0
                contradiction = a["objective"] < lo_b - AGREE or b["objective"] < lo_a - AGREE
                what = (
                    "CONTRADICTION (one optimum below the other's bound)"
                    if contradiction
                    else ("within the 1e-4 relative gap tolerance")
                )
                warn.append(
                    f"WARNING {prob} {kind}#{idx}: {a['peer']} {a['objective']:.8g} vs "
                    f"{b['peer']} {b['objective']:.8g} (|diff| {d:.3g}): {what}"
                )
    return warn


def agreements(rows: list[dict]) -> int:
    n = 0
    for pr in by_target(rows).values():
        if sum(bool(r["certified"]) for r in pr.values()) >= 2:
            n += 1
    return n


def write_report(args, rows, notes, verdicts, path: Path) -> None:
    m = machine()
    today = dt.date.today().isoformat()
    peer_names = sorted({r["peer"] for r in rows}, key=list(peers.PEERS).index)
    lines = [
        f"# Benchmark suite{' (quick)' if args.quick else ''}, {today}",
        "",
        f"- machine: {m['cores']} cores, {m['cpu']}",
        f"- Python {m['python']}, HiGHS (highspy) {m['highspy']}, Pyomo {m['pyomo']}, "
        f"torch {m['torch']}, OMLT {m['omlt']}, gurobipy {m['gurobipy']}, nsmlib {m['nsmlib']}",
        f"- command: `{shlex.join(['python', *sys.argv])}`",
        f"- one solver thread, mip_rel_gap 1e-4, time limit {args.time_limit:g} s per target "
        f"and peer for the whole pipeline (load, bounds, build, solve)"
        + (f"; {LONG_PROBLEM} gray: {LONG_LIMIT:g} s for {args.long_peers}" if args.long else ""),
        f"- {args.targets} target(s) of each kind per problem, seed {args.seed}; objectives "
        "re-simulated through the network; times in seconds from the start of the pipeline; "
        "medians over targets ('inf': not reached within the limit)",
        "",
    ]
    if notes:
        lines += ["Skipped:", ""] + [f"- {n}" for n in notes] + [""]
    lines += ["## Targets of issue #6", "", "```", *verdicts, "```", ""]
    lines += ["## Per problem and peer (medians)", "", *summary_table(rows), ""]
    lines += ["## Summary per peer (shifted geometric mean, shift 1 s)", ""]
    lines += [*sgm_summary(rows, args.time_limit), "", SGM_NOTE, ""]
    lines += ["## nsmlib / OMLT wall time, targets both certify", ""]
    for ours in NSMLIB_PEERS:
        if ours not in peer_names or "omlt" not in peer_names:
            continue
        rat = ratios(rows, ours)
        all_rat = [v for vs in rat.values() for v in vs]
        if rat:
            lines += [f"| problem | targets | median {ours} / omlt |", "|---|---|---|"]
            lines += [f"| {p} | {len(v)} | {np.median(v):.3g} |" for p, v in rat.items()]
            lines += ["", f"{ours}: median over all {len(all_rat)}: **{np.median(all_rat):.3g}**"]
        else:
            lines += [f"{ours}: no target was certified by both."]
        lines += [""]
    if "bab" in peer_names and "milp" in peer_names:
        lines += ["## nsmlib's branch-and-bound against HiGHS on the MILP", ""]
        lines += bab_vs_milp(rows) + [""]
    warns = cross_check(rows)
    lines += [
        "## Cross-check of the optima",
        "",
        f"{agreements(rows)} target(s) certified by two or more peers; "
        + (
            f"{len(warns)} disagreement(s) > {AGREE:g}:"
            if warns
            else f"all agree within {AGREE:g}."
        ),
        "",
    ]
    lines += [f"- {w}" for w in warns] + ([""] if warns else [])
    lines += ["## The paper's table beside ours", "", *paper.paper_table(rows, peer_names), ""]
    lines += ["<details><summary>Every row</summary>", "", "```"]
    lines += [line(r) for r in rows] + ["```", "", "</details>", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    raw = {"machine": m, "args": vars(args), "notes": notes, "verdicts": verdicts, "rows": rows}
    path.with_suffix(".json").write_text(json.dumps(raw, indent=1, default=float) + "\n")


def summarise(path: Path) -> int:
    """Print the per-peer summary of a saved run (``suite-<date>.json``)."""
    raw = json.loads(path.read_text())
    limit = float((raw.get("args") or {}).get("time_limit") or 60.0)
    print(f"{path.name}: {len(raw['rows'])} rows, time limit {limit:g} s")
    print()
    print("\n".join(sgm_summary(raw["rows"], limit)))
    print()
    print(SGM_NOTE)
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.summarise:
        return summarise(Path(args.summarise))
    rows, notes = run(args)
    verdicts = check_targets(rows, {p: ratios(rows, p) for p in NSMLIB_PEERS}, long=args.long)
    for w in cross_check(rows):
        print(w)
    print()
    print("\n".join(verdicts))
    print()
    print("\n".join(sgm_summary(rows, args.time_limit)))
    today = dt.date.today().isoformat()
    stem = f"suite-quick-{today}" if args.quick else f"suite-{today}"
    path = Path(args.out) if args.out else HERE / "results" / f"{stem}.md"
    write_report(args, rows, notes, verdicts, path)
    print(f"wrote {path} and {path.with_suffix('.json').name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
