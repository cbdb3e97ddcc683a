"""The registries are the one source of the menus: the command line's choices and help, App 1's
bound picker and upload, and the README's tables are built from them (:mod:`nsmlib.registry`).

An entry added in Python shows up everywhere with no other edit, and is gone again once removed.
"""

from __future__ import annotations

import io
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

from nsmlib import cli, surrogates
from nsmlib.apps._bounds_view import BoundsView
from nsmlib.apps.upload import ModelUpload, read_upload
from nsmlib.bounds import BOUND_METHODS, compute_bounds, interval_bounds
from nsmlib.io import FILE_READERS, read_network, read_state_dict
from nsmlib.io.export import to_state_dict
from nsmlib.methods import METHODS
from nsmlib.methods.enumeration import solve_enumeration
from nsmlib.network import random_mlp
from nsmlib.registry import Entry, Registry

README = Path(__file__).resolve().parents[1] / "README.md"
REGISTRIES = {"bound method": BOUND_METHODS, "solve method": METHODS, "reader": FILE_READERS}


def _choices(parser, command: str, option: str) -> list[str]:
    sub = next(a for a in parser._actions if a.dest == "command")
    action = next(a for a in sub.choices[command]._actions if option in a.option_strings)
    return list(action.choices)


def _help(command: str, capsys) -> str:
    code = cli.main([command, "--help"])
    assert code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse wraps lines: compare words


# ------------------------------------------------------------------------------------------
# what every entry carries
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("what", list(REGISTRIES))
def test_every_entry_has_a_name_a_label_and_a_one_line_description(what) -> None:
    reg = REGISTRIES[what]
    assert isinstance(reg, Registry) and reg.what == what
    assert reg.names()
    for e in reg.entries():
        assert isinstance(e, Entry) and e.fn is reg[e.name] and callable(e.fn)
        assert e.name and e.label.strip() and e.description.strip(), e
        assert "\n" not in e.label and "\n" not in e.description, e
        assert reg.label(e.name) == e.label and reg.description(e.name) == e.description


def test_the_shipped_entries() -> None:
    assert BOUND_METHODS.names() == ["auto", "ibp", "crown", "lp", "milp"]
    # more solve methods may come (a worst case): the shipped ones stay, in this order
    assert METHODS.names()[:5] == ["auto", "milp", "bab", "enumeration", "decomposition"]
    assert FILE_READERS.names() == [".onnx", ".pt", ".pth", ".ckpt"]
    assert BOUND_METHODS.label("milp") == "MILP (Alg. 1)"
    assert BOUND_METHODS.label("ibp") == "interval"


def test_the_readme_tables_are_the_registries() -> None:
    tables = cli.readme_tables()
    assert tables in README.read_text(encoding="utf-8")
    assert BOUND_METHODS.markdown_table() in tables and METHODS.markdown_table() in tables
    assert FILE_READERS.markdown_table(("suffix", "label", "what it reads")) in tables
    for reg in REGISTRIES.values():
        for e in reg.entries():
            assert f"| `{e.name}` | {e.label} | {e.description} |" in tables


def test_the_help_lists_every_entry(capsys) -> None:
    text = _help("invert", capsys)
    for reg in (BOUND_METHODS, METHODS):
        for e in reg.entries():
            assert f"{e.name}: {e.description}" in text
    assert ", ".join(FILE_READERS) in text
    text = _help("bounds", capsys)
    assert all(f"{e.name}: {e.description}" in text for e in BOUND_METHODS.entries())


# ------------------------------------------------------------------------------------------
# an entry added in Python: the command line and the apps offer it, with no other edit
# ------------------------------------------------------------------------------------------


def ibp2(network, lower, upper, **options):
    """Interval bounds under another name (a bound method registered by a test)."""
    CALLS["ibp2"] += 1
    return interval_bounds(network, lower, upper, **options)


def enumerate2(problem, options, *clock):
    """Enumeration under another name (a solve method registered by a test)."""
    CALLS["enumerate2"] += 1
    return solve_enumeration(problem, options, *clock)


CALLS = {"ibp2": 0, "enumerate2": 0}
IBP2 = ("ibp2", "interval, again", "interval bounds under another name, for a test")
ENUM2 = ("enumerate2", "enumeration, again", "enumeration under another name, for a test")


