"""Shared fixtures: a hand-made network, seeded random ones, the paper's checkpoints, a solver;
and how ``make test`` splits the suite over pytest-xdist workers
(:func:`pytest_collection_modifyitems`)."""

from __future__ import annotations

import warnings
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


#: the xdist groups that start first, one on each worker: the class-at-once load test (six
#: minutes alone) and the notebooks beside their busy processes (eight)
FIRST_GROUPS = ("load", "notebooks")
#: the groups that run last, one per module: every other test that drives the session's
#: Chromium (one browser and one voila per worker), whose pages wait 30 s for an action: after
#: the library's tests, when the notebooks (and their busy processes) are done unless the
#: machine is far slower than usual; both workers share them out
LAST_GROUP = "browser"

#: fixtures that start a browser (tests/apps/conftest.py): their tests share a worker
BROWSER_FIXTURES = frozenset({"browser", "page", "open_app", "app_page"})


#: tests marked ``slow`` here, not by a decorator: single cases of a parametrised test, and tests
#: in files that import no pytest or that another change holds; seconds of a quiet serial run on
#: 2 cores (``--durations``), or ``~`` a loaded run's divided by its measured slowdown (2.9)
SLOW_TESTS: dict[str, float] = {
    "tests/apps/test_gapwatch_logic.py::test_default_run_shows_a_design_at_once": 6.7,
    "tests/apps/test_gapwatch_logic.py::test_hybrid_shows_adjoint_points": 5.3,  # ~
    "tests/apps/test_inversion_logic.py::test_discrete_cases_close_a_real_gap"
    "[contoning-11ink-bab]": 15.7,
    "tests/bab/test_bab_rows.py::test_same_optimum_as_the_milp[1-ub only]": 6.8,
    "tests/bounds/test_bounds.py::test_bounds_are_sound_under_sampling[4-20-20-20-5-milp]": 23.7,
    "tests/bounds/test_milp_bounds.py::test_sound_even_when_each_milp_is_cut_short[2.0]": 6.9,
    "tests/design/test_rows.py::test_tighten_keeps_every_feasible_point[eq+ub]": 9.0,
    "tests/methods/test_decomposition.py::test_certified_optimum_equals_brute_force_and_the_milp"
    "[sizes2-2-3]": 7.3,  # ~
    "tests/surrogates/test_build.py::"
    "test_convolutional_recipe_ships_conv_nodes_and_is_deterministic": 14.7,
    "tests/surrogates/test_training.py::test_tiny_surrogate_trains_and_is_deterministic": 7.1,  # ~
    "tests/test_cli.py::test_invert_json[net.pt-t.json]": 5.4,  # ~
    "tests/test_cli.py::test_invert_json[net.pt-t.csv]": 4.1,  # ~
    "tests/test_interrupt.py::test_sigint_in_process_stops_the_solve[milp-milp]": 5.3,
}


def _mark_slow_tests(items: list[pytest.Item]) -> None:
    """Mark the tests of :data:`SLOW_TESTS` ``slow`` (a key without ``[...]`` takes every case);
    warn of a key whose module was collected but that names no test (renamed or gone)."""
    modules = {item.nodeid.split("::")[0] for item in items}
    found: set[str] = set()
    for item in items:
        for key in (item.nodeid, item.nodeid.split("[", 1)[0]):
            if key in SLOW_TESTS:
                item.add_marker(pytest.mark.slow)
                found.add(key)
    for key in sorted(set(SLOW_TESTS) - found):
        if key.split("::")[0] in modules and "[" not in key:
            warnings.warn(f"tests/conftest.py SLOW_TESTS names no test: {key}", stacklevel=1)


def _group(item: pytest.Item, browser_modules: set[str]) -> str | None:
    """The xdist group of ``item``: one of :data:`FIRST_GROUPS`, :data:`LAST_GROUP` (every test
    of a module where a test uses a browser), its module's path where its
    module holds a module-scoped fixture it uses (started once, on one worker), else none."""
    module = item.nodeid.split("::")[0]
    if module == "tests/apps/test_load.py":
        return "load"
    if item.nodeid.startswith("tests/test_notebooks.py::test_notebook_runs["):
        return "notebooks"
    if module in browser_modules:  # the whole module on one worker: its fixtures start once
        return f"{LAST_GROUP}:{module}"
    info = getattr(item, "_fixtureinfo", None)
    defs = getattr(info, "name2fixturedefs", {}) or {}
    if any(d and d[-1].scope in ("module", "package", "class") for d in defs.values()):
        return module
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Group and order the tests for ``make test``'s ``-n 2 --dist loadgroup
    --no-loadscope-reorder``.

    Each test gets an ``xdist_group`` mark (:func:`_group`): the tests of one group run on one
    worker, in order, so the browser tests share one Chromium and one voila server, the
    notebooks share their busy processes (``NSM_TEST_LOAD``) and a module's fixture (a Dask
    cluster, a served voila, a solve) starts once.  The tests are then ordered as xdist hands
    them out: the groups of :data:`FIRST_GROUPS` first (the longest, so the rest runs beside
    them), then the groups and tests that hold a ``slow`` test, then the others, then
    :data:`LAST_GROUP` (by then, on a machine as fast as usual, the notebooks' busy processes are
    gone, as in a serial run);
    within each, collection order.  Without xdist the marks do nothing and the order is the same.
    """
    _mark_slow_tests(items)
    browser_modules = {
        item.nodeid.split("::")[0]
        for item in items
        if BROWSER_FIXTURES & set(getattr(item, "fixturenames", ()))
    }
    groups: dict[int, str | None] = {}
    for item in items:
        name = _group(item, browser_modules)
        if name is not None and not any(True for _ in item.iter_markers("xdist_group")):
            item.add_marker(pytest.mark.xdist_group(name))
        groups[id(item)] = name
    slow_units = {
        groups[id(item)] or item.nodeid for item in items if item.get_closest_marker("slow")
    }
    first_seen: dict[str, int] = {}
    for i, item in enumerate(items):
        first_seen.setdefault(groups[id(item)] or item.nodeid, i)

    def rank(pair: tuple[int, pytest.Item]) -> tuple[int, int, int]:
        i, item = pair
        unit = groups[id(item)] or item.nodeid
        if unit in FIRST_GROUPS:
            tier = FIRST_GROUPS.index(unit)
        elif unit.startswith(f"{LAST_GROUP}:"):
            tier = len(FIRST_GROUPS) + 2
        else:
            tier = len(FIRST_GROUPS) + (unit not in slow_units)
        return tier, first_seen[unit], i

    items[:] = [item for _, item in sorted(enumerate(items), key=rank)]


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
