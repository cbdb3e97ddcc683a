"""Many independent targets: :func:`invert_many` and the resumable JSON-lines batch.

Each target :math:`t^i` is its own problem :math:`\\min_x \\|F(x) - t^i\\|_1` (no shared
selection), one task per target on the client's workers.  :func:`run_batch` appends every
finished target to a JSON-lines file at once, as ``{"index": i, ...}`` followed by the keys of
``nsmlib invert --json``, so that an interrupted batch loses nothing: run again with the same
file and the indices already there are skipped.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from nsmlib.errors import DimensionError, NsmlibError
from nsmlib.result import InversionResult
from nsmlib.scaleout.client import run_tasks


def _solve_target(item, network, lower, upper, problem_kwargs, solve_kwargs) -> InversionResult:
    """One target's certified inverse design (a pure task: the same input gives the same
    answer); bad input comes back as a result of status ``error``."""
    from nsmlib.problem import InverseProblem

    index, target = item
    try:
        result = InverseProblem(network, target, lower, upper, **problem_kwargs).solve(
            **solve_kwargs
        )
    except NsmlibError as exc:
        result = InversionResult("error", None, None, np.inf, -np.inf, np.inf, 0.0, 0, [])
        result.message, result.target = str(exc), np.asarray(target, dtype=float)
    result.tree = None  # the branch-and-bound's tree stays on the worker
    return result


def _split(options: dict) -> tuple[dict, dict]:
    keys = ("select", "grid", "total", "A_ub", "b_ub", "A_eq", "b_eq", "fixed", "bounds")
    problem = {k: options.pop(k) for k in keys if k in options}
    if "bounds_budget" in options:
        problem["bounds_budget"] = options.pop("bounds_budget")
    return problem, options


def _targets(network, targets) -> np.ndarray:
    from nsmlib.design import check_targets

    t = np.asarray(targets, dtype=np.float64)
    if t.ndim != 2:
        raise DimensionError(f"targets must be a matrix, one target per row; got shape {t.shape}")
    return check_targets(network, t)


def invert_many(
    network, targets, lower=0.0, upper=1.0, client=None, **options
) -> list[InversionResult]:
    """Certified inverse design of every row of ``targets``, each on its own, in order.

    Parameters
    ----------
    network
        Anything :func:`nsmlib.read_network` reads (a shipped surrogate's name too).
    targets
        ``(k, outputs)``: ``k`` independent targets.
    client
        A :class:`distributed.Client` (:func:`nsmlib.scaleout.client_for` makes one); ``None``
        solves here, one target after the other.
    options
        Design constraints and solve options, as :func:`nsmlib.invert` takes them; every target
        gets the same.
    """
    from nsmlib.io import read_network

    net = read_network(network)
    t = _targets(net, targets)
    problem, solve = _split(dict(options))
    out: list[InversionResult | None] = [None] * len(t)
    shared = dict(network=net, lower=lower, upper=upper, problem_kwargs=problem, solve_kwargs=solve)
    for i, result in run_tasks(_solve_target, list(enumerate(t)), client, shared):
        out[i] = result
    return out  # type: ignore[return-value]


def done_indices(path: Path) -> set[int]:
    """Indices already written to ``path``; a last line cut short by a crash is removed."""
    if not path.is_file():
        return set()
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        data = data[: data.rfind(b"\n") + 1]
        path.write_bytes(data)
    done = set()
    for line in data.decode().splitlines():
        try:
            done.add(int(json.loads(line)["index"]))
        except (ValueError, KeyError, TypeError):
            continue
    return done


def run_batch(
    network,
    targets,
    out: str | Path,
    lower=0.0,
    upper=1.0,
    client=None,
    progress: bool = True,
    **options,
) -> tuple[int, int]:
    """Solve every row of ``targets`` not yet in ``out`` and append one JSON line per target as
    it finishes; returns ``(written, skipped)``."""
    from nsmlib.io import read_network

    net = read_network(network)
    t = _targets(net, targets)
    path = Path(out)
    done = done_indices(path)
    todo = [i for i in range(len(t)) if i not in done]
    problem, solve = _split(dict(options))
    shared = dict(network=net, lower=lower, upper=upper, problem_kwargs=problem, solve_kwargs=solve)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(t), initial=len(t) - len(todo), desc="targets", unit="target")
    written = 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as fh:
        tasks = [(i, t[i]) for i in todo]
        for k, result in run_tasks(_solve_target, tasks, client, shared):
            row = {"index": todo[k], **result.to_dict()}
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            written += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"last: {row['status']}")
    if bar is not None:
        bar.close()
    return written, len(t) - len(todo)
