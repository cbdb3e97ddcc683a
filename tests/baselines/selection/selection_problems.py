"""Seeded selection problems shared by the selection tests (a plain module: ``conftest`` names
collide across folders)."""

from __future__ import annotations

import numpy as np

from nsmlib import random_mlp

EXACT = {"mip_gap": 1e-9, "time_limit": 30.0, "threads": 1}
"""Exact solves: a tiny gap, and a limit that also covers importing torch on a loaded machine
(the first gradient start of a process pays for it)."""


def problem(sizes, seed, used=(1, 3), k=3, noise=0.05):
    """A seeded net and ``k`` targets near designs that use only the inputs ``used``."""
    net = random_mlp(sizes, seed=seed)
    rng = np.random.default_rng(seed)
    x = np.zeros((k, sizes[0]))
    x[:, list(used)] = rng.random((k, len(used)))
    targets = net.forward(x) + noise * rng.standard_normal((k, sizes[-1]))
    return net, targets
