"""The ink-library generator (:mod:`nsmlib.physics.halftone.inks`): what it generates, and that
the stored ``inks.json`` is exactly its output."""

from __future__ import annotations

import json

import numpy as np

from nsmlib.physics import halftone as ht


def test_ink_library() -> None:
    inks = ht.ink_library()
    names = [ink.name for ink in inks]
    assert len(inks) >= 44 and len(set(names)) == len(names)
    assert names[:8] == list(ht.PROCESS_INKS + ht.SPOT_INKS)
    for ink in inks:
        t = ink.transmittance
        assert t.shape == (31,) and np.all(t > 0) and np.all(t <= 1)
        assert np.abs(np.diff(t, 2)).max() < 0.1, ink.name  # smooth: bounded curvature
        assert ink.color.startswith("#") and len(ink.color) == 7
        assert all(0 <= c <= 1 for c in ink.rgb)
    # chromatic inks spread around the hue circle: every 60-degree sector holds several
    hues = np.array([ink.hue for ink in inks if np.hypot(*ink.lab[1:]) > 30])
    sectors = np.bincount((hues // 60).astype(int), minlength=6)
    assert np.all(sectors >= 3), sectors
    paper = ht.paper_white()
    assert np.all((paper > 0.8) & (paper < 0.9)) and np.abs(np.diff(paper, 2)).max() < 0.02
    assert paper[:10].mean() > paper[-10:].mean()  # bluish


def test_regeneration_is_deterministic() -> None:
    text = ht.ink_library_text()
    assert text == ht.INK_LIBRARY_PATH.read_text(), "run `python -m nsmlib.physics.halftone`"
    assert ht.ink_library_text(ht.generate_ink_library()) == text
    data = json.loads(text)
    assert len(data["inks"]) == len(ht.ink_library())
    other = ht.generate_ink_library(seed=ht.LIBRARY_SEED + 1)
    assert other["inks"][:8] == data["inks"][:8] and other["inks"] != data["inks"]


def test_module_entry_point_writes_the_library(tmp_path, monkeypatch, capsys) -> None:
    import runpy

    from nsmlib.physics.halftone import inks

    target = tmp_path / "inks.json"
    monkeypatch.setattr(inks, "INK_LIBRARY_PATH", target)
    runpy.run_module("nsmlib.physics.halftone", run_name="__main__")  # python -m ...
    assert target.read_text() == ht.INK_LIBRARY_PATH.read_text()
    assert f"wrote {len(ht.ink_library())} inks to {target}" in capsys.readouterr().out
