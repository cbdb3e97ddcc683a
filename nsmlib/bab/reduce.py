r"""Equality rows eliminated before the search: a search over fewer inputs that keeps full volume.

A box cut by an equality :math:`a^\top x = e` has no interior on the constraint, so splitting
boxes converges slowly on it.  Each equality (a fixed total, a row of :math:`A_{eq}`) is used
instead to express one *pivot* input through the others,

.. math::

    x_p = \bigl(e - \textstyle\sum_{j \ne p} a_j x_j\bigr) / a_p ,

and fixed inputs are constants, so every design is :math:`x = P z + q` in the remaining inputs
:math:`z`.  The network's first layer becomes :math:`W P` with bias :math:`b + W q` (the same
function on the constraint), the pivot's box :math:`\underline x_p \le P_p z + q_p \le \overline
x_p` becomes a row, and :math:`A_{ub} x \le b_{ub}` becomes :math:`A_{ub} P z \le b_{ub} - A_{ub}
q`.

A continuous pivot is preferred.  A gridded pivot is taken only where the grid survives the
substitution: every :math:`a_j s_j / (a_p s_p)` an integer and the constant part on the pivot's
lattice (a fixed total on a uniform integer grid, as in contoning); otherwise the equality stays a
row of the reduced search.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from nsmlib.design import DesignSpace
from nsmlib.network import NetworkDefinition

INTEGRAL = 1e-9
"""How close to an integer a grid ratio must be for a gridded pivot."""


@dataclass(frozen=True)
class Reduction:
    """Designs :math:`x = P z + q` over the inputs ``keep`` that remain.

    Attributes
    ----------
    network, space
        The network and design space over :math:`z`.
    P, q
        ``(n, n')`` and ``(n,)``.
    keep
        Indices of the original inputs that :math:`z` holds (``z = x[keep]``).
    """

    network: NetworkDefinition
    space: DesignSpace
    P: np.ndarray
    q: np.ndarray
    keep: np.ndarray
    original: DesignSpace

    def lift(self, Z: np.ndarray) -> np.ndarray:
        """Designs ``(B, n)`` from reduced designs ``(B, n')``, gridded inputs snapped."""
        X = np.atleast_2d(Z) @ self.P.T + self.q
        steps = self.original.steps
        g = steps > 0
        if g.any():
            lo = self.original.lower
            k = np.round((X[:, g] - lo[g]) / steps[g])
            on = np.abs((X[:, g] - lo[g]) / steps[g] - k) <= 1e-6
            X[:, g] = np.where(on, lo[g] + k * steps[g], X[:, g])
        for i, v in self.original.fixed.items():
            X[:, i] = v
        return X

    def drop(self, X: np.ndarray) -> np.ndarray:
        """Reduced designs of designs ``(B, n)``."""
        return np.atleast_2d(X)[:, self.keep]


def _gridded_pivot_ok(a, e, lo, steps, p, active) -> bool:
    sp = a[p] * steps[p]
    for j in np.flatnonzero(active & (a != 0)):
        if j == p:
            continue
        if steps[j] <= 0:
            return False
        r = a[j] * steps[j] / sp
        if abs(r - round(r)) > INTEGRAL:
            return False
    const = (e - a[active] @ lo[active]) / sp
    return abs(const - round(const)) <= INTEGRAL * (1 + abs(const))


def eliminate(network: NetworkDefinition, space: DesignSpace) -> Reduction | None:
    """The reduction of ``space``'s equality rows, or ``None`` when it has none to use."""
    eqs = []
    if space.total is not None:
        eqs.append((np.ones(space.n), float(space.total)))
    if space.A_eq is not None:
        eqs += [(a.astype(float), float(b)) for a, b in zip(space.A_eq, space.b_eq, strict=True)]
    if not eqs:
        return None
    n = space.n
    lo, up = space.lower.astype(float), space.upper.astype(float)
    steps = space.steps
    coef = np.eye(n)  # row i: x_i = coef[i] . x_remaining + const[i]
    const = np.zeros(n)
    active = np.ones(n, dtype=bool)
    for i, v in space.fixed.items():
        coef[i] = 0.0
        const[i] = v
        active[i] = False
    pivots: list[int] = []
    kept_eqs = []
    for a, e in eqs:
        a_eff = a @ coef
        e_eff = e - a @ const
        cand = np.flatnonzero(active & (np.abs(a_eff) > 1e-12))
        if not cand.size:
            kept_eqs.append((a_eff, e_eff))  # no variable left: the row is checked as it is
            continue
        cont = cand[steps[cand] <= 0]
        p = -1
        if cont.size:
            p = int(cont[np.argmax(np.abs(a_eff[cont]))])
        else:
            for c in cand[np.argsort(-np.abs(a_eff[cand]))]:
                if _gridded_pivot_ok(a_eff, e_eff, lo, steps, int(c), active):
                    p = int(c)
                    break
        if p < 0:
            kept_eqs.append((a_eff, e_eff))
            continue
        sub = -a_eff / a_eff[p]
        sub[p] = 0.0
        sub_c = e_eff / a_eff[p]
        col = coef[:, p].copy()
        coef = coef + np.outer(col, sub)
        coef[:, p] = 0.0
        const = const + col * sub_c
        active[p] = False
        pivots.append(p)
    keep = np.flatnonzero(active)
    if not pivots or not keep.size:
        return None
    P, q = coef[:, keep], const
    first = network.layers[0]
    layers = [
        dataclasses.replace(first, weight=first.weight @ P, bias=first.bias + first.weight @ q)
    ] + list(network.layers[1:])
    reduced_net = dataclasses.replace(network, layers=layers)
    A_ub, b_ub = [], []
    for p in pivots:  # the pivot's box as rows over z
        if np.isfinite(up[p]):
            A_ub.append(P[p])
            b_ub.append(up[p] - q[p])
        if np.isfinite(lo[p]):
            A_ub.append(-P[p])
            b_ub.append(q[p] - lo[p])
    if space.A_ub is not None:
        A_ub += list(space.A_ub @ P)
        b_ub += list(space.b_ub - space.A_ub @ q)
    A_eq = [a[keep] for a, _ in kept_eqs] or None
    b_eq = [e for _, e in kept_eqs] or None
    grid = None if space.grid is None else space.grid[keep]
    reduced = DesignSpace.create(
        keep.size,
        lo[keep],
        up[keep],
        grid=grid,
        A_ub=np.array(A_ub) if A_ub else None,
        b_ub=np.array(b_ub) if b_ub else None,
        A_eq=np.array(A_eq) if A_eq else None,
        b_eq=np.array(b_eq) if b_eq else None,
    )
    return Reduction(reduced_net, reduced, P, q, keep, space)
