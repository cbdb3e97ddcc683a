r"""Exact local optimisation on linear pieces of the network.

Fixing the activation pattern :math:`s` of every ReLU makes the network affine on the region
where that pattern holds: composing :math:`A^1 = W^1,\ c^1 = b^1,\ A^{l+1} = W^{l+1} D^l A^l,\
c^{l+1} = W^{l+1} D^l c^l + b^{l+1}` with :math:`D^l = \mathrm{diag}(s^l)`,

.. math::

    F(x) = A^L x + c^L \quad \text{on} \quad
    \{x : (2 s^l - 1) \odot (A^l x + c^l) \ge 0 \ \forall l\} \cap [\underline x, \overline x],

so the best design of a piece is one LP, :math:`\min \sum_k e_k` with :math:`e \ge \pm(A^L x +
c^L - t)`.  :func:`polish` solves it, then flips the neurons whose pre-activation sits on the
piece's boundary at the LP optimum (moving to the neighbouring piece) while that improves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PolishResult:
    x: np.ndarray
    objective: float
    pieces: int


def piece_maps(network, pattern: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(A^l, c^l)`` of every layer's pre-activation as an affine function of ``x``."""
    maps = []
    A = network.layers[0].weight
    c = network.layers[0].bias
    maps.append((A, c))
    for l in range(1, len(network.layers)):
        s = pattern[l - 1].astype(np.float64)
        w = network.layers[l].weight * s[None, :]
        A, c = w @ A, w @ c + network.layers[l].bias
        maps.append((A, c))
    return maps


def _box(network, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    n = network.input_size
    lo = np.broadcast_to(np.asarray(lower, dtype=np.float64), (n,)).copy()
    up = np.broadcast_to(np.asarray(upper, dtype=np.float64), (n,)).copy()
    return lo, up


def solve_piece(
    network, pattern, target, lower, upper, rows=None
) -> tuple[np.ndarray, float] | None:
    """Best design on the closure of the piece with this pattern (``None`` if it is empty);
    ``rows`` (a :class:`nsmlib.design.rows.LinearRows`) adds the design's linear rows."""
    from nsmlib.solvers.highs import solve_highs

    maps = piece_maps(network, pattern)
    n, k = network.input_size, network.output_size
    lower, upper = _box(network, lower, upper)
    t = np.asarray(target, dtype=np.float64)
    A_out, c_out = maps[-1]
    blocks, lo_r, up_r = [], [], []
    for (A, c), s in zip(maps[:-1], pattern, strict=True):
        sign = np.where(s, 1.0, -1.0)[:, None]
        blocks.append(np.hstack([sign * A, np.zeros((A.shape[0], k))]))
        lo_r.append(-(sign[:, 0] * c))
        up_r.append(np.full(A.shape[0], np.inf))
    eye = np.eye(k)
    blocks.append(np.hstack([-A_out, eye]))  # e - A x >= c - t
    lo_r.append(c_out - t)
    up_r.append(np.full(k, np.inf))
    blocks.append(np.hstack([A_out, eye]))  # e + A x >= t - c
    lo_r.append(t - c_out)
    up_r.append(np.full(k, np.inf))
    if rows is not None and rows.m:
        blocks.append(np.hstack([rows.A, np.zeros((rows.m, k))]))
        lo_r.append(rows.lo)
        up_r.append(rows.up)
    M = np.vstack(blocks)  # small and dense: solve_highs packs it without scipy
    cost = np.concatenate([np.zeros(n), np.ones(k)])
    out = solve_highs(
        cost,
        M,
        np.concatenate(lo_r),
        np.concatenate(up_r),
        np.concatenate([lower, np.zeros(k)]),
        np.concatenate([upper, np.full(k, np.inf)]),
        np.zeros(n + k, dtype=np.int8),
        time_limit=10.0,
        threads=1,
    )
    if out.status != "optimal" or out.values is None:
        return None
    x = np.clip(out.values[:n], lower, upper)
    return x, float(np.abs(network.forward(x) - t).sum())


def polish(
    network,
    x,
    target,
    lower,
    upper,
    max_pieces: int = 20,
    tol: float = 1e-7,
    rows=None,
    deadline: float | None = None,
) -> PolishResult:
    """Improve ``x`` by exact LPs over its linear piece and its neighbours across boundaries
    (within the linear ``rows`` too, when given); with ``deadline`` (``time.perf_counter``), no
    piece starts after it, nor one that the previous piece's time says would end after it."""
    import time

    lower, upper = _box(network, lower, upper)
    t = np.asarray(target, dtype=np.float64)
    best_x = np.asarray(x, dtype=np.float64).copy()
    best = float(np.abs(network.forward(best_x) - t).sum())
    pattern = network.activation_pattern(best_x)
    pieces = 0
    cost = 0.0
    for _ in range(max_pieces):
        if deadline is not None and time.perf_counter() + cost >= deadline:
            break
        tp = time.perf_counter()
        sol = solve_piece(network, pattern, t, lower, upper, rows)
        cost = time.perf_counter() - tp
        pieces += 1
        if sol is None:
            break
        xs, obj = sol
        improved = obj < best - 1e-12
        if improved:
            best_x, best = xs, obj
        if best <= 1e-12:
            break
        # neurons on the boundary at the piece optimum: flip them to enter the neighbour
        pre = network.pre_activations(xs.reshape(1, -1))[:-1]
        flipped = False
        new_pattern = []
        for a, s in zip(pre, pattern, strict=True):
            on_edge = np.abs(a[0]) <= tol * (1.0 + np.abs(a[0]))
            flipped |= bool(on_edge.any())
            new_pattern.append(np.where(on_edge, ~s, s))
        if not flipped or not (improved or pieces == 1):
            break
        pattern = new_pattern
    return PolishResult(best_x, best, pieces)


def piece_outputs(network, xs: np.ndarray) -> np.ndarray:
    r"""Outputs :math:`A^L x + c^L` of each design's own linear piece, ``(m, K)``.

    The affine map of the piece a design lies on equals :math:`F` there, so this is the
    formulation's value of the outputs (binaries fixed at the design's activation pattern), an
    independent computation of :math:`F(x)` for :attr:`nsmlib.InversionResult.forward_error`.
    """
    xs = np.atleast_2d(np.asarray(xs, dtype=np.float64))
    out = []
    for x in xs:
        pattern = network.activation_pattern(x)
        A, c = piece_maps(network, pattern)[-1]
        y = A @ x + c
        if network.layers[-1].activation == "relu":
            y = np.maximum(y, 0.0)
        out.append(y)
    return np.array(out)
