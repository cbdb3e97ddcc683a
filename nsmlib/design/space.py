r"""Design spaces: the box plus the combinatorial and linear constraints of a design problem.

A :class:`DesignSpace` holds, for designs :math:`x \in \mathbb{R}^n`:

- the box :math:`\underline x \le x \le \overline x`;
- **selection** (the paper's eq. 6): at most :math:`D` inputs non-zero, with binaries
  :math:`q_i`, :math:`\sum_i q_i \le D` and :math:`\underline x_i q_i \le x_i \le
  \overline x_i q_i`; several targets solved together share one :math:`q`;
- **grids**: :math:`x_i = \underline x_i + s_i k_i` with integer
  :math:`k_i \in \{0, \dots, K_i\}` and :math:`s_i = (\overline x_i - \underline x_i) / K_i`
  (``grid[i] = 0`` leaves input :math:`i` continuous);
- **linear constraints**: a fixed total :math:`\sum_i x_i = S`, general :math:`A x \le b` and
  :math:`A x = b`, and fixed inputs.

Infeasible combinations are found before any network is involved (the network's rows are
feasible for every design in the box), and :meth:`DesignSpace.check_feasible` names the
constraints that conflict.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from nsmlib import validate
from nsmlib.errors import DimensionError, InputError


class InfeasibleDesignError(InputError):
    """No design satisfies the constraints; the message says which ones conflict."""


@dataclass(frozen=True)
class DesignSpace:
    """The feasible designs of an inverse problem.

    Parameters
    ----------
    lower, upper
        The box, one value per input.
    select
        At most this many inputs may be non-zero (``None``: no limit).
    grid
        Steps per input (``0``: continuous); ``x_i = lower_i + j (upper_i - lower_i) / K_i``.
    total
        ``sum(x) == total`` when given.
    A_ub, b_ub, A_eq, b_eq
        ``A_ub x <= b_ub`` and ``A_eq x == b_eq``.
    fixed
        ``{input index: value}``.
    """

    lower: np.ndarray
    upper: np.ndarray
    select: int | None = None
    grid: np.ndarray | None = None
    total: float | None = None
    A_ub: np.ndarray | None = None
    b_ub: np.ndarray | None = None
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    fixed: dict = field(default_factory=dict)

    # -- construction --------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        n: int,
        lower=0.0,
        upper=1.0,
        select: int | None = None,
        grid=None,
        total: float | None = None,
        A_ub=None,
        b_ub=None,
        A_eq=None,
        b_eq=None,
        fixed: dict | None = None,
    ) -> DesignSpace:
        """Broadcast and validate the constraints for ``n`` inputs."""
        from nsmlib.bounds.base import check_box

        class _N:
            input_size = n

        lo, up = check_box(_N, lower, upper)
        validate.magnitude(lo, "lower")  # |bounds| <= validate.VALUE_MAX: sound big-M rows
        validate.magnitude(up, "upper")
        g = None
        if grid is not None:
            g = np.asarray(validate.grid_steps(np.ravel(grid)), dtype=int)
            if g.size == 1:
                g = np.full(n, g[0])
            if g.size != n:
                raise DimensionError(f"grid has {g.size} entries but the design has {n} inputs")
            if not g.any():
                g = None
        select = validate.select(select, n)
        if total is not None:
            total = validate.number(total, "total")
            if not np.isfinite(total):
                raise InputError("the total must be a finite number")
            total = validate.magnitude(total, "total")

        def mat(A, b, what):
            if A is None and b is None:
                return None, None
            if A is None or b is None:
                raise InputError(f"{what}: give both the matrix and the right-hand side")
            A = np.atleast_2d(np.asarray(A, dtype=np.float64))
            b = np.asarray(b, dtype=np.float64).reshape(-1)
            if A.shape[1] != n:
                raise DimensionError(
                    f"{what} has {A.shape[1]} columns but the design has {n} inputs"
                )
            if A.shape[0] != b.size:
                raise DimensionError(f"{what} has {A.shape[0]} rows but {b.size} right-hand sides")
            if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
                raise InputError(f"{what} holds NaN or infinite values")
            return A, b

        A_ub, b_ub = mat(A_ub, b_ub, "A_ub x <= b_ub")
        A_eq, b_eq = mat(A_eq, b_eq, "A_eq x == b_eq")
        fx = {}
        for i, v in (fixed or {}).items():
            i = int(i)
            if not 0 <= i < n:
                raise DimensionError(f"fixed input {i} does not exist (the design has {n} inputs)")
            fx[i] = float(v)
        return cls(lo, up, select, g, total, A_ub, b_ub, A_eq, b_eq, fx)

    def with_box(self, lower, upper) -> DesignSpace:
        return replace(self, lower=np.asarray(lower, float), upper=np.asarray(upper, float))

    # -- properties ----------------------------------------------------------------------
    @property
    def n(self) -> int:
        return int(self.lower.size)

    @property
    def is_box(self) -> bool:
        """Only the box: no selection, grid or linear constraint."""
        return (
            self.select is None
            and self.grid is None
            and self.total is None
            and self.A_ub is None
            and self.A_eq is None
            and not self.fixed
        )

    @property
    def steps(self) -> np.ndarray:
        """Grid step per input (0 for continuous inputs)."""
        if self.grid is None:
            return np.zeros(self.n)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(self.grid > 0, (self.upper - self.lower) / np.maximum(self.grid, 1), 0.0)
        return s

    def bound_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box the network bounds are computed on: the design box, widened to contain 0
        for inputs that selection may switch off, narrowed to fixed values."""
        lo, up = self.lower.copy(), self.upper.copy()
        if self.select is not None:
            lo, up = np.minimum(lo, 0.0), np.maximum(up, 0.0)
        for i, v in self.fixed.items():
            lo[i] = up[i] = v
        return lo, up

    def linear_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
        """All linear constraints on ``x`` as ``row_lo <= A x <= row_up`` with a label each."""
        rows, lo, up, labels = [], [], [], []
        if self.total is not None:
            rows.append(np.ones(self.n))
            lo.append(self.total)
            up.append(self.total)
            labels.append(f"sum of inputs = {self.total:g}")
        if self.A_ub is not None:
            for r, (a, b) in enumerate(zip(self.A_ub, self.b_ub, strict=True)):
                rows.append(a)
                lo.append(-np.inf)
                up.append(b)
                labels.append(f"A_ub row {r}")
        if self.A_eq is not None:
            for r, (a, b) in enumerate(zip(self.A_eq, self.b_eq, strict=True)):
                rows.append(a)
                lo.append(b)
                up.append(b)
                labels.append(f"A_eq row {r}")
        if not rows:
            return np.zeros((0, self.n)), np.zeros(0), np.zeros(0), []
        return np.array(rows), np.array(lo), np.array(up), labels

    def contains(self, x: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether design ``x`` satisfies every constraint (to ``tol``)."""
        x = np.asarray(x, dtype=np.float64)
        nz = np.abs(x) > tol
        lo, up = self.lower, self.upper
        if self.select is not None:
            if nz.sum() > self.select:
                return False
            inside = (~nz) | ((x >= lo - tol) & (x <= up + tol))
        else:
            inside = (x >= lo - tol) & (x <= up + tol)
        if not inside.all():
            return False
        if self.grid is not None:
            s = self.steps
            g = self.grid > 0
            on = np.abs((x - lo) / np.where(g, s, 1.0) - np.round((x - lo) / np.where(g, s, 1.0)))
            ok = (
                (~g)
                | (on * np.where(g, s, 0.0) <= tol)
                | (~nz if self.select is not None else False)
            )
            if not np.all(ok):
                return False
        for i, v in self.fixed.items():
            if abs(x[i] - v) > tol:
                return False
        A, rlo, rup, _ = self.linear_rows()
        if A.size:
            ax = A @ x
            if np.any(ax < rlo - tol * (1 + np.abs(rlo))) or np.any(
                ax > rup + tol * (1 + np.abs(rup))
            ):
                return False
        return True

    # -- feasibility ---------------------------------------------------------------------
    def _quick_conflicts(self) -> list[str]:
        msgs = []
        for i, v in self.fixed.items():
            if self.select is not None and v == 0:
                continue
            if not self.lower[i] - 1e-12 <= v <= self.upper[i] + 1e-12:
                msgs.append(
                    f"input {i} is fixed to {v:g} outside its box [{self.lower[i]:g}, "
                    f"{self.upper[i]:g}]"
                )
        if self.select is not None:
            nonzero_fixed = [i for i, v in self.fixed.items() if v != 0]
            if len(nonzero_fixed) > self.select:
                msgs.append(
                    f"select {self.select} conflicts with {len(nonzero_fixed)} inputs fixed to "
                    "non-zero values"
                )
        if self.total is not None:
            lo, up = self.lower.copy(), self.upper.copy()
            if self.select is not None:
                k = self.select
                gains = np.sort(np.maximum(up, 0.0))[::-1]
                losses = np.sort(np.minimum(lo, 0.0))
                reach = (losses[:k].sum(), gains[:k].sum())
                extra = f" with at most {k} inputs selected"
            else:
                reach = (lo.sum(), up.sum())
                extra = ""
            if not reach[0] - 1e-9 <= self.total <= reach[1] + 1e-9:
                msgs.append(
                    f"the sum {self.total:g} is out of reach: the box allows sums in "
                    f"[{reach[0]:g}, {reach[1]:g}]{extra}"
                )
        return msgs

    def check_feasible(self, time_limit: float = 10.0) -> None:
        """Raise :class:`InfeasibleDesignError` naming the conflicting constraints, if no design
        satisfies them; return quietly otherwise (or when it cannot be decided in time)."""
        msgs = self._quick_conflicts()
        if msgs:
            raise InfeasibleDesignError("infeasible design constraints: " + "; ".join(msgs))
        if self.is_box:
            return
        from nsmlib.formulation.design_rows import design_only_milp
        from nsmlib.solvers.highs import solve_highs

        def feasible(space: DesignSpace) -> bool | None:
            m = design_only_milp(space)
            out = solve_highs(*m, time_limit=time_limit, threads=1)
            if out.status == "infeasible":
                return False
            return True if out.values is not None else None

        if feasible(self) is not False:
            return
        groups = {
            "the selection limit": dict(select=None),
            "the grid": dict(grid=None),
            "the fixed total": dict(total=None),
            "A_ub x <= b_ub": dict(A_ub=None, b_ub=None),
            "A_eq x == b_eq": dict(A_eq=None, b_eq=None),
            "the fixed inputs": dict(fixed={}),
        }
        present = {
            "the selection limit": self.select is not None,
            "the grid": self.grid is not None,
            "the fixed total": self.total is not None,
            "A_ub x <= b_ub": self.A_ub is not None,
            "A_eq x == b_eq": self.A_eq is not None,
            "the fixed inputs": bool(self.fixed),
        }
        culprits = [
            g for g, kw in groups.items() if present[g] and feasible(replace(self, **kw)) is True
        ]
        if culprits:
            names = ", ".join(culprits)
            what = "drop or relax " + (names if len(culprits) == 1 else f"one of: {names}")
            raise InfeasibleDesignError(f"infeasible design constraints: {what}")
        raise InfeasibleDesignError(
            "infeasible design constraints: no single constraint group is to blame; "
            "several conflict together with the box"
        )


def as_design_space(network, lower=0.0, upper=1.0, design: DesignSpace | None = None, **kw):
    """A :class:`DesignSpace` for ``network`` from a box and keyword constraints."""
    if design is not None:
        if design.n != network.input_size:
            raise DimensionError(
                f"design space has {design.n} inputs but the network takes {network.input_size}"
            )
        return design
    return DesignSpace.create(network.input_size, lower, upper, **kw)
