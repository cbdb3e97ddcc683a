"""Cold start (issue #15): whole ``nsmlib invert`` processes against OMLT + HiGHS processes.

Run by hand, never by ``make test``::

    python benchmarks/coldstart.py [--repo PATH] [--repeats N] [--label L] [--out PATH]

The issue's targets: a cold ``nsmlib invert`` on a 3-input toy net within 1.0 s of wall clock
and within 0.3 of the OMLT + HiGHS process on the same problem; a warm ``nsmlib.invert`` call
on ``demo-peaks-2`` within 0.05 s.  This script

- builds seeded toy nets into a temporary folder (``random_mlp(sizes, seed=0)``, then
  ``nsmlib.io.export.to_onnx``): 3 -> [20, 20] -> 5 and 6 -> [32, 32] -> 8, each with a reachable
  target (F at a seeded random design) and an unreachable one (that plus a seeded perturbation),
  box [0, 1]^n.  The measured checkout's nsmlib builds them; the report gives a hash of their
  weights, to check that two checkouts measured the same nets;
- times whole processes (wall clock, ``--repeats`` runs after one untimed warm-up, median and
  min): ``python -m nsmlib invert model.onnx --target=... --json --time-limit 60``, and the peer:
  a standalone script that reads the same ``.onnx`` with ``onnx``, builds OMLT's network from its
  weights as ``benchmarks/peers.py`` does (``InputLayer`` + ``DenseLayer``, the box as input
  bounds), formulates ``FullSpaceNNFormulation`` with the L1 objective in Pyomo and solves it with
  Pyomo's HiGHS interface (time limit 60 s, ``mip_rel_gap`` 1e-4, HiGHS's default threads, as
  the command line's) and prints the objective.  Both objectives are re-simulated in float64;
  they must agree within 1e-5 (absolute or relative);
- times the warm API call: in one process, ``nsmlib.invert`` on the shipped ``demo-peaks-2``
  with a reachable target, 1 warm-up then the median of 20 (the same target each time, and a
  fresh seeded target each time), then again in a process with ``OMP_NUM_THREADS=1``;
- profiles the imports: ``python -X importtime -c "import nsmlib"`` and ``"import nsmlib.cli"``
  and the whole ``nsmlib invert`` command on the 3-input net (the total, the top 12 modules by
  cumulative time, and whether torch, pyomo, dask, onnx or plotly come in).

Every process runs with ``cwd=PATH`` and ``PYTHONPATH=PATH`` (``--repo``, default this
checkout), and this interpreter, its bytecode cached in a temporary ``PYTHONPYCACHEPREFIX``
(``PYTHONDONTWRITEBYTECODE`` dropped: an installed package has its ``.pyc`` files; the floors
show ``import nsmlib`` without them too).  The report
(``benchmarks/results/coldstart-<date>[-label].md``, raw figures in the ``.json``) has the machine
line of ``suite.py``, the load average, the pass/fail lines and the tables.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

NETS = ((3, [20, 20], 5), (6, [32, 32], 8))
TIME_LIMIT = 60.0
AGREE = 1e-5
WARM_CALLS = 20
HEAVY = ("torch", "pyomo", "dask", "onnx", "plotly")
ALSO = ("scipy", "highspy", "distributed", "matplotlib", "pandas", "omlt", "tqdm")
TOP = 12
#: the issue's limits
COLD_S, COLD_RATIO, WARM_S = 1.0, 0.3, 0.05

#: The peer as its own process: OMLT + Pyomo + HiGHS on the ``.onnx`` (``benchmarks/peers.py``'s
#: ``omlt_network`` and ``omlt_model`` on a plain box).  argv: model, target JSON, time limit.
PEER_SCRIPT = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import onnx
from onnx import helper, numpy_helper
import pyomo.environ as pyo
from omlt import OmltBlock
from omlt.neuralnet import FullSpaceNNFormulation, NetworkDefinition
from omlt.neuralnet.layer import DenseLayer, InputLayer
from pyomo.contrib.solver.common.results import TerminationCondition
from pyomo.contrib.solver.solvers.highs import Highs

path, target, limit = sys.argv[1], np.asarray(json.loads(sys.argv[2]), float), float(sys.argv[3])
t_import = time.perf_counter() - t0
model = onnx.load(path)
init = {t.name: numpy_helper.to_array(t).astype(float) for t in model.graph.initializer}
layers = []  # [weight (out, in), bias, relu]
for node in model.graph.node:
    if node.op_type == "Gemm":
        att = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        w, b = init[node.input[1]], init[node.input[2]]
        w = w if att.get("transB", 0) else w.T
        layers.append([att.get("alpha", 1.0) * w, att.get("beta", 1.0) * b, False])
    elif node.op_type == "Relu":
        layers[-1][2] = True
    else:
        raise SystemExit(f"unexpected ONNX node {node.op_type}")
n = layers[0][0].shape[1]
nd = NetworkDefinition(scaled_input_bounds={i: (0.0, 1.0) for i in range(n)})
prev = InputLayer([n])
nd.add_layer(prev)
for w, b, relu in layers:
    dense = DenseLayer([w.shape[1]], [w.shape[0]], w.T, b, activation="relu" if relu else "linear")
    nd.add_layer(dense)
    nd.add_edge(prev, dense)
    prev = dense
m = pyo.ConcreteModel()
m.nn = OmltBlock()
m.nn.build_formulation(FullSpaceNNFormulation(nd))
outs, ins = list(m.nn.outputs.keys()), list(m.nn.inputs.keys())
t = [float(v) for v in target]
K = len(outs)
m.e = pyo.Var(range(K), within=pyo.NonNegativeReals)
m.e_up = pyo.Constraint(range(K), rule=lambda bl, k: bl.e[k] >= bl.nn.outputs[outs[k]] - t[k])
m.e_dn = pyo.Constraint(range(K), rule=lambda bl, k: bl.e[k] >= t[k] - bl.nn.outputs[outs[k]])
m.obj = pyo.Objective(expr=sum(m.e[k] for k in range(K)))
t_build = time.perf_counter() - t0 - t_import
res = Highs().solve(
    m, time_limit=limit, rel_gap=1e-4, load_solutions=False,
    raise_exception_on_nonoptimal_result=False,
)
x = None
try:
    res.solution_loader.load_vars()
    x = np.clip([m.nn.inputs[i].value for i in ins], 0.0, 1.0)
except Exception:
    pass
obj = None
if x is not None:
    h = np.asarray(x, float)
    for w, b, relu in layers:
        h = w @ h + b
        h = np.maximum(h, 0.0) if relu else h
    obj = float(np.abs(h - target).sum())
term = res.termination_condition
print(json.dumps({
    "status": "optimal" if term == TerminationCondition.convergenceCriteriaSatisfied
    else term.name,
    "objective": obj,
    "solver_objective": res.incumbent_objective,
    "bound": res.objective_bound,
    "import_s": t_import,
    "build_s": t_build,
    "seconds": time.perf_counter() - t0,
}))
"""

