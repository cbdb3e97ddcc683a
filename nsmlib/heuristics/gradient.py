r"""A short batched multi-start gradient search on the design (a starting point for the MILP).

Each start :math:`u \in [0, 1]^n` parametrises :math:`x = \underline x + u \odot
(\overline x - \underline x)`; Adam minimises :math:`\|F(x) - t\|_1` for all starts at once and
projects :math:`u` back onto the box after every step, and onto the design's linear rows (a fixed
total, :math:`A x \le b`, :math:`A x = b`; :meth:`nsmlib.design.rows.LinearRows.project`) when
they are given.  Seeded, on the CPU, bounded in time, in numpy: no torch, whose import alone
costs more than a whole search on a small network.  The network runs in float32 (about twice as
fast as float64 on wide layers; the returned design is re-evaluated in float64) and its gradient
is backpropagated by hand,

.. math::

    \nabla_x \|F(x) - t\|_1 = W_1^\top D_1 \cdots W_{L-1}^\top D_{L-1} W_L^\top
    \,\mathrm{sign}(F(x) - t), \qquad D_l = \mathrm{diag}(z_l > 0),

with :math:`z_l` the pre-activations (the subgradient 0 at a kink, as autograd takes it), and
:math:`\nabla_u = \nabla_x \odot (\overline x - \underline x)`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from nsmlib.heuristics.adam import Adam


@dataclass
class GradientResult:
    x: np.ndarray
    objective: float
    seconds: float
    iterations: int
    starts: int


def loss_and_grad(layers, X: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The losses :math:`\\|F(x_b) - t\\|_1` ``(B,)`` of designs ``X`` ``(B, n)`` and their
    gradients ``(B, n)`` with respect to ``X``.

    Parameters
    ----------
    layers
        Affine layers (``.weight`` ``(out, in)``, ``.bias``, ``.activation`` ``"relu"`` or
        ``"linear"``), as :attr:`nsmlib.network.NetworkDefinition.layers`.
    """
    v, relu_on = X, []
    for layer in layers:
        v = v @ layer.weight.T + layer.bias
        if layer.activation == "relu":
            on = v > 0
            relu_on.append(on)
            v = v * on
        else:
            relu_on.append(None)
    r = v - t
    g = np.sign(r)
    for layer, on in zip(reversed(layers), reversed(relu_on), strict=True):
        if on is not None:
            g = g * on
        g = g @ layer.weight
    return np.abs(r).sum(axis=1), g


def gradient_search(
    network,
    target: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    starts: int = 64,
    iterations: int = 400,
    lr: float = 0.05,
    time_budget: float = 2.0,
    seed: int = 0,
    patience: int = 40,
    rows=None,
) -> GradientResult:
    """Best design of a batched Adam search, re-evaluated with the network's forward pass.

    Parameters
    ----------
    starts
        Number of random starts in one batch (the first at the box centre).
    iterations
        Upper limit on Adam steps.
    lr
        Adam learning rate in the unit cube's coordinates.
    time_budget
        Wall seconds after which the search stops.
    seed
        Seed of ``np.random.default_rng`` for the starts.
    patience
        Stop when the best objective has not improved by 1e-7 (relative) for this many steps.
    rows
        A :class:`~nsmlib.design.rows.LinearRows`: every iterate is projected onto it.
    """
    t0 = time.perf_counter()
    lo = np.asarray(lower, dtype=np.float64)
    up = np.asarray(upper, dtype=np.float64)
    t = np.asarray(target, dtype=np.float64)
    span = up - lo
    f32 = np.float32
    layers = [
        SimpleNamespace(
            weight=L.weight.astype(f32), bias=L.bias.astype(f32), activation=L.activation
        )
        for L in network.layers
    ]
    t32 = t.astype(f32)
    u = np.random.default_rng(int(seed)).random((starts, network.input_size))
    u[0] = 0.5  # the box centre is always one start
    rows = rows if rows is not None and rows.m else None
    if rows is not None:
        rows.project_unit(u, lo, up)
    opt = Adam([u], lr=lr)
    best, best_u, stale, it = np.inf, u[0].copy(), 0, 0
    for step in range(1, iterations + 1):
        it = step
        loss, grad = loss_and_grad(layers, (lo + u * span).astype(f32), t32)
        i = int(np.argmin(loss))
        cur = float(loss[i])
        if not np.isfinite(best) or cur < best - 1e-7 * max(1.0, abs(best)):
            best, best_u, stale = cur, u[i].copy(), 0
        else:
            stale += 1
        if stale >= patience or time.perf_counter() - t0 > time_budget:
            break
        opt.step([grad * span])
        np.clip(u, 0.0, 1.0, out=u)
        if rows is not None:
            rows.project_unit(u, lo, up)
    x = np.clip(lo + best_u * span, lo, up)
    obj = float(np.abs(network.forward(x) - t).sum())
    return GradientResult(x, obj, time.perf_counter() - t0, it, starts)