@pytest.fixture
def added():
    """``ibp2`` and ``enumerate2`` registered for one test, then removed."""
    BOUND_METHODS.add(IBP2[0], ibp2, *IBP2[1:])
    METHODS.add(ENUM2[0], enumerate2, *ENUM2[1:])
    CALLS.update(ibp2=0, enumerate2=0)
    try:
        yield
    finally:
        BOUND_METHODS.pop("ibp2", None)
        METHODS.pop("enumerate2", None)


def test_an_added_bound_method_is_offered_by_the_command_line(added, capsys) -> None:
    parser = cli.build_parser()
    for command in ("invert", "batch"):
        assert _choices(parser, command, "--bounds")[-1] == "ibp2"
        assert _choices(parser, command, "--method")[-1] == "enumerate2"
    assert _choices(parser, "bounds", "--method") == BOUND_METHODS.names()
    text = _help("invert", capsys)
    assert f"ibp2: {IBP2[2]}" in text and f"enumerate2: {ENUM2[2]}" in text
    # and run: the command computes what the library computes by interval bounds
    code = cli.main(["bounds", "demo-peaks-2", "--method", "ibp2", "--json"])
    doc = json.loads(capsys.readouterr().out)
    spec = surrogates.load("demo-peaks-2")
    ref = compute_bounds(spec.network, spec.lower, spec.upper, "ibp")
    assert code == 0 and CALLS["ibp2"] == 1 and doc["method"] == "ibp2"
    assert [row["unstable"] for row in doc["layers"]] == ref.unstable_per_layer()


def test_an_added_solve_method_is_run_by_the_command_line(added, capsys) -> None:
    spec = surrogates.load("demo-peaks-2")
    lo, up = np.asarray(spec.lower, float), np.asarray(spec.upper, float)
    x_true = lo + (up - lo) * np.array([2, 3]) / 4  # a point of the 4-step grid
    target = spec.network.forward(x_true)
    code = cli.main(
        ["invert", "demo-peaks-2", "--target", ",".join(map(repr, target.tolist())),
         "--lower", ",".join(map(repr, lo.tolist())), "--upper", ",".join(map(repr, up.tolist())),
         "--grid", "4", "--method", "enumerate2", "--bounds", "ibp2", "--threads", "1", "--json"]
    )  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and CALLS["enumerate2"] == 1, doc
    assert doc["status"] == "optimal" and doc["objective"] <= 1e-9
    x = np.array(doc["x"])  # re-simulated: the design's prediction is the target
    assert np.abs(spec.network.forward(x) - target).sum() <= 1e-9


def test_an_added_bound_method_is_a_button_of_the_bound_picker(added) -> None:
    view = BoundsView()
    assert list(view.toggle.options) == [(e.label, e.name) for e in BOUND_METHODS.entries()]
    assert view.toggle.options[-1] == ("interval, again", "ibp2")
    assert view.toggle.tooltips[-1] == IBP2[2]
    assert view.toggle.value == "auto"
    longest = max(len(label) for label, _ in view.toggle.options)
    assert int(view.toggle.style.button_width.removesuffix("px")) >= 8 * longest + 16
    view.method = "ibp2"
    assert view.method == "ibp2"
    # removed: a new view no longer offers it, and an old one drops it on refresh
    BOUND_METHODS.pop("ibp2")
    assert "ibp2" not in [m for _, m in BoundsView().toggle.options]
    view.refresh()
    assert [m for _, m in view.toggle.options] == BOUND_METHODS.names()
    assert view.method == "auto" and len(view.toggle.tooltips) == len(BOUND_METHODS)
    with pytest.raises(ValueError, match="unknown bound method 'ibp2'"):
        view.method = "ibp2"


def test_a_method_registered_after_the_view_was_built_can_be_picked() -> None:
    view = BoundsView()
    assert "ibp2" not in [m for _, m in view.toggle.options]
    BOUND_METHODS.add(IBP2[0], ibp2, *IBP2[1:])
    try:
        view.method = "ibp2"  # the picker rebuilds its buttons from the registry
        assert view.method == "ibp2" and view.toggle.options[-1] == ("interval, again", "ibp2")
    finally:
        BOUND_METHODS.pop("ibp2")