#: The warm API call in one process.  argv: calls.
WARM_SCRIPT = r"""
import json, sys, time
import numpy as np
import nsmlib
from nsmlib import surrogates

calls = int(sys.argv[1])
s = surrogates.load("demo-peaks-2")
net, cons = s.network, s.design_constraints()
rng = np.random.default_rng(0)
designs = s.lower + (s.upper - s.lower) * rng.random((calls + 1, net.input_size))
targets = net.forward(designs)


def timed(t):
    t0 = time.perf_counter()
    r = nsmlib.invert(net, t, s.lower, s.upper, **cons)
    return time.perf_counter() - t0, r


out = {"nsmlib": nsmlib.__file__, "shape": [net.input_size, *net.hidden_sizes, net.output_size],
       "constraints": sorted(cons)}
for case, pick in (("same target", lambda j: targets[0]), ("fresh target", lambda j: targets[j])):
    timed(pick(0))  # the warm-up
    rows = [timed(pick(j + 1)) for j in range(calls)]
    out[case] = {
        "seconds": [sec for sec, _ in rows],
        "statuses": sorted({r.status for _, r in rows}),
        "methods": sorted({r.method for _, r in rows}),
        "max_objective": max(float(r.objective) for _, r in rows),
    }
print(json.dumps(out))
"""


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repo", type=Path, default=HERE.parent, help="checkout to measure")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per process (default 5)")
    ap.add_argument("--label", default="", help="a word for the report's title (e.g. before)")
    ap.add_argument("--out", type=Path, default=None, help="report path")
    args = ap.parse_args(argv)
    args.repo = args.repo.resolve()
    if args.out is None:
        tail = f"-{args.label}" if args.label else ""
        args.out = HERE / "results" / f"coldstart-{dt.date.today().isoformat()}{tail}.md"
    return args


