"""HiGHS through highspy: starts, and the options a start brings."""

import numpy as np
import pytest

from nsmlib.bounds import compute_bounds
from nsmlib.formulation.matrix import build_milp
from nsmlib.network import random_mlp
from nsmlib.solvers.highs import WITH_START, solve_highs


def _solve(m, **kw):
    return solve_highs(
        m.c, m.A, m.row_lower, m.row_upper, m.col_lower, m.col_upper, m.integrality,
        time_limit=30, threads=1, mip_gap=1e-9, **kw,
    )  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_start_without_rins_and_rens_reaches_the_same_certified_optimum(seed):
    """From a poor start (a random design), with :data:`WITH_START` in effect or overridden,
    HiGHS certifies the optimum it certifies without a start; the optimum re-simulates through
    the network and no design of a dense grid beats it."""
    assert WITH_START == {"mip_heuristic_run_rins": False, "mip_heuristic_run_rens": False}
    net = random_mlp([2, 16, 16, 5], seed=seed)
    rng = np.random.default_rng(seed)
    t = net.forward(rng.uniform(0, 1, (1, 2)))[0] + rng.normal(0, 0.3, 5)
    m = build_milp(net, compute_bounds(net, 0, 1, "lp"), target=t)
    start = m.point(net, rng.uniform(0, 1, 2), t)
    plain = _solve(m)
    started = _solve(m, start=start)
    overridden = _solve(m, start=start, options={k: True for k in WITH_START})
    for out in (plain, started, overridden):
        assert out.status == "optimal"
        x = out.values[m.x_cols]
        assert abs(np.abs(net.forward(x[None])[0] - t).sum() - out.objective) < 1e-6
    assert abs(started.objective - plain.objective) < 1e-6
    assert abs(overridden.objective - plain.objective) < 1e-6
    assert started.objective <= float(np.abs(net.forward(start[m.x_cols][None])[0] - t).sum())
    g = np.linspace(0, 1, 201)
    grid = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    assert plain.objective <= np.abs(net.forward(grid) - t).sum(axis=1).min() + 1e-9
