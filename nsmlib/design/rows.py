r"""The design space's linear rows :math:`r^{lo} \le A x \le r^{up}` for searches over boxes.

A fixed total :math:`\sum_i x_i = S`, :math:`A_{ub} x \le b_{ub}` and :math:`A_{eq} x = b_{eq}` are
one set of rows (:meth:`nsmlib.design.DesignSpace.linear_rows`).  Input-splitting searches use
them three ways:

**Propagation** (:meth:`LinearRows.tighten`).  On a box :math:`[l, u]` row :math:`a` reaches
:math:`[\sum_i \min(a_i l_i, a_i u_i), \sum_i \max(a_i l_i, a_i u_i)]`; a box whose reach misses
:math:`[r^{lo}, r^{up}]` holds no design, and otherwise each input is narrowed to what the others
leave, for :math:`a_i > 0`

.. math::

    x_i \le \bigl(r^{up} - \textstyle\sum_{j \ne i} \min(a_j l_j, a_j u_j)\bigr) / a_i, \qquad
    x_i \ge \bigl(r^{lo} - \textstyle\sum_{j \ne i} \max(a_j l_j, a_j u_j)\bigr) / a_i

(the other way round for :math:`a_i < 0`), then rounded inwards onto the grid.

**Projection** (:meth:`LinearRows.project`).  A candidate design is moved onto each row in turn by
:math:`x(\tau) = \mathrm{clip}(x - \tau a, l, u)` with :math:`\tau` found by bisection (the
Euclidean projection onto one row within the box; for the total it is the projection onto the
capped simplex), rounded onto the grid, and the remaining violation repaired by single grid steps
that reduce it most.

**Lagrangian bounds** (:func:`nsmlib.bounds.crown.row_multipliers`).  Any linear lower bound
:math:`\lambda^\top x + c` of the objective on the box gives, for every :math:`\mu`,

.. math::

    \min_{x \in [l, u],\ r^{lo} \le A x \le r^{up}} \lambda^\top x + c \ \ge\
    \min_{x \in [l, u]} (\lambda + A^\top \mu)^\top x + c
    - \textstyle\sum_r \bigl(\mu_r^+ r^{up}_r - \mu_r^- r^{lo}_r\bigr),

the bound of the node over the polytope rather than the box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TOL = 1e-7
"""Relative tolerance of a row (as :meth:`nsmlib.design.DesignSpace.contains` uses)."""


@dataclass(frozen=True)
class LinearRows:
    """Rows :math:`r^{lo} \\le A x \\le r^{up}` (``A`` of shape ``(m, n)``; ``m`` may be 0)."""

    A: np.ndarray
    lo: np.ndarray
    up: np.ndarray
    labels: tuple[str, ...] = ()

    @classmethod
    def from_space(cls, space) -> LinearRows:
        """The space's rows, parallel ones merged (:meth:`merged`)."""
        A, lo, up, labels = space.linear_rows()
        rows = cls(np.asarray(A, float), np.asarray(lo, float), np.asarray(up, float))
        return rows.merged(tuple(labels))

    def merged(self, labels: tuple[str, ...] = ()) -> LinearRows:
        """Rows scaled to :math:`\\max_i |a_i| = 1` with a positive first entry, and parallel
        rows joined into one two-sided row (so that one multiplier serves both sides)."""
        if not self.m:
            return self
        keys: dict[tuple, int] = {}
        A, lo, up, names = [], [], [], []
        for r, (a, rl, ru) in enumerate(zip(self.A, self.lo, self.up, strict=True)):
            name = labels[r] if r < len(labels) else f"row {r}"
            scale = np.abs(a).max()
            if scale > 0:
                f = np.sign(a[np.flatnonzero(a)[0]]) / scale
                a, rl, ru = a * f, rl * f, ru * f
                if f < 0:
                    rl, ru = ru, rl
                key = tuple(np.round(a, 12))
                if key in keys:
                    i = keys[key]
                    lo[i], up[i] = max(lo[i], rl), min(up[i], ru)
                    continue
                keys[key] = len(A)
            A.append(a)
            lo.append(rl)
            up.append(ru)
            names.append(name)
        return LinearRows(np.array(A), np.array(lo), np.array(up), tuple(names))

    @property
    def m(self) -> int:
        return int(self.A.shape[0])

    def __bool__(self) -> bool:
        return self.m > 0

    def violation(self, X: np.ndarray) -> np.ndarray:
        """Largest violation per design ``(B,)``, relative to ``1 + |rhs|`` (0 when feasible)."""
        X = np.atleast_2d(X)
        if not self.m:
            return np.zeros(X.shape[0])
        ax = X @ self.A.T
        with np.errstate(invalid="ignore"):
            over = np.where(np.isfinite(self.up), (ax - self.up) / (1 + np.abs(self.up)), 0.0)
            under = np.where(np.isfinite(self.lo), (self.lo - ax) / (1 + np.abs(self.lo)), 0.0)
        return np.maximum(np.maximum(over, under).max(axis=1), 0.0)

    def feasible(self, X: np.ndarray, tol: float = TOL) -> np.ndarray:
        return self.violation(X) <= tol

    # -- propagation -----------------------------------------------------------------------
    def tighten(
        self,
        lo: np.ndarray,
        up: np.ndarray,
        origin: np.ndarray,
        steps: np.ndarray,
        rounds: int = 4,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes ``(B, n)`` narrowed by the rows; returns ``(lo, up, feasible)``.

        ``steps[i] > 0`` marks gridded inputs (origin ``origin[i]``), whose new limits are
        rounded inwards onto the grid.
        """
        lo = np.array(np.atleast_2d(lo), dtype=np.float64)
        up = np.array(np.atleast_2d(up), dtype=np.float64)
        ok = np.all(lo <= up + 1e-12, axis=1)
        if not self.m:
            return lo, up, ok
        g = steps > 0
        safe_step = np.where(g, steps, 1.0)
        for _ in range(rounds):
            changed = False
            for a, rlo, rup in zip(self.A, self.lo, self.up, strict=True):
                nz = a != 0
                if not nz.any():
                    continue
                amin = np.minimum(a * lo, a * up)
                amax = np.maximum(a * lo, a * up)
                smin, smax = amin.sum(axis=1), amax.sum(axis=1)
                slack = 1e-9 * (1.0 + max(abs(rlo) if np.isfinite(rlo) else 0.0,
                                          abs(rup) if np.isfinite(rup) else 0.0))  # fmt: skip
                ok &= (smin <= rup + slack) & (smax >= rlo - slack)
                with np.errstate(invalid="ignore", divide="ignore"):
                    ad = np.where(nz, a, 1.0)
                    hi_part = (rup - (smin[:, None] - amin)) / ad  # a_i x_i <= rup - rest_min
                    lo_part = (rlo - (smax[:, None] - amax)) / ad  # a_i x_i >= rlo - rest_max
                pos, neg = nz & (a > 0), nz & (a < 0)
                new_up = np.where(pos, hi_part, np.where(neg, lo_part, np.inf))
                new_lo = np.where(pos, lo_part, np.where(neg, hi_part, -np.inf))
                new_up = np.where(np.isnan(new_up), np.inf, new_up)
                new_lo = np.where(np.isnan(new_lo), -np.inf, new_lo)
                # grids: round inwards (with a little slack against round-off)
                k_up = np.floor((new_up - origin) / safe_step + 1e-9)
                k_lo = np.ceil((new_lo - origin) / safe_step - 1e-9)
                new_up = np.where(g & np.isfinite(new_up), origin + k_up * safe_step, new_up)
                new_lo = np.where(g & np.isfinite(new_lo), origin + k_lo * safe_step, new_lo)
                tight_up = new_up < up - 1e-12
                tight_lo = new_lo > lo + 1e-12
                if tight_up.any() or tight_lo.any():
                    changed = True
                    up = np.where(tight_up, new_up, up)
                    lo = np.where(tight_lo, new_lo, lo)
                ok &= np.all(lo <= up + 1e-9 * (1.0 + np.abs(up)), axis=1)
            if not changed:
                break
        up = np.maximum(up, lo)  # round-off only: infeasible boxes are flagged in ``ok``
        return lo, up, ok

    # -- projection ------------------------------------------------------------------------
    def project(
        self,
        X: np.ndarray,
        lo: np.ndarray,
        up: np.ndarray,
        origin: np.ndarray,
        steps: np.ndarray,
        sweeps: int = 30,
    ) -> np.ndarray:
        """Candidate designs ``(B, n)`` moved into boxes ``lo``/``up`` (rows of the same
        shape), onto the rows and onto the grid; check :meth:`feasible` afterwards (a
        candidate that cannot be repaired stays infeasible)."""
        X = np.clip(np.array(np.atleast_2d(X), dtype=np.float64), lo, up)
        g = steps > 0
        if self.m:
            for _ in range(sweeps if self.m > 1 else 1):
                for a, rlo, rup in zip(self.A, self.lo, self.up, strict=True):
                    X = _onto_row(X, a, rlo, rup, lo, up)
                if self.m == 1 or self.feasible(X, 1e-10).all():
                    break
        if g.any():
            k = np.round((X[:, g] - origin[g]) / steps[g])
            X[:, g] = np.clip(origin[g] + k * steps[g], lo[:, g], up[:, g])
            if self.m:
                bad = np.flatnonzero(~self.feasible(X))
                for b in bad:
                    X[b] = self._step_repair(X[b], lo[b], up[b], steps)
        return X

    def project_unit(self, u, lo: np.ndarray, up: np.ndarray):
        """Unit-cube coordinates ``u`` (a numpy array or a torch tensor ``(..., n)``,
        :math:`x = l + u (u_b - l)`) projected in place onto the rows (continuous, no grid), and
        returned: the projected gradient step of :mod:`nsmlib.heuristics.gradient` and
        :mod:`nsmlib.heuristics.adjoint`.  Torch is imported only for a tensor ``u``."""
        if not self.m:
            return u
        shape = u.shape
        lo, up = np.asarray(lo, dtype=np.float64), np.asarray(up, dtype=np.float64)
        span = up - lo
        tensor = not isinstance(u, np.ndarray)
        flat = u.detach().double().cpu().numpy() if tensor else u
        x = lo + flat.reshape(-1, shape[-1]) * span
        B = x.shape[0]
        box_lo, box_up = np.broadcast_to(lo, (B, lo.size)), np.broadcast_to(up, (B, up.size))
        x = self.project(x, box_lo, box_up, lo, np.zeros_like(lo))
        with np.errstate(divide="ignore", invalid="ignore"):
            new_u = np.where(span > 0, (x - lo) / np.where(span > 0, span, 1.0), 0.5)
        if not tensor:
            u[...] = new_u.reshape(shape)
            return u
        import torch

        u.copy_(torch.as_tensor(new_u.reshape(shape), dtype=u.dtype, device=u.device))
        return u

    def _step_repair(self, x, lo, up, steps, max_moves: int | None = None) -> np.ndarray:
        """Single grid steps, each the one that lowers the total row violation most."""
        g = np.flatnonzero(steps > 0)
        if max_moves is None:
            max_moves = 4 * x.size + 16
        moves = np.concatenate([g, g])
        sign = np.concatenate([np.ones(g.size), -np.ones(g.size)])
        delta = sign * steps[moves]

        def total_violation(ax):
            with np.errstate(invalid="ignore"):
                over = np.where(np.isfinite(self.up), np.maximum(ax - self.up, 0.0), 0.0)
                under = np.where(np.isfinite(self.lo), np.maximum(self.lo - ax, 0.0), 0.0)
            return (over + under).sum(axis=-1)

        x = x.copy()
        for _ in range(max_moves):
            ax = self.A @ x
            v = total_violation(ax)
            if self.feasible(x[None])[0]:
                break
            new_x = x[moves] + delta
            room = (new_x >= lo[moves] - 1e-12) & (new_x <= up[moves] + 1e-12)
            new_ax = ax[None, :] + delta[:, None] * self.A[:, moves].T
            nv = np.where(room, total_violation(new_ax), np.inf)
            j = int(np.argmin(nv))
            if not nv[j] < v - 1e-12:
                break
            x[moves[j]] = new_x[j]
        return x


def _onto_row(X, a, rlo, rup, lo, up, iters: int = 60) -> np.ndarray:
    """Each row of ``X`` moved to :math:`\\mathrm{clip}(x - \\tau a, l, u)` with the smallest
    :math:`|\\tau|` that brings :math:`a^\\top x` into :math:`[r^{lo}, r^{up}]` (bisection)."""
    ax = X @ a
    need = np.where(ax > rup, rup, np.where(ax < rlo, rlo, np.nan))
    rows = np.flatnonzero(np.isfinite(need))
    if not rows.size or not np.any(a):
        return X
    Xr, lr, ur, goal = X[rows], lo[rows], up[rows], need[rows]
    down = ax[rows] > goal  # a.x must decrease: tau > 0
    span = np.maximum(np.abs(ur - lr).max(axis=1), np.abs(Xr).max(axis=1)) + 1.0
    scale = span / max(np.abs(a[a != 0]).min(), 1e-12)
    t_lo = np.where(down, 0.0, -scale)
    t_hi = np.where(down, scale, 0.0)
    for _ in range(iters):
        mid = 0.5 * (t_lo + t_hi)
        val = np.clip(Xr - mid[:, None] * a, lr, ur) @ a
        # a.x(tau) decreases with tau
        too_high = val > goal
        t_lo = np.where(too_high, mid, t_lo)
        t_hi = np.where(too_high, t_hi, mid)
    tau = np.where(down, t_hi, t_lo)
    X = X.copy()
    X[rows] = np.clip(Xr - tau[:, None] * a, lr, ur)
    return X