#: Where the children keep their bytecode (set by :func:`main`): an installed package has its
#: ``.pyc`` files, and ``PYTHONDONTWRITEBYTECODE`` would make every process compile nsmlib anew.
PYCACHE: dict = {"prefix": None}


def environment(repo: Path, **extra: str) -> dict:
    """The children's environment: ``PYTHONPATH`` the checkout, bytecode cached outside it."""
    drop = ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PYTHONPATH"] = str(repo)
    if PYCACHE["prefix"]:
        env["PYTHONPYCACHEPREFIX"] = str(PYCACHE["prefix"])
    env.update(extra)
    return {k: v for k, v in env.items() if v is not None}


def launch(cmd: list[str], repo: Path, timeout: float = 600.0, **extra) -> tuple[float, object]:
    """Wall seconds of one whole process and its completed run (``extra``: environment
    variables on top of :func:`environment`'s, ``None`` to drop one)."""
    env = environment(repo, **extra)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True, timeout=timeout)
    return time.perf_counter() - t0, p


def last_json(text: str) -> dict:
    for ln in reversed(text.strip().splitlines()):
        try:
            return json.loads(ln)
        except json.JSONDecodeError:
            continue
    raise ValueError(f"no JSON line in: {text[-300:]!r}")


def stats(secs: list[float]) -> dict:
    return {"median": statistics.median(secs), "min": min(secs), "runs": secs}


def agree(a, b) -> bool:
    if a is None or b is None:
        return False
    return abs(a - b) <= AGREE or abs(a - b) <= AGREE * max(abs(a), abs(b))


# -- the toy nets --------------------------------------------------------------------------------
def build_cases(folder: Path) -> list[dict]:
    """The seeded nets as ``.onnx`` files, and two targets each."""
    from nsmlib import random_mlp
    from nsmlib.io import read_network
    from nsmlib.io.export import to_onnx

    cases = []
    for n, hidden, k in NETS:
        sizes = [n, *hidden, k]
        name = "-".join(map(str, sizes))
        path = folder / f"toy-{name}.onnx"
        to_onnx(random_mlp(sizes, seed=0), path)
        net = read_network(path)  # the float32 weights of the file, as both processes see them
        digest = hashlib.sha256(
            b"".join(np.ascontiguousarray(x).tobytes() for ly in net.layers
                     for x in (ly.weight, ly.bias))
        ).hexdigest()[:12]  # fmt: skip
        rng = np.random.default_rng(0)
        x = rng.random(n)
        y = net.forward(x)
        u = np.linspace(0.0, 1.0, k)
        bump = sum(rng.normal() / f * np.sin(2 * np.pi * f * u + rng.uniform(0, 2 * np.pi))
                   for f in (1, 2, 3))  # fmt: skip
        bump = bump / max(np.abs(bump).max(), 1e-12)
        far = y + 0.05 * max(float(np.ptp(y)), 1e-3) * bump
        for kind, t in (("reachable", y), ("unreachable", far)):
            cases.append({"net": name, "path": path, "kind": kind, "target": t, "hash": digest})
    return cases


