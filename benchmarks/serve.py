"""Serving the apps to a class (``make serve``), measured by hand; never part of ``make test``.

    python benchmarks/serve.py                       # visitors 6 12 24, 60 s each
    python benchmarks/serve.py --visitors 2 4 --seconds 30 --apps 01-inversion.ipynb

It reports

* **first render per app with a warm pool**: a ``make serve`` server (``serve/voila.py``) with
  one preheated kernel per app; a headless Chromium opens each app once the pool is full, and
  the time from the request to the app's status line on screen is taken (the median of
  ``--renders`` visits);
* **memory per visitor**: the resident memory (RSS, and USS: what the kernel alone holds) of the
  kernel of each rendered app;
* **solves per minute at N visitors**: N processes, each a visitor's kernel with App 1 (the
  environment ``make serve`` gives its kernels: one thread, ``MAX_SOLVE``, the queue of one slot
  per core), solve the default case with their own seed again and again for ``--seconds``;
  the solves that finished, per minute, and the median wait in the queue and solve time.

The results go to ``benchmarks/results/serve-<date>.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "apps"))

from _served import start_served, stop_served  # noqa: E402

APPS = [
    "01-inversion.ipynb",
    "02-material-selection.ipynb",
    "03-gap-watch.ipynb",
    "04-branching-explorer.ipynb",
    "05-robust-designs.ipynb",
]
CHROMIUM = os.environ.get("NSM_CHROMIUM", "/usr/bin/chromium")

#: one visitor: App 1 in a process with the served environment, solving in a loop
VISITOR = r"""
import json, sys, time
from pathlib import Path
from nsmlib.apps.inversion import InversionApp
seed, go = int(sys.argv[1]), Path(sys.argv[2])
app = InversionApp()
print("ready", flush=True)
while not go.exists():
    time.sleep(0.05)
until = float(go.read_text())
done, waits, solves, s = 0, [], [], seed
while time.time() < until:
    app.set_preset("simulated", seed=s)
    t0 = time.perf_counter()
    res = app.solve(blocking=True)
    total = time.perf_counter() - t0
    if time.time() > until or res is None:
        break
    done += res.status == "optimal"
    solves.append(res.seconds)
    waits.append(max(0.0, total - res.seconds))
    s += 1000
