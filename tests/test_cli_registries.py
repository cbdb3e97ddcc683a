"""The command line's method choices are the registries': what Python registers, the CLI offers."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from nsmlib import cli, surrogates
from nsmlib.bounds import BOUND_METHODS, compute_bounds, interval_bounds
from nsmlib.methods import METHODS
from nsmlib.methods.milp import solve_milp


def _choices(parser, command: str, option: str) -> list[str]:
    sub = next(a for a in parser._actions if a.dest == "command")
    action = next(a for a in sub.choices[command]._actions if option in a.option_strings)
    return list(action.choices)


def test_every_registered_method_is_a_choice() -> None:
    parser = cli.build_parser()
    for command in ("invert", "batch"):
        assert _choices(parser, command, "--bounds") == list(BOUND_METHODS)
        assert _choices(parser, command, "--method") == list(METHODS)
    assert _choices(parser, "bounds", "--method") == list(BOUND_METHODS)
    assert "crown" in BOUND_METHODS


def test_nsmlib_bounds_by_crown_counts_what_the_library_computes() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "nsmlib", "bounds", "demo-peaks-2", "--method", "crown", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    spec = surrogates.load("demo-peaks-2")
    b = compute_bounds(spec.network, spec.lower, spec.upper, "crown")
    assert doc["method"] == "crown"
    assert [row["unstable"] for row in doc["layers"]] == b.unstable_per_layer()


def test_an_entry_added_in_python_is_offered_and_used(monkeypatch, capsys) -> None:
    used = {"bounds": 0, "solve": 0}

    def my_bounds(network, lower, upper, **options):
        used["bounds"] += 1
        return interval_bounds(network, lower, upper, **options)

    def my_solve(problem, options, *clock):
        used["solve"] += 1
        return solve_milp(problem, options, *clock)

    monkeypatch.setitem(BOUND_METHODS, "my-ibp", my_bounds)
    monkeypatch.setitem(METHODS, "my-milp", my_solve)
    parser = cli.build_parser()
    assert "my-ibp" in _choices(parser, "invert", "--bounds")
    assert "my-milp" in _choices(parser, "invert", "--method")
    spec = surrogates.load("demo-peaks-2")
    target = spec.network.forward(np.array([0.3, 0.6]))
    code = cli.main(
        ["invert", "demo-peaks-2", "--target", ",".join(map(str, target)), "--bounds", "my-ibp",
         "--method", "my-milp", "--time-limit", "30", "--threads", "1", "--json"]
    )  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and used["bounds"] >= 1 and used["solve"] == 1
    assert doc["status"] == "optimal" and doc["objective"] <= 1e-6
    # re-simulated: the design's prediction is the target
    x = np.array(doc["x"])
    assert np.abs(spec.network.forward(x) - target).sum() <= 1e-6


@pytest.mark.parametrize("option", ["--bounds", "--method"])
def test_a_name_not_registered_is_refused_with_the_choices(option, capsys) -> None:
    code = cli.main(["invert", "demo-peaks-2", "--target", "0.1", option, "nope", "--json"])
    err = capsys.readouterr().err
    assert code == 2 and "nope" in err and "milp" in err


def test_the_worst_case_offers_what_worst_case_takes() -> None:
    from nsmlib import robustness

    assert _choices(cli.build_parser(), "robustness", "--method") == list(robustness.METHODS)


def test_the_worst_case_choices_are_read_when_used_not_when_the_parser_is_built() -> None:
    code = (
        "import sys; from nsmlib import cli; p = cli.build_parser(); "
        "print('nsmlib.robustness' in sys.modules); "
        "sub = next(a for a in p._actions if a.dest == 'command'); "
        "act = next(a for a in sub.choices['robustness']._actions if a.dest == 'method'); "
        "print(list(act.choices) == list(__import__('nsmlib.robustness').robustness.METHODS))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True"]