# -- the timings ---------------------------------------------------------------------------------
def cold(cases: list[dict], repo: Path, repeats: int, folder: Path) -> list[dict]:
    peer = folder / "omlt_peer.py"
    peer.write_text(PEER_SCRIPT)
    out = []
    for c in cases:
        tgt = ",".join(repr(float(v)) for v in c["target"])
        ours = [sys.executable, "-m", "nsmlib", "invert", str(c["path"]), f"--target={tgt}",
                "--json", "--time-limit", f"{TIME_LIMIT:g}"]  # fmt: skip
        theirs = [sys.executable, str(peer), str(c["path"]),
                  json.dumps([float(v) for v in c["target"]]), f"{TIME_LIMIT:g}"]  # fmt: skip
        runs = {"nsmlib": [], "omlt": []}
        last = {}
        for j in range(repeats + 1):  # run 0: the untimed warm-up (bytecode, file cache)
            order = (("nsmlib", ours), ("omlt", theirs))
            for who, cmd in order if j % 2 == 0 else order[::-1]:
                secs, p = launch(cmd, repo)
                if p.returncode != 0:
                    raise RuntimeError(f"{who} exited {p.returncode}: {p.stderr[-800:]}")
                last[who] = last_json(p.stdout)
                if j:
                    runs[who].append(secs)
        a, b = last["nsmlib"], last["omlt"]
        row = {
            "net": c["net"],
            "kind": c["kind"],
            "hash": c["hash"],
            "nsmlib": stats(runs["nsmlib"]),
            "omlt": stats(runs["omlt"]),
            "nsmlib_status": a["status"],
            "nsmlib_objective": a["objective"],
            "nsmlib_method": a.get("method"),
            "nsmlib_inner_s": a.get("seconds"),
            "omlt_status": b["status"],
            "omlt_objective": b["objective"],
            "omlt_inner_s": b["seconds"],
            "omlt_import_s": b["import_s"],
            "agree": agree(a["objective"], b["objective"]),
        }
        row["ratio"] = row["nsmlib"]["median"] / row["omlt"]["median"]
        row["ratio_min"] = row["nsmlib"]["min"] / row["omlt"]["min"]
        print(
            f"{row['net']:<12} {row['kind']:<11} nsmlib {row['nsmlib_status']} "
            f"{row['nsmlib_objective']:.8g} median {row['nsmlib']['median']:.3f} s | omlt "
            f"{row['omlt_status']} {row['omlt_objective']:.8g} median {row['omlt']['median']:.3f}"
            f" s | ratio {row['ratio']:.3f} | agree {row['agree']}",
            flush=True,
        )
        out.append(row)
        c["argv"] = ours[1:]
    return out


def floors(repo: Path, repeats: int) -> dict:
    """Wall seconds of ``python -c pass`` and ``python -c "import nsmlib"`` (also without
    nsmlib's bytecode: every process compiles its sources)."""
    out = {}
    cases = (
        ("python -c pass", "pass", {}),
        ("import nsmlib", "import nsmlib", {}),
        ("import nsmlib.cli", "import nsmlib.cli", {}),
        ("import nsmlib, no bytecode written or read for nsmlib", "import nsmlib",
         {"PYTHONDONTWRITEBYTECODE": "1", "PYTHONPYCACHEPREFIX": None}),
    )  # fmt: skip
    for label, code, extra in cases:
        runs = [launch([sys.executable, "-c", code], repo, **extra)[0] for _ in range(repeats + 1)]
        out[label] = stats(runs[1:])
    return out


def warm(repo: Path, folder: Path, **extra) -> dict:
    script = folder / "warm_call.py"
    script.write_text(WARM_SCRIPT)
    _, p = launch([sys.executable, str(script), str(WARM_CALLS)], repo, **extra)
    if p.returncode != 0:
        raise RuntimeError(f"the warm call exited {p.returncode}: {p.stderr[-800:]}")
    return last_json(p.stdout)


