r"""The neural adjoint's search engine (Ren, Padilla, Malof, NeurIPS 2020): batched descent.

The network :math:`F` is frozen; many starts :math:`x_s` (default 50) descend together, in one
batch, on

.. math::

    \mathcal L(x_s) = \|F(x_s) - t\|_1 \; + \; \beta \,\big\|\max(0, \underline x - x_s)
    + \max(0, x_s - \overline x)\big\|_1,

with Adam.  The design box is kept either by **projection** (clip after every step, the
default) or by the **boundary loss** (the second term, :math:`\beta` = ``boundary_weight``;
the final design is clipped anyway, so a design outside the box is never returned).  A run
stops when no start improved its own best loss by more than ``tol`` for ``patience`` (10)
iterations in a row, or after ``max_iter`` (2000) iterations, or at the time budget.

Initialisation: uniform random starts in the box, or ``"informed"``: the paper's
domain-knowledge start for the gray ramp, here the best point of the box's diagonal
:math:`\underline x + a(\overline x - \underline x)`, :math:`a \in [0, 1]` (equal amounts of
every ink print a near-neutral tone), with the other starts jittered around it.  An array of
starts can be given too.

Several targets are handled in one batch (``targets`` of shape ``(k, K)``: ``k x starts``
rows through the network at once), each its own independent problem.  On grids the best design
is rounded to the grid and re-evaluated; under selection and fixed inputs it is repaired
(:func:`nsmlib.heuristics.start.repair_designs`).  The baseline
:func:`nsmlib.baselines.adjoint.neural_adjoint` wraps it into results, and the hybrid
(:mod:`nsmlib.methods.hybrid`) runs it round after round beside the solver.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from nsmlib.errors import DimensionError, InputError
from nsmlib.heuristics.adam import Adam
from nsmlib.torch_threads import uses_torch_threads

INITS = ("random", "informed")
BOUNDARIES = ("projection", "loss")


def torch_device(device: str = "cpu"):
    """``"cpu"``, ``"cuda"`` or ``"auto"`` (a GPU when torch sees one, else the CPU)."""
    import torch

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def diagonal_start(network, target, lower, upper, points: int = 101) -> np.ndarray:
    """The best design on the box's diagonal :math:`\\underline x + a(\\overline x -
    \\underline x)` (the informed start for gray targets)."""
    a = np.linspace(0.0, 1.0, points)[:, None]
    X = lower + a * (upper - lower)
    err = np.abs(network.forward(X) - np.asarray(target)).sum(axis=1)
    return X[int(np.argmin(err))]


def _initial_u(network, targets, lo, up, starts, init, rng) -> np.ndarray:
    """Starts in the unit cube, shape ``(k, starts, n)``."""
    k, n = len(targets), network.input_size
    span = np.where(up > lo, up - lo, 1.0)
    if isinstance(init, str):
        if init not in INITS:
            raise InputError(f"unknown init {init!r}; use one of {INITS} or an array of starts")
        u = rng.random((k, starts, n))
        if init == "informed":
            for j, t in enumerate(targets):
                c = (diagonal_start(network, t, lo, up) - lo) / span
                u[j] = np.clip(c + 0.05 * rng.standard_normal((starts, n)), 0.0, 1.0)
                u[j, 0] = c
        else:
            u[:, 0] = 0.5  # the box centre is always one start
        return u
    x0 = np.asarray(init, dtype=np.float64)
    if x0.ndim == 2:
        x0 = np.broadcast_to(x0, (k, *x0.shape))
    if x0.ndim != 3 or x0.shape[0] != k or x0.shape[2] != n:
        raise DimensionError(
            f"starts must have shape (starts, {n}) or ({k}, starts, {n}), got {x0.shape}"
        )
    return np.clip((x0 - lo) / span, 0.0, 1.0)


@uses_torch_threads
def adjoint_search(
    network,
    targets: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    starts: int = 50,
    init="random",
    lr: float = 0.01,
    max_iter: int = 2000,
    patience: int = 10,
    tol: float = 1e-6,
    boundary: str = "projection",
    boundary_weight: float = 10.0,
    time_budget: float | None = None,
    seed: int = 0,
    device: str = "cpu",
    threads: int | None = 1,
    check_every: int = 10,
    on_improve: Callable[[int, np.ndarray, float], None] | None = None,
    stop=None,
    rows=None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The batched descent itself: best box designs ``(k, n)``, their float64 objectives and
    the number of iterations run.

    ``on_improve(j, x, objective)`` is called (every ``check_every`` iterations) whenever the
    best design of target ``j`` improved; ``stop`` (an Event) ends the run early.  With
    ``rows`` (a :class:`~nsmlib.design.rows.LinearRows`) the projection also puts every
    iterate back onto the design's linear rows (a fixed total: the capped simplex).
    ``threads`` are torch's (:mod:`nsmlib.torch_threads`; ``None``: torch's own setting).
    """
    import torch

    if boundary not in BOUNDARIES:
        raise InputError(f"unknown boundary {boundary!r}; use one of {BOUNDARIES}")
    t0 = time.perf_counter()
    dev = torch_device(device)
    targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    k, n = len(targets), network.input_size
    lo = np.array(lower, dtype=np.float64)
    up = np.array(upper, dtype=np.float64)
    rng = np.random.default_rng(seed)
    u0 = _initial_u(network, targets, lo, up, starts, init, rng)
    S = u0.shape[1]
    net, lo_t, span_t, tt = _torch_problem(network, targets, lo, up, dev)
    u = torch.as_tensor(u0, dtype=torch.float32, device=dev).clone()
    if boundary == "projection" and rows is not None and rows.m:
        rows.project_unit(u, lo, up)
    u.requires_grad_(True)
    opt = Adam([u], lr=lr)
    best_start = torch.full((k, S), float("inf"), device=dev)
    best_u = u.detach().clone()
    report = _Reporter(network, targets, lo, up, on_improve)
    stale, it = 0, 0
    for step in range(1, max_iter + 1):
        it = step
        opt.zero_grad()
        x = lo_t + u * span_t
        err = (net(x.reshape(k * S, n)).reshape(k, S, -1) - tt).abs().sum(dim=2)
        loss = err
        if boundary == "loss":
            out = torch.relu(-u) + torch.relu(u - 1.0)
            loss = err + boundary_weight * (out * span_t).sum(dim=2)
        with torch.no_grad():
            inside = ((u >= 0) & (u <= 1)).all(dim=2) if boundary == "loss" else None
            score = err if inside is None else torch.where(inside, err, torch.inf)
            better = score < best_start - tol
            best_start = torch.where(better, score, best_start)
            best_u = torch.where(better[..., None], u.detach(), best_u)
        stale = 0 if bool(better.any()) else stale + 1
        if step % check_every == 0:
            report(best_start, best_u)
        if stale >= patience or (stop is not None and stop.is_set()):
            break
        if time_budget is not None and time.perf_counter() - t0 > time_budget:
            break
        loss.sum().backward()
        opt.step()
        if boundary == "projection":
            with torch.no_grad():
                u.clamp_(0.0, 1.0)
                if rows is not None and rows.m:
                    rows.project_unit(u, lo, up)
    # a start that never scored inside the box (boundary loss) falls back to its clipped design
    never = torch.isinf(best_start)
    best_u = torch.where(never[..., None], u.detach().clamp(0.0, 1.0), best_u)
    xs, objs = _best_designs(net, network, targets, lo, up, (lo_t, span_t, tt), best_u)
    report(best_start, best_u)
    return xs, objs, it


def _torch_problem(network, targets: np.ndarray, lo: np.ndarray, up: np.ndarray, dev):
    """``(net, lo, span, targets)`` in float32 on ``dev``: the network without gradients, the
    box's corner and widths, and the targets shaped ``(k, 1, m)`` against ``(k, S, m)``
    outputs."""
    import torch

    net = network.to_torch(torch.float32).to(dev)
    for p in net.parameters():
        p.requires_grad_(False)
    lo_t = torch.as_tensor(lo, dtype=torch.float32, device=dev)
    span_t = torch.as_tensor(up - lo, dtype=torch.float32, device=dev)
    tt = torch.as_tensor(targets, dtype=torch.float32, device=dev)[:, None, :]
    return net, lo_t, span_t, tt


class _Reporter:
    """Calls ``on_improve(j, x, objective)`` for every target whose best design improved
    (in float64, on the network itself) since it was last called."""

    def __init__(self, network, targets: np.ndarray, lo: np.ndarray, up: np.ndarray, on_improve):
        self.network = network
        self.targets = targets
        self.lo = lo
        self.up = up
        self.on_improve = on_improve
        self.reported = np.full(len(targets), np.inf)

    def __call__(self, best_start, best_u) -> None:
        import torch

        if self.on_improve is None:
            return
        lo, up, reported = self.lo, self.up, self.reported
        j_best = torch.argmin(best_start, dim=1)
        for j in range(len(self.targets)):
            x = lo + best_u[j, int(j_best[j])].double().cpu().numpy() * (up - lo)
            x = np.clip(x, lo, up)
            obj = float(np.abs(self.network.forward(x) - self.targets[j]).sum())
            if obj < reported[j] - 1e-12:
                reported[j] = obj
                self.on_improve(j, x, obj)


def _best_designs(
    net, network, targets: np.ndarray, lo: np.ndarray, up: np.ndarray, box: tuple, best_u
) -> tuple[np.ndarray, np.ndarray]:
    """Each target's best start, rescored in float32 at its clipped best point, as a design
    in the box, with its float64 objective."""
    import torch

    lo_t, span_t, tt = box
    k, S, n = best_u.shape
    with torch.no_grad():
        xb = lo_t + best_u.clamp(0.0, 1.0) * span_t
        final = (net(xb.reshape(k * S, n)).reshape(k, S, -1) - tt).abs().sum(dim=2)
    j_best = torch.argmin(final, dim=1)
    xs = np.stack(
        [
            np.clip(
                lo + best_u[j, int(j_best[j])].clamp(0, 1).double().cpu().numpy() * (up - lo),
                lo,
                up,
            )
            for j in range(k)
        ]
    )
    objs = np.abs(network.forward(xs) - targets).sum(axis=1)
    return xs, objs


def adjoint_designs(
    network,
    target: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    count: int = 10,
    starts: int = 100,
    min_distance: float = 0.02,
    seed: int = 0,
    time_budget: float | None = None,
    **options,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` best distinct designs of a neural-adjoint run for one target.

    Every start descends on its own (each is its own row of :func:`adjoint_search`, so its best
    iterate is kept rather than only the overall best); the results are sorted by their float64
    objective, and a design closer than ``min_distance`` (largest difference, as a fraction of
    each input's range) to a better one is dropped.  Returns ``(designs (m, n), objectives (m,))``
    with ``m <= count``, best first.
    """
    target = np.asarray(target, dtype=np.float64).reshape(-1)
    lo = np.broadcast_to(np.asarray(lower, float), (network.input_size,))
    up = np.broadcast_to(np.asarray(upper, float), (network.input_size,))
    span = np.where(up > lo, up - lo, 1.0)
    u = np.random.default_rng(seed).random((starts, 1, network.input_size))
    u[0, 0] = 0.5  # the box centre is one start
    xs, objs, _ = adjoint_search(
        network, np.repeat(target[None], starts, axis=0), lo, up, starts=1, init=lo + u * span,
        seed=seed, time_budget=time_budget, **options,
    )  # fmt: skip
    keep: list[int] = []
    for i in np.argsort(objs, kind="stable"):
        if all((np.abs(xs[i] - xs[j]) / span).max() > min_distance for j in keep):
            keep.append(int(i))
        if len(keep) == count:
            break
    return xs[keep], objs[keep]
