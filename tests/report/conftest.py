"""Fixtures of the report tests: one real solve on ``demo-peaks-2``."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib import invert, surrogates

SOLVE = {"time_limit": 20, "threads": 1}


@pytest.fixture(scope="module")
def peaks():
    return surrogates.load("demo-peaks-2")


@pytest.fixture(scope="module")
def solved(peaks):
    """An optimal result with a trace: the target is the network's output at a seeded random
    design; ``(result, target)``."""
    s = peaks
    x0 = s.lower + np.random.default_rng(11).random(2) * (s.upper - s.lower)
    t = s.network.forward(x0)
    res = invert(s.network, t, s.lower, s.upper, **SOLVE)
    assert res.status == "optimal" and res.trace
    return res, t