def parse_importtime(text: str) -> list[dict]:
    """``{"module", "depth", "self_s", "cum_s"}`` per line of ``-X importtime``'s stderr."""
    out = []
    for ln in text.splitlines():
        if not ln.startswith("import time:") or "self [us]" in ln:
            continue
        self_us, cum_us, name = ln.split(":", 1)[1].split("|", 2)
        depth = (len(name) - len(name.lstrip()) - 1) // 2
        out.append({"module": name.strip(), "depth": depth, "self_s": int(self_us) / 1e6,
                    "cum_s": int(cum_us) / 1e6})  # fmt: skip
    return out


def importtime(repo: Path, repeats: int, commands: dict | None = None) -> dict:
    """Per statement (and per command of ``commands``: label -> interpreter arguments): the run
    of median total import time, its top modules, the heavy ones."""
    out = {}
    todo = {s: ["-c", s] for s in ("import nsmlib", "import nsmlib.cli")} | (commands or {})
    for stmt, argv in todo.items():
        runs = []
        for j in range(repeats + 1):
            wall, p = launch([sys.executable, "-X", "importtime", *argv], repo)
            if p.returncode != 0:
                raise RuntimeError(f"{stmt} exited {p.returncode}: {p.stderr[-800:]}")
            mods = parse_importtime(p.stderr)
            if j:
                runs.append((sum(m["self_s"] for m in mods), wall, mods))
        runs.sort(key=lambda r: r[0])
        total, wall, mods = runs[len(runs) // 2]
        tops = {m["module"].split(".")[0] for m in mods}
        out[stmt] = {
            "total_s": total,
            "totals": sorted(r[0] for r in runs),
            "wall_s": wall,
            "modules": len(mods),
            "top": sorted(mods, key=lambda m: -m["cum_s"])[:TOP],
            "heavy": {h: h in tops for h in HEAVY},
            "also": {h: h in tops for h in ALSO},
        }
    return out


# -- the report ----------------------------------------------------------------------------------
def verdict(name: str, value: float, limit: float, unit: str = " s") -> str:
    ok = value <= limit
    return f"{'PASS' if ok else 'FAIL'}  {name}: {value:.3g}{unit} (target <= {limit:g}{unit})"


def verdicts(rows: list[dict], warm_out: dict) -> list[str]:
    out = []
    for r in rows:
        if not r["net"].startswith("3-"):
            continue
        tag = f"cold nsmlib invert, {r['net']} {r['kind']}"
        out.append(verdict(tag + ", median wall", r["nsmlib"]["median"], COLD_S))
        out.append(verdict(tag + ", median nsmlib / OMLT + HiGHS", r["ratio"], COLD_RATIO, ""))
    med = statistics.median(warm_out["same target"]["seconds"])
    out.append(verdict(f"warm nsmlib.invert on demo-peaks-2, median of {WARM_CALLS}", med, WARM_S))
    bad = [r for r in rows if not r["agree"]]
    out.append(
        f"{'PASS' if not bad else 'FAIL'}  both reach the same objective within {AGREE:g}: "
        f"{len(rows) - len(bad)}/{len(rows)} cases"
    )
    return out


def machine_line() -> str:
    """The machine from ``suite.machine`` of the measured checkout (its ``git describe``)."""
    try:
        from benchmarks.suite import machine
    except ImportError as exc:  # a checkout without the suite
        return f"{os.cpu_count()} cores (benchmarks.suite not importable: {exc})"
    m = machine()
    line = (
        f"{m['cores']} cores, {m['cpu']}; Python {m['python']}, highspy {m['highspy']}, "
        f"Pyomo {m['pyomo']}, OMLT {m['omlt']}, torch {m['torch']}, nsmlib {m['nsmlib']}"
    )
    return line


def _shown(path) -> str:
    """``path`` as the report shows it: relative to the checkout (no machine's paths)."""
    try:
        return str(Path(path).resolve().relative_to(HERE.parent)) or "."
    except ValueError:
        return Path(str(path)).name


def report(args, mline, where, rows, fl, warm_out, imp, lines_v) -> list[str]:
    title = f"# Cold start (issue #15){', ' + args.label if args.label else ''}, "
    argv = ["python", "benchmarks/coldstart.py", *sys.argv[1:]]
    out = [
        title + dt.date.today().isoformat(),
        "",
        f"- machine: {mline}",
        f"- checkout: `{_shown(args.repo)}` (nsmlib imported from `{_shown(where)}`)",
        f"- command: `{shlex.join(argv)}`",
        f"- interpreter `{_shown(sys.executable)}`; every process with cwd and PYTHONPATH the "
        "checkout, "
        "its bytecode cached in a temporary PYTHONPYCACHEPREFIX (as an installed package has "
        "it; PYTHONDONTWRITEBYTECODE dropped); "
        f"wall clock of the whole process; {args.repeats} timed runs after one untimed warm-up "
        "run, nsmlib and the peer alternating; load average (1, 5, 15 min) at the start "
        f"{args.load_start}, at the end {load()}",
        f"- nsmlib: `python -m nsmlib invert model.onnx --target=... --json --time-limit "
        f"{TIME_LIMIT:g}` (box [0, 1]^n by default)",
        "- peer: one process that imports onnx, OMLT and Pyomo, reads the same `.onnx`, builds "
        "OMLT's network from its weights (as `benchmarks/peers.py`), `FullSpaceNNFormulation` "
        f"with the L1 objective, HiGHS through Pyomo (time limit {TIME_LIMIT:g} s, mip_rel_gap "
        "1e-4, HiGHS's default threads), prints the objective",
        "- toy nets: `random_mlp(sizes, seed=0)` written by `to_onnx`; reachable target F(x) at "
        "x ~ U[0, 1]^n (seed 0), unreachable: that plus a seeded smooth perturbation of 5 % of "
        "the prediction's range; both objectives re-simulated in float64",
        "",
        "## Targets of issue #15",
        "",
        "```",
        *lines_v,
        "```",
        "",
        "## Cold processes (seconds, wall clock)",
        "",
        "| net | target | nsmlib status | nsmlib method | nsmlib median | nsmlib min | in-process "
        "| OMLT + HiGHS status | peer median | peer min | peer imports | ratio (medians) "
        "| ratio (mins) | objective | agree |",
        "|" + "---|" * 15,
    ]
    for r in rows:
        out.append(
            f"| {r['net']} | {r['kind']} | {r['nsmlib_status']} | {r['nsmlib_method']} "
            f"| {r['nsmlib']['median']:.3f} | {r['nsmlib']['min']:.3f} "
            f"| {r['nsmlib_inner_s']:.3f} | {r['omlt_status']} | {r['omlt']['median']:.3f} "
            f"| {r['omlt']['min']:.3f} | {r['omlt_import_s']:.3f} | **{r['ratio']:.3f}** "
            f"| {r['ratio_min']:.3f} | {r['nsmlib_objective']:.8g} / {r['omlt_objective']:.8g} "
            f"| {'yes' if r['agree'] else 'NO'} |"
        )
    out += [
        "",
        "'in-process': nsmlib's own `seconds` of the solve (its JSON); 'peer imports': the "
        "peer's seconds to import numpy, onnx, Pyomo and OMLT. Net weights (sha256 of the float64 "
        "weights, first 12): " + ", ".join(sorted({f"{r['net']} `{r['hash']}`" for r in rows})),
        "",
        "Floors, same interpreter and environment:",
        "",
        "| process | median s | min s |",
        "|---|---|---|",
        *[f"| `{k}` | {v['median']:.3f} | {v['min']:.3f} |" for k, v in fl.items()],
        "",
        f"## Warm API call: `nsmlib.invert` on demo-peaks-2 (shape {warm_out['shape']})",
        "",
        "| target | median s | min s | max s | statuses | methods | largest objective |",
        "|---|---|---|---|---|---|---|",
    ]
    variants = [(case, warm_out[case]) for case in ("same target", "fresh target")]
    if "one thread" in warm_out:
        variants += [(f"{c}, OMP_NUM_THREADS=1", warm_out["one thread"][c])
                     for c in ("same target", "fresh target")]  # fmt: skip
    for case, w in variants:
        out.append(
            f"| {case} | {statistics.median(w['seconds']):.4f} | {min(w['seconds']):.4f} "
            f"| {max(w['seconds']):.4f} | {', '.join(w['statuses'])} | {', '.join(w['methods'])} "
            f"| {w['max_objective']:.3g} |"
        )
    out += [
        "",
        f"One process; `surrogates.load('demo-peaks-2')`, targets F(x) at x ~ U(box) (seed 0); "
        f"1 warm-up call, then {WARM_CALLS} timed ones, with the first target every time or a "
        "new one every time; then the same in a second process with OMP_NUM_THREADS=1 (torch's "
        "and OpenMP's threads: on a loaded machine their default pool can cost far more than the "
        f"solve). Design constraints: {', '.join(warm_out['constraints']) or 'none'}.",
        "",
        "## Import time (`python -X importtime`)",
        "",
    ]
    for stmt, v in imp.items():
        heavy = ", ".join(f"{h} {'YES' if on else 'no'}" for h, on in v["heavy"].items())
        also = ", ".join(h for h, on in v["also"].items() if on) or "none"
        out += [
            f"### `{stmt}`",
            "",
            f"- total (sum of self times) {v['total_s']:.3f} s, the median of "
            f"{', '.join(f'{t:.3f}' for t in v['totals'])}; that run's process wall "
            f"{v['wall_s']:.3f} s; {v['modules']} modules",
            f"- imported: {heavy}; also {also}",
            "",
            "| module | depth | cumulative s | self s |",
            "|---|---|---|---|",
            *[
                f"| `{m['module']}` | {m['depth']} | {m['cum_s']:.3f} | {m['self_s']:.4f} |"
                for m in v["top"]
            ],
            "",
        ]
    return out


def load() -> str:
    return ", ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    args = parse_args(argv)
    args.load_start = load()
    # the measured checkout first: its nsmlib builds the nets (the report gives their hashes)
    # and its suite describes the machine, so a half-edited checkout here does not matter
    sys.path.insert(0, str(args.repo))
    mline = machine_line()
    print(f"machine: {mline}\ncheckout: {args.repo}", flush=True)
    _, p = launch([sys.executable, "-c", "import nsmlib; print(nsmlib.__file__)"], args.repo)
    where = p.stdout.strip()
    if p.returncode != 0 or not Path(where).resolve().is_relative_to(args.repo):
        print(f"nsmlib does not import from {args.repo}: {where or p.stderr[-500:]}")
        return 2
    with tempfile.TemporaryDirectory(prefix="nsmlib-coldstart-") as tmp:
        folder = Path(tmp)
        PYCACHE["prefix"] = folder / "pycache"
        cases = build_cases(folder)
        rows = cold(cases, args.repo, args.repeats, folder)
        fl = floors(args.repo, args.repeats)
        warm_out = warm(args.repo, folder)
        warm_out["one thread"] = warm(args.repo, folder, OMP_NUM_THREADS="1")
        first = cases[0]  # the whole command on the 3-input net, reachable target
        label = f"python -m nsmlib invert {first['path'].name} --target=... --json"
        imp = importtime(args.repo, args.repeats, {label: first["argv"]})
    lines_v = verdicts(rows, warm_out)
    print("\n".join(lines_v))
    lines = report(args, mline, where, rows, fl, warm_out, imp, lines_v)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    raw = {"machine": mline, "repo": _shown(args.repo), "rows": rows, "floors": fl,
           "warm": warm_out, "importtime": imp}  # fmt: skip
    text = json.dumps(raw, indent=1, default=str).replace(str(HERE.parent) + "/", "")
    args.out.with_suffix(".json").write_text(text + "\n")
    print(f"wrote {args.out} and {args.out.with_suffix('.json').name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
