"""Shared fixtures: a hand-made network, seeded random ones, the paper's checkpoints, a solver."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nsmlib.network import AffineLayer, NetworkDefinition

REPO = Path(__file__).resolve().parents[1]
PAPER_NETS = REPO.parent / "shared" / "paper-nets"

SOLVE = {"time_limit": 30.0, "threads": 1}
"""The one place tests pick solver options: HiGHS, one thread, a 30 s limit."""


def pytest_addoption(parser):
    parser.addoption(
        "--regen-golden",
        action="store_true",
        help="rewrite the golden files (tests/bounds/golden/) from the current code",
    )


@pytest.fixture
def regen_golden(request) -> bool:
    """Whether ``--regen-golden`` asks the golden-file tests to rewrite their files."""
    return bool(request.config.getoption("--regen-golden"))


@pytest.fixture(autouse=True, scope="session")
def _bounds_cache(tmp_path_factory):
    """Tests cache bounds in a folder of their own, never in the user's cache."""
    import os

    old = os.environ.get("NSMLIB_CACHE")
    os.environ["NSMLIB_CACHE"] = str(tmp_path_factory.mktemp("bounds-cache"))
    yield
    if old is None:
        os.environ.pop("NSMLIB_CACHE", None)
    else:
        os.environ["NSMLIB_CACHE"] = old


@pytest.fixture
def solve_options() -> dict:
    return dict(SOLVE)


@pytest.fixture
def tiny_net() -> NetworkDefinition:
    r"""A hand-made 2 -> 2 -> 1 network::

        x0 ──(+1)──▶ h0 = max(x0 - x1, 0) ──(+1)──┐
           ╲(-1)                                   ▼
            ╳                                      y = h0 + h1 - 0.5
           ╱(+1)                                   ▲
        x1 ──(+1)──▶ h1 = max(x0 + x1 - 1, 0) ─(+1)┘

    On the box [0, 1]^2: y = |x0 - x1|-ish ramps; h0 and h1 are both unstable, so the MILP has
    exactly two binaries.  min |y - t| for t = 0.25 is 0 (e.g. at x = (0.75, 0)).
    """
    return NetworkDefinition(
        (
            AffineLayer(np.array([[1.0, -1.0], [1.0, 1.0]]), np.array([0.0, -1.0]), "relu"),
            AffineLayer(np.array([[1.0, 1.0]]), np.array([-0.5]), "linear"),
        ),
        name="tiny",
    )


@pytest.fixture
def paper_nets_dir() -> Path:
    if not PAPER_NETS.is_dir():
        pytest.skip("../shared/paper-nets is absent (it ships only beside the project's CI)")
    return PAPER_NETS
