"""The decomposition's branch-and-bound waves on a real Dask scheduler and workers."""

from __future__ import annotations

import re

import numpy as np
import pytest

from nsmlib import InverseProblem
from nsmlib.methods import SolveOptions
from nsmlib.network import random_mlp

EXACT = {"mip_gap": 1e-9, "time_limit": 60.0, "threads": 1}


def _problem():
    """Six inputs, two targets near designs on inputs 1 and 3 (seeded)."""
    net = random_mlp([6, 10, 10, 3], seed=2)
    rng = np.random.default_rng(2)
    x = np.zeros((2, 6))
    x[:, [1, 3]] = rng.random((2, 2))
    return net, net.forward(x) + 0.05 * rng.standard_normal((2, 3))


def _solved(message: str) -> int:
    return int(re.search(r"(\d+) solved by branch-and-bound", message).group(1))


def test_decomposition_on_workers_equals_the_local_run(client):
    net, T = _problem()
    local = InverseProblem(net, T, 0, 1, select=2).solve_with(
        SolveOptions(method="decomposition", **EXACT)
    )
    remote = InverseProblem(net, T, 0, 1, select=2).solve_with(
        SolveOptions(method="decomposition", client=client, **EXACT)
    )
    assert local.status == remote.status == "optimal", (local.message, remote.message)
    assert _solved(remote.message) >= 1  # subsets did go to the workers
    assert remote.objective == pytest.approx(local.objective, rel=1e-7, abs=1e-9)
    assert remote.bound <= remote.objective + 1e-9
    xs = np.atleast_2d(remote.x)
    assert np.count_nonzero((np.abs(xs) > 1e-9).any(axis=0)) <= 2
    np.testing.assert_allclose(remote.prediction, net.forward(xs), atol=1e-12)
