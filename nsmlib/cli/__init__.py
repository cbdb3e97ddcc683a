"""The ``nsmlib`` command line (also ``python -m nsmlib``).

::

    nsmlib invert MODEL --target TARGET [--lower L] [--upper U] [--bounds BOUND_METHOD]
                  [--time-limit S] [--threads N] [--mip-gap G] [--select D] [--grid K]
                  [--sum S] [--method SOLVE_METHOD] [--json] [--html REPORT.html]
    nsmlib bounds MODEL [--method BOUND_METHOD] [--select D] [--grid K] [--sum S]
                  [--t-max S] [--workers N | --scheduler ADDR] [--json]
    nsmlib robustness MODEL --design X --target T --eps E [--relative] [--lower L] [--upper U]
                      [--time-limit S] [--threads N] [--method auto|bab|milp] [--json]
    nsmlib batch MODEL --targets FILE --out RESULTS.jsonl [--workers N | --scheduler ADDR]
                 [every option of invert]
    nsmlib surrogates [--json]

``BOUND_METHOD`` is a name of :data:`nsmlib.bounds.BOUND_METHODS` (``auto``, ``ibp``,
``crown``, ``lp``, ``milp``), ``SOLVE_METHOD`` one of :data:`nsmlib.methods.METHODS` (``auto``,
``milp``, ``bab``, ``enumeration``, ``decomposition``), and ``MODEL`` a file that a reader of
:data:`nsmlib.io.FILE_READERS` takes (by its suffix) or a shipped surrogate's name: the choices
and the help are read from those registries each time the parser is built
(:func:`build_parser`), so an entry added in Python is offered with no other edit.
:func:`readme_tables` writes the README's tables of the three registries.

Exit statuses: ``0`` the command ran (whatever the certificate: read ``status``), ``1`` the
design constraints admit no design (``status: "infeasible"``), ``2`` bad input (one line on
stderr, and with ``--json`` one object ``{"status": "error", "message": ...}`` on stdout, for
argument errors too), ``3`` an internal error (a bug: the same one line and JSON object),
``130`` interrupted (SIGINT, Ctrl-C: the best design so far is printed as usual, with status
``interrupted``; a batch keeps every line written and prints its summary).
``NSMLIB_PROGRESS=1`` writes each progress event of a solve as one line on stderr.
Negative numbers may follow an option directly (``--target -0.1,0.2``).

``invert --html REPORT.html`` also writes a standalone HTML report of the result
(:mod:`nsmlib.report`: certificate, figures, design table; a shipped surrogate's input names and
output axis label it); with ``--json`` the object gets ``"report": PATH``.  A path that cannot
be written is bad input (exit ``2``), found before the solve.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from nsmlib import validate
from nsmlib.cli.options import (
    LazyChoices,
    add_cluster_options,
    add_invert_options,
    bound_methods,
    bounds_help,
    model_help,
    readme_tables,
    worst_methods,
)
from nsmlib.errors import DimensionError, InputError, NsmlibError

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INFEASIBLE",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_CERTIFIED",
    "build_parser",
    "main",
    "readme_tables",
]

EXIT_INFEASIBLE = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_NOT_CERTIFIED = 0
EXIT_INTERRUPTED = 130
"""SIGINT (Ctrl-C): the best design so far is printed with ``status: "interrupted"``."""

VALUE_OPTIONS = {
    "--target", "--lower", "--upper", "--design", "--grid", "--sum", "--eps", "--time-limit",
    "--threads", "--mip-gap", "--seed", "--select", "--t-max", "--jobs", "--workers",
}  # fmt: skip
"""Options whose value may be a negative number or a comma list starting with one."""

_JSON = {"wanted": False}


def _fail(message: str, code: int = EXIT_BAD_INPUT, prefix: str = "error") -> int:
    """The one failure contract: one line on stderr and, with ``--json``, one object."""
    sys.stderr.write(f"nsmlib: {prefix}: {message}\n")
    if _JSON["wanted"]:
        print(json.dumps({"status": "error", "message": message}))
    return code


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump, JSON when asked
        raise SystemExit(_fail(message))


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--target -0.1,0.2`` as ``--target=-0.1,0.2``: argparse would take ``-0.1,0.2`` for
    an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if tok in VALUE_OPTIONS and nxt is not None and nxt.startswith("-") and nxt[1:2] != "-":
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


_BOX_OPTIONS = {"lower bound": "--lower", "upper bound": "--upper"}


def _box(spec: str, what: str) -> np.ndarray:
    """``--lower``/``--upper`` (or ``--grid``) read as a vector; a box bound of magnitude above
    :data:`nsmlib.validate.VALUE_MAX` is refused under its option's name."""
    from nsmlib.io.vectors import read_vector

    values = read_vector(spec, what)
    if what in _BOX_OPTIONS:
        validate.magnitude(values, _BOX_OPTIONS[what])
    return values