def _pt_bytes(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def test_an_added_reader_reads_and_is_offered_by_the_help_and_the_upload(tmp_path, capsys):
    net = random_mlp([3, 8, 2], seed=3, name="tiny")
    path = tmp_path / "tiny.weights"
    path.write_bytes(_pt_bytes(to_state_dict(net)))
    with pytest.raises(Exception, match="expected one of"):
        read_network(path)
    FILE_READERS.add(".weights", read_state_dict, "weights", "a state dict under a test's suffix")
    try:
        xs = np.random.default_rng(0).uniform(0, 1, size=(20, 3))
        assert np.allclose(read_network(path).forward(xs), net.forward(xs), atol=1e-6)
        assert ".weights" in _help("invert", capsys)
        button = ModelUpload(on_model=lambda s: None, guard=lambda: None).button
        assert button.accept.split(",") == FILE_READERS.names()
        s = read_upload("tiny.weights", path.read_bytes())
        assert np.allclose(s.network.forward(xs), net.forward(xs), atol=1e-6)
    finally:
        FILE_READERS.pop(".weights")
    assert ".weights" not in ModelUpload(lambda s: None, lambda: None).button.accept
    assert ".weights" not in _help("invert", capsys)


def test_a_problem_extends_a_copy_of_the_solve_methods() -> None:
    from nsmlib.problem import InverseProblem

    spec = surrogates.load("demo-peaks-2")
    target = spec.network.forward(np.array([0.3, 0.6]))
    problem = InverseProblem(
        spec.network, target, spec.lower, spec.upper, methods={"enumerate2": enumerate2}
    )
    assert isinstance(problem.methods, Registry)
    assert problem.methods.names() == [*METHODS.names(), "enumerate2"]
    assert problem.methods.label("bab") == METHODS.label("bab")
    assert "enumerate2" not in METHODS


def test_the_worst_case_app_offers_the_worst_case_methods_by_their_labels() -> None:
    from nsmlib import robustness
    from nsmlib.apps.robust import METHODS as MENU

    assert MENU == {m: METHODS.label(m) for m in robustness.METHODS}


# ------------------------------------------------------------------------------------------
# the Registry itself
# ------------------------------------------------------------------------------------------


def _double(x):
    """Twice ``x``.

    More words that are not the description."""
    return 2 * x


def _triple(x):
    return 3 * x


def test_a_registry_keeps_labels_and_descriptions() -> None:
    reg = Registry("thing")
    reg["double"] = _double  # label: the name; description: the docstring's first paragraph
    reg.add("triple", _triple, "x3", "three\n   times")
    assert reg["double"](2) == 4
    assert reg.entry("double") == Entry("double", "double", "Twice ``x``.", _double)
    assert reg.description("triple") == "three times" and reg.label("triple") == "x3"
    reg["triple"] = _double  # replaced: keeps its label and description
    assert reg.label("triple") == "x3" and reg["triple"] is _double
    assert reg.menu() == [("double", "double"), ("x3", "triple")]
    assert reg.help() == "double: Twice ``x``.; triple: three times"

    @reg.register("quad", "x4", "four | times")
    def quad(x):
        return 4 * x

    assert quad(1) == 4 and reg["quad"] is quad
    assert "| `quad` | x4 | four \\| times |" in reg.markdown_table()
    del reg["double"]
    assert reg.names() == ["triple", "quad"]
    reg.pop("quad")
    assert reg.names() == ["triple"] and reg.markdown_table().count("\n") == 3


def test_copies_are_registries_and_leave_the_original_alone() -> None:
    reg = Registry("thing")
    reg.add("double", _double, "x2", "two times")
    more = reg.extended({"triple": _triple})
    assert isinstance(more, Registry) and more.names() == ["double", "triple"]
    assert more.label("double") == "x2" and reg.names() == ["double"]
    both = reg | {"triple": _triple}
    assert both.names() == ["double", "triple"] and reg.names() == ["double"]
    back = pickle.loads(pickle.dumps(more))
    assert back == more and back.entry("double") == more.entry("double") and back.what == "thing"
    other = Registry("thing")
    other.update(reg)  # from a registry: with its labels
    other.setdefault("triple", _triple)
    other |= {"quad": _double}
    assert other.label("double") == "x2" and other.names() == ["double", "triple", "quad"]
    other.clear()
    assert not other and other.names() == []


def test_a_registry_refuses_what_it_cannot_offer() -> None:
    reg = Registry("bound method")
    with pytest.raises(ValueError, match="non-empty string"):
        reg.add("", _double)
    with pytest.raises(TypeError, match="bound method 'x' must be callable"):
        reg["x"] = 3  # type: ignore[assignment]
    reg.add("double", _double)
    reg["triple"] = _triple  # no docstring: the description still says what it is
    assert reg.description("triple") == "bound method 'triple'"
    with pytest.raises(KeyError, match="unknown bound method 'nope'; choose one of double"):
        reg.entry("nope")