print(json.dumps({"done": done, "waits": waits, "solves": solves}), flush=True)
"""


def _rss(pid: int) -> tuple[float, float]:
    import psutil

    p = psutil.Process(pid)
    try:
        full = p.memory_full_info()
        return full.rss / 2**20, full.uss / 2**20
    except psutil.AccessDenied:
        return p.memory_info().rss / 2**20, float("nan")


def _kernel_pid(served, kernel_id: str) -> int | None:
    """The process of kernel ``kernel_id`` (its connection file is named after it)."""
    import psutil

    for pid in served.kernel_pids():
        try:
            if kernel_id in " ".join(psutil.Process(pid).cmdline()):
                return pid
        except psutil.Error:
            pass
    return None


def _pools_full(served, apps: list[str]) -> bool:
    log = served.log(100_000)
    return all(f"Kernel pool of {a} is filled" in log for a in apps)


def _settle(served, timeout_s: float = 600.0) -> None:
    """Wait until the kernels are quiet (the pool's kernels have run their notebooks: voila
    calls a pool full once its kernels started, before they ran the notebook)."""
    import psutil

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        procs = []
        for pid in served.kernel_pids():
            try:
                p = psutil.Process(pid)
                p.cpu_percent(None)
                procs.append(p)
            except psutil.Error:
                pass
        time.sleep(1.0)
        busy = 0.0
        for p in procs:
            try:
                busy += p.cpu_percent(None)
            except psutil.Error:
                pass
        if busy < 10.0:
            return


def first_render(apps: list[str], renders: int, work: Path, plain: bool = False) -> dict:
    """Median seconds from the request to the status line on screen and to the first figure
    drawn, per app; kernel RSS.  ``plain``: every figure carries plotly's widget code in its
    state, as before ``nsmlib.plots._widget`` (the comparison, measured in the same run)."""
    from playwright.sync_api import sync_playwright

    extra = {"NSM_PLAIN_WIDGETS": "1"} if plain else {}
    served = start_served(work, NSM_IDLE="600", NSM_POOL="1", NSM_PREHEAT_DENY="", **extra)
    out: dict = {"render_s": {}, "figure_s": {}, "rss_mb": [], "uss_mb": []}
    pw = sync_playwright().start()
    browser = pw.chromium.launch(
        executable_path=CHROMIUM,
        args=[
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
        ],
    )
    try:
        for app in apps:
            times, figures = [], []
            for _ in range(renders):
                deadline = time.monotonic() + 600
                while not _pools_full(served, apps) and time.monotonic() < deadline:
                    time.sleep(0.5)
                time.sleep(2.0)  # the refill after the last visit has started
                _settle(served)
                ctx = browser.new_context(viewport={"width": 1280, "height": 900})
                page = ctx.new_page()
                t0 = time.perf_counter()
                page.goto(f"{served.url}/voila/render/{app}?token={served.token}", timeout=600_000)
                page.wait_for_selector(".nsm-status", state="visible", timeout=600_000)
                times.append(time.perf_counter() - t0)
                page.wait_for_selector(".js-plotly-plot .main-svg", timeout=600_000)
                figures.append(time.perf_counter() - t0)
                kid = page.evaluate(
                    "() => JSON.parse(document.getElementById('jupyter-config-data')"
                    ".textContent).kernelId"
                )
                pid = _kernel_pid(served, kid)
                if pid is not None:
                    rss, uss = _rss(pid)
                    out["rss_mb"].append(rss)
                    out["uss_mb"].append(uss)
                served.get(f"/api/kernels/{kid}")
                ctx.close()
                print(f"  {app}: status {times[-1]:.2f} s, figure {figures[-1]:.2f} s", flush=True)
            out["render_s"][app] = statistics.median(times)
            out["figure_s"][app] = statistics.median(figures)
    finally:
        browser.close()
        pw.stop()
        stop_served(served)
    return out


def throughput(n: int, seconds: float, max_solve: float, slots: int, work: Path) -> dict:
    """Solves per minute held by ``n`` visitors that solve App 1's default case in a loop."""
    qdir = Path(tempfile.mkdtemp(prefix="queue-", dir=work))
    go = work / f"go-{n}"
    env = dict(os.environ)
    env.update(
        NSM_SERVED="1",
        NSM_MAX_SOLVE=f"{max_solve:g}",
        NSM_SOLVE_SLOTS=str(slots),
        NSM_QUEUE_DIR=str(qdir),
        OMP_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        MPLBACKEND="Agg",
    )
    procs = []
    for i in range(n):
        procs.append(
            subprocess.Popen(
                [sys.executable, "-c", VISITOR, str(i + 1), str(go)],
                env=env,
                stdout=subprocess.PIPE,
                text=True,
            )
        )
    for p in procs:
        line = p.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"a visitor did not start: {line!r}")
    rss = [_rss(p.pid)[0] for p in procs]
    tmp = go.with_suffix(".tmp")
    tmp.write_text(str(time.time() + seconds))  # the deadline, once everyone is ready
    tmp.rename(go)
    results = []
    for p in procs:
        out, _ = p.communicate(timeout=seconds + max_solve + 600)
        results.append(json.loads(out.strip().splitlines()[-1]))
    done = sum(r["done"] for r in results)
    waits = [w for r in results for w in r["waits"]]
    solves = [s for r in results for s in r["solves"]]
    return {
        "visitors": n,
        "solves_per_min": done * 60.0 / seconds,
        "median_wait_s": statistics.median(waits) if waits else float("nan"),
        "median_solve_s": statistics.median(solves) if solves else float("nan"),
        "visitor_rss_mb": statistics.median(rss),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--visitors", type=int, nargs="*", default=[6, 12, 24])
    ap.add_argument("--seconds", type=float, default=60.0, help="length of each load level")
    ap.add_argument("--apps", nargs="+", default=APPS)
    ap.add_argument("--renders", type=int, default=1, help="visits per app (median)")
    ap.add_argument("--max-solve", type=float, default=60.0)
    ap.add_argument("--slots", type=int, default=len(os.sched_getaffinity(0)))
    ap.add_argument("--skip-render", action="store_true")
    ap.add_argument(
        "--compare-plain", action="store_true", help="also render with plain FigureWidgets"
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=REPO / "benchmarks" / "results" / f"serve-{dt.date.today().isoformat()}.md",
    )
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="nsm-serve-bench-"))
    started = time.time()
    render = plain = None
    if not args.skip_render:
        print("first render per app, warm pool:", flush=True)
        render = first_render(args.apps, args.renders, work)
        if args.compare_plain:
            print("the same with plain FigureWidgets (the widget code in every figure):")
            plain = first_render(args.apps, args.renders, work, plain=True)
    levels = []
    for n in args.visitors:
        print(f"{n} visitors for {args.seconds:g} s ...", flush=True)
        levels.append(throughput(n, args.seconds, args.max_solve, args.slots, work))
        print(f"  {levels[-1]}", flush=True)

    cores = len(os.sched_getaffinity(0))
    lines = [
        f"# Serving the apps: {dt.date.today().isoformat()}",
        "",
        f"`python benchmarks/serve.py {' '.join(argv if argv is not None else sys.argv[1:])}`"
        f" on this machine: {cores} cores, "
        f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB,"
        f" Python {platform.python_version()}; {time.time() - started:.0f} s in all.",
        "",
    ]
    if render is not None:
        lines += [
            "## First render with a warm pool (seconds from the request)",
            "",
            "A fresh browser context per visit (nothing cached); *status*: the app's status"
            " line on screen (the controls work), *figure*: its first plotly figure drawn."
            + (
                " *Plain*: the same server with every figure carrying plotly's widget code in"
                " its state (`NSM_PLAIN_WIDGETS=1`, as before), measured in the same run."
                if plain
                else ""
            ),
            "",
            "| app | status | figure |" + (" plain: status | plain: figure |" if plain else ""),
            "|---|---:|---:|" + ("---:|---:|" if plain else ""),
            *[
                f"| {a} | {s:.2f} | {render['figure_s'][a]:.2f} |"
                + (f" {plain['render_s'][a]:.2f} | {plain['figure_s'][a]:.2f} |" if plain else "")
                for a, s in render["render_s"].items()
            ],
            "",
            "Kernel of a visitor (a rendered app): RSS median "
            f"{statistics.median(render['rss_mb']):.0f} MiB (max {max(render['rss_mb']):.0f}),"
            " USS median "
            f"{statistics.median(render['uss_mb']):.0f} MiB.",
            "",
        ]
    lines += (
        []
        if not levels
        else [
            f"## Solves per minute (App 1 default case, own seeds, {args.slots} slots,"
            f" one thread each, {args.seconds:g} s per level)",
            "",
            "| visitors | certified solves / min | median wait: queue + model (s) |"
            " median solve (s) | visitor RSS (MiB) |",
            "|---:|---:|---:|---:|---:|",
            *[
                f"| {r['visitors']} | {r['solves_per_min']:.1f} | {r['median_wait_s']:.2f} |"
                f" {r['median_solve_s']:.2f} | {r['visitor_rss_mb']:.0f} |"
                for r in levels
            ],
            "",
        ]
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