def _check_cluster_options(args) -> None:
    """``--workers`` and ``--scheduler``, checked before any cluster starts."""
    if getattr(args, "workers", None) is not None:
        validate.count(args.workers, "--workers")
    validate.scheduler(getattr(args, "scheduler", None), "--scheduler")


def _resolve_model(spec: str):
    from nsmlib.shipped import read_network

    return read_network(spec)  # a file, or a shipped surrogate's name


def _solver_options(args) -> dict:
    """The numeric solver options, checked under their command-line names."""
    validate.threads(args.threads, "--threads")  # the solve caps it at the cores and says so
    return {
        "time_limit": validate.time_limit(args.time_limit, "--time-limit"),
        "threads": args.threads,
        "mip_gap": validate.gap(getattr(args, "mip_gap", 1e-4), "--mip-gap"),
    }


def _invert_options(args) -> dict:
    """The solve options that ``invert`` and ``batch`` share."""
    return {
        **_solver_options(args),
        "seed": validate.seed(args.seed, "--seed"),
        "method": args.method or args.solver,
        "hybrid": args.hybrid,
        "start": None if args.start == "none" else "gradient",
    }


def _progress_printer():
    """With ``NSMLIB_PROGRESS=1``, a progress callback that writes each event of the solve as
    one line on stderr (``nsmlib: progress seconds=... incumbent=... bound=... source=...``,
    flushed at once: a script driving the command sees that it is solving); else ``None``."""
    import os

    if os.environ.get("NSMLIB_PROGRESS") != "1":
        return None

    def show(pt) -> None:
        sys.stderr.write(
            f"nsmlib: progress seconds={pt.seconds:.3f} incumbent={pt.incumbent:.6g} "
            f"bound={pt.bound:.6g} source={pt.source}\n"
        )
        sys.stderr.flush()

    return show


def _cmd_invert(args) -> int:
    """``nsmlib invert``.  Ctrl-C (SIGINT) from the start of the command stops the solve at
    its next check: the best design so far is printed as usual (one JSON object with
    ``--json``) with status ``interrupted``, and the exit status is ``130``; a second Ctrl-C
    quits at once (``main``'s ``KeyboardInterrupt`` clause).  ``NSMLIB_PROGRESS=1`` writes
    each progress event on stderr (:func:`_progress_printer`)."""

    from nsmlib.io.vectors import read_vector
    from nsmlib.methods.interrupt import sigint_stops
    from nsmlib.problem import InverseProblem

    if args.html is not None:  # an unwritable report is bad input, found before the solve
        from nsmlib.report import check_report_path

        check_report_path(args.html)
    with sigint_stops() as stop:
        net = _resolve_model(args.model)
        target = validate.magnitude(read_vector(args.target, "target", matrix=True), "--target")
        if target.shape[-1] != net.output_size:
            raise DimensionError(
                f"target has {target.shape[-1]} entries but {args.model} has "
                f"{net.output_size} outputs"
            )
        opts = _invert_options(args)
        constraints = _design_kwargs(args, net.input_size)
        lower, upper = _box(args.lower, "lower bound"), _box(args.upper, "upper bound")
        problem = InverseProblem(net, target, lower, upper, args.bounds, **constraints)
        progress = _progress_printer()
        result = problem.solve(**opts, stop=stop, on_progress=progress)
    report = None
    if args.html is not None:  # written before anything is printed: a failure prints one error
        report = _write_html_report(args, net, target, result, lower, upper)
    if args.json:
        out = result.to_dict()
        if report is not None:
            out["report"] = str(report)
        print(json.dumps(out))
    else:
        print(result.summary())
        if result.status == "infeasible":
            print(result.message)
        print("x =", np.array2string(result.x, precision=6) if result.x is not None else None)
    if result.status == "infeasible":
        sys.stderr.write(f"nsmlib: {result.message}\n")
        return EXIT_INFEASIBLE
    if result.status == "interrupted":
        sys.stderr.write("nsmlib: interrupted: the best design so far is printed\n")
        return EXIT_INTERRUPTED
    return 0


