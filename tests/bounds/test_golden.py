"""Bound results of two tiny seeded nets against golden files (``pytest --regen-golden``
rewrites them from the current code; review the diff before committing).

A change of any bound method that moves a bound is visible here, even when it stays sound."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from nsmlib.bounds import compute_bounds
from nsmlib.network import random_mlp

GOLDEN = Path(__file__).resolve().parent / "golden"
NETS = {"2-6-5-2": ([2, 6, 5, 2], 11), "3-8-8-8-3": ([3, 8, 8, 8, 3], 12)}
METHODS = ("ibp", "crown", "lp", "milp")


def _bounds(key: str, method: str) -> dict:
    sizes, seed = NETS[key]
    b = compute_bounds(random_mlp(sizes, seed=seed), 0.0, 1.0, method, cache=False)
    return {
        "lower": [np.round(v, 9).tolist() for v in b.lower],
        "upper": [np.round(v, 9).tolist() for v in b.upper],
        "unstable": [int(u) for u in b.unstable_per_layer()],
    }


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("key", sorted(NETS))
def test_bounds_match_golden_files(key, method, regen_golden):
    path = GOLDEN / f"{key}-{method}.json"
    got = _bounds(key, method)
    if regen_golden or not path.exists():
        if not regen_golden:
            pytest.fail(f"{path.name} is missing: run pytest --regen-golden and commit it")
        path.write_text(json.dumps(got, indent=1) + "\n")
    want = json.loads(path.read_text())
    assert got["unstable"] == want["unstable"]
    for side in ("lower", "upper"):
        for g, w in zip(got[side], want[side], strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-7, atol=1e-7)


def test_golden_bounds_tighten_in_order():
    """The golden files themselves: on the hidden layers (those the MILP's big-M rows use)
    each method is at least as tight as the one before it, ibp >= crown >= lp >= milp."""
    for key in NETS:
        widths = []
        for method in METHODS:
            w = json.loads((GOLDEN / f"{key}-{method}.json").read_text())
            pairs = list(zip(w["lower"], w["upper"], strict=True))[:-1]
            widths.append(sum(np.sum(np.subtract(u, lo)) for lo, u in pairs))
        assert all(b <= a + 1e-9 for a, b in zip(widths, widths[1:], strict=False)), widths