def _write_html_report(args, net, target, result, lower, upper):
    """Write ``--html``: a shipped surrogate's names and axis label it, a model file gets
    ``x0, x1, ...`` and output indices; the box is the one solved over."""
    from pathlib import Path

    from nsmlib import surrogates
    from nsmlib.report import html_report, write_report

    model = str(args.model)
    named = not Path(model).suffix and not Path(model).is_file() and model in surrogates.names()
    sur = surrogates.load(model) if named else None
    page = html_report(
        result,
        target,
        title=f"nsmlib invert {sur.name if sur else Path(model).name}",
        lower=lower,
        upper=upper,
        surrogate=sur,
        network=net,
    )
    path = write_report(args.html, page)
    if not args.json:
        sys.stderr.write(f"nsmlib: report written to {path}\n")
    return path


def _design_kwargs(args, inputs: int) -> dict:
    out = {}
    if getattr(args, "select", None) is not None:
        out["select"] = validate.select(args.select, inputs, "--select")
    if getattr(args, "grid", None) is not None:
        steps = validate.grid_steps(np.ravel(_box(args.grid, "grid")), "--grid")
        if not any(steps):
            raise InputError("--grid needs at least 1 step (0 leaves every input continuous)")
        out["grid"] = np.asarray(steps)
    if getattr(args, "sum", None) is not None:
        out["total"] = validate.magnitude(args.sum, "--sum")
    return out


def _cmd_bounds(args) -> int:
    import time

    from nsmlib.bounds import compute_bounds
    from nsmlib.design import DesignSpace, InfeasibleDesignError

    net = _resolve_model(args.model)
    space = DesignSpace.create(
        net.input_size,
        _box(args.lower, "lower bound"),
        _box(args.upper, "upper bound"),
        **_design_kwargs(args, net.input_size),
    )
    t_max = validate.positive(args.t_max, "--t-max")
    _check_cluster_options(args)
    try:
        space.check_feasible()
    except InfeasibleDesignError as exc:  # the same answer as invert gives
        if args.json:
            print(json.dumps({"status": "infeasible", "message": str(exc)}))
        sys.stderr.write(f"nsmlib: {exc}\n")
        return EXIT_INFEASIBLE
    lo, up = space.bound_box()
    opts = {}
    t0 = time.perf_counter()
    if args.method == "milp" and (args.workers not in (None, 1) or args.scheduler):
        from nsmlib.scaleout import client_for

        with client_for(workers=args.workers, scheduler=args.scheduler) as client:
            opts = {"space": space, "t_max": t_max, "progress": not args.json, "client": client}
            b = compute_bounds(net, lo, up, args.method, **opts)
    else:
        if args.method == "milp":
            opts = {"space": space, "t_max": t_max, "progress": not args.json}
        b = compute_bounds(net, lo, up, args.method, **opts)
    seconds = time.perf_counter() - t0
    widths = b.total_width()
    layers = [{"layer": i, **c, "width": float(widths[i])} for i, c in enumerate(b.counts())]
    out = {
        "method": args.method,
        "layers": layers,
        "unstable": b.num_unstable,
        "seconds": seconds,
        "cached": bool(b.info.get("cached", False)),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for r in layers:
            print(
                f"layer {r['layer']}: {r['active']} active, {r['inactive']} inactive, "
                f"{r['unstable']} unstable, total width {r['width']:.4g}"
            )
        print(f"{b.num_unstable} unstable in {seconds:.2f} s ({args.method})")
    return 0


def _cmd_batch(args) -> int:
    """``nsmlib batch``: every input, ``--out`` included, is checked (and ``--out`` locked)
    before any cluster starts; SIGINT keeps every line written and prints the summary with
    ``status: "interrupted"`` (exit ``130``)."""
    from nsmlib.design import DesignSpace
    from nsmlib.io.vectors import read_vector
    from nsmlib.scaleout import client_for, dashboard_link, run_batch
    from nsmlib.scaleout.batch import open_results

    net = _resolve_model(args.model)
    targets = np.atleast_2d(read_vector(args.targets, "targets", matrix=True))
    if targets.shape[1] != net.output_size:
        raise DimensionError(
            f"targets have {targets.shape[1]} entries per row but {args.model} has "
            f"{net.output_size} outputs"
        )
    validate.magnitude(targets, "--targets")
    opts = _invert_options(args)
    constraints = _design_kwargs(args, net.input_size)
    _check_cluster_options(args)
    lower, upper = _box(args.lower, "lower bound"), _box(args.upper, "upper bound")
    DesignSpace.create(net.input_size, lower, upper, **constraints)  # bad input: before work
    with open_results(args.out, "--out") as results:  # checked and locked: before any cluster
        done = results.done(len(targets))
        if results.ignored:
            sys.stderr.write(
                f"nsmlib: {results.ignored} unreadable lines of {args.out} are skipped; "
                "their targets are solved again\n"
            )
        summary = {"status": "done", "rows": len(targets), "written": 0, "skipped": len(done)}
        summary["out"] = str(args.out)
        try:
            if len(done) < len(targets):
                with client_for(workers=args.workers, scheduler=args.scheduler) as client:
                    link = dashboard_link(client)
                    if link:
                        sys.stderr.write(f"nsmlib: Dask dashboard at {link}\n")
                    written, skipped = run_batch(
                        net, targets, results, lower, upper, client=client,
                        progress=not args.json, bounds=args.bounds, **opts, **constraints,
                    )  # fmt: skip
                summary.update(written=written, skipped=skipped)
        except KeyboardInterrupt:  # every line written stays; the cluster is closed
            summary.update(status="interrupted", written=results.written)
            _print_batch_summary(args, summary)
            sys.stderr.write(
                f"nsmlib: interrupted: {results.written} targets written to {args.out}; run "
                "the same command again to resume\n"
            )
            return EXIT_INTERRUPTED
    _print_batch_summary(args, summary)
    return 0


def _print_batch_summary(args, summary: dict) -> None:
    if args.json:
        print(json.dumps(summary))
    elif summary["status"] == "interrupted":
        print(
            f"interrupted: {summary['written']} targets solved, {summary['skipped']} already "
            f"in {args.out}"
        )
    else:
        print(f"{summary['written']} targets solved, {summary['skipped']} already in {args.out}")


def _cmd_robustness(args) -> int:
    """``nsmlib robustness``; Ctrl-C and ``NSMLIB_PROGRESS=1`` as for ``invert``
    (:func:`_cmd_invert`): the worst design so far, status ``interrupted``, exit ``130``."""

    from nsmlib.io.vectors import read_vector
    from nsmlib.methods.interrupt import sigint_stops
    from nsmlib.robustness import worst_case

    with sigint_stops() as stop:
        net = _resolve_model(args.model)
        opts = _solver_options(args)
        r = worst_case(
            net,
            read_vector(args.design, "design"),
            read_vector(args.target, "target"),
            validate.positive(args.eps, "--eps"),
            _box(args.lower, "lower bound"),
            _box(args.upper, "upper bound"),
            method=args.method,
            relative=args.relative,
            stop=stop,
            on_progress=_progress_printer(),
            **opts,
        )
    if args.json:
        print(json.dumps(r.to_dict()))
    else:
        print(
            f"{r.status}: worst L1 deviation {r.objective:.6g} (bound {r.bound:.6g}, "
            f"gap {100 * r.gap:.3g} %), nominal {r.nominal:.6g}, {r.seconds:.2f} s"
        )
        if r.message:
            print(r.message)
    if r.status == "interrupted":
        sys.stderr.write("nsmlib: interrupted: the worst design so far is printed\n")
        return EXIT_INTERRUPTED
    return 0


def _cmd_surrogates(args) -> int:
    from nsmlib import surrogates

    rows = surrogates.catalogue()
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            shape = f"{r['inputs']:>3} -> {r['hidden']} -> {r['outputs']}"
            print(f"{r['name']:<22} {r['domain']:<12} {shape}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="nsmlib", description="Mixed-integer neural inverse design.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    inv = sub.add_parser("invert", help="certified inverse design of a ReLU surrogate")
    add_invert_options(inv)
    inv.add_argument("--target", required=True, help=".npy/.csv/.json file or comma list")
    inv.add_argument("--json", action="store_true", help="print one JSON object")
    inv.add_argument(
        "--html", default=None, metavar="REPORT.html", help="also write a standalone HTML report"
    )
    inv.set_defaults(func=_cmd_invert)
    bnd = sub.add_parser("bounds", help="pre-activation bounds and stable/unstable ReLUs")
    bnd.add_argument("model", help=model_help())
    bnd.add_argument("--method", default="lp", choices=bound_methods(), help=bounds_help("lp"))
    bnd.add_argument("--lower", default="0")
    bnd.add_argument("--upper", default="1")
    bnd.add_argument("--select", type=int, default=None)
    bnd.add_argument("--grid", default=None)
    bnd.add_argument("--sum", type=float, default=None)
    bnd.add_argument("--t-max", type=float, default=2.0, help="seconds per MILP (milp)")
    add_cluster_options(bnd, jobs_alias=True)
    bnd.add_argument("--json", action="store_true")
    bnd.set_defaults(func=_cmd_bounds)
    rob = sub.add_parser("robustness", help="certified worst case under perturbation")
    rob.add_argument("model", help=model_help())
    rob.add_argument("--design", required=True, help=".npy/.csv/.json file or comma list")
    rob.add_argument("--target", required=True, help=".npy/.csv/.json file or comma list")
    rob.add_argument("--eps", type=float, required=True, help="perturbation per coordinate")
    rob.add_argument(
        "--relative", action="store_true", help="--eps is a fraction of each input's range"
    )
    rob.add_argument("--lower", default="0")
    rob.add_argument("--upper", default="1")
    rob.add_argument("--time-limit", type=float, default=60.0)
    rob.add_argument("--threads", type=int, default=None)
    rob.add_argument(
        "--method",
        choices=LazyChoices(worst_methods),  # read when used: robustness is not imported to parse
        metavar="METHOD",  # argparse would read the choices to check a metavar made of them
        default="auto",
        help="the worst-case method, one of %(choices)s (nsmlib.robustness.METHODS; default "
        "auto): bab: input-splitting branch-and-bound; milp: HiGHS; auto: the rule of "
        "nsmlib.methods.auto (bab first for at most 8 free inputs, then the MILP)",
    )
    rob.add_argument("--json", action="store_true")
    rob.set_defaults(func=_cmd_robustness)
    bat = sub.add_parser("batch", help="many independent targets, on Dask, resumable")
    add_invert_options(bat)
    bat.add_argument("--targets", required=True, help=".npy/.csv/.json matrix, one target a row")
    bat.add_argument(
        "--out",
        required=True,
        help="JSON-lines results file (appended, resumed; locked while a batch writes it)",
    )
    add_cluster_options(bat)
    bat.add_argument("--json", action="store_true", help="print a JSON summary at the end")
    bat.set_defaults(func=_cmd_batch)
    sur = sub.add_parser("surrogates", help="list the shipped surrogates")
    sur.add_argument("--json", action="store_true")
    sur.set_defaults(func=_cmd_surrogates)
    return p


def _run_quietly(args) -> int:
    """Run the command with numpy's floating-point warnings and every ``RuntimeWarning``
    silenced: overflow in a far-off design is the solver's business, never stderr noise (the
    one-line contract of exit ``2`` and ``3`` holds for every command)."""
    import warnings

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return int(args.func(args))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    _JSON["wanted"] = "--json" in argv
    parser = build_parser()
    try:
        args = parser.parse_args(_join_negative_values([str(a) for a in argv]))
    except SystemExit as exc:  # argparse's own exit (its --help: 0) or our error()
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return _run_quietly(args)
    except NsmlibError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:  # before a solve could stop, or a second Ctrl-C: no result
        message = "interrupted before a result was found"
        sys.stderr.write(f"nsmlib: {message}\n")
        if _JSON["wanted"]:
            print(json.dumps({"status": "interrupted", "message": message}))
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # last resort: one line, never a traceback
        return _fail(f"{exc.__class__.__name__}: {exc}", EXIT_INTERNAL, "internal error")


if __name__ == "__main__":
    raise SystemExit(main())
