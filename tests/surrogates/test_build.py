"""The surrogate build: exact folding of the normalisation, variant selection, determinism."""

import json

import numpy as np

from nsmlib.io import read_network
from nsmlib.network import random_mlp
from nsmlib.surrogates.build import build, fold_normalisation

TINY = {
    "simulator": "halftone-cmyk",
    "hidden": [12, 12],
    "samples": 3000,
    "epochs": 40,
    "domain": "spectral",
    "targets": "gray",
    "variants": ["plain", "l1", "stability"],
}


def test_fold_normalisation_is_exact():
    net = random_mlp([3, 8, 4], seed=0)
    lo, span = np.array([0.0, -2.0, 10.0]), np.array([1.0, 4.0, 60.0])
    mean, std = np.array([1.0, 2.0, -1.0, 0.5]), np.array([0.1, 2.0, 3.0, 0.5])
    folded = fold_normalisation(net, lo, span, mean, std, "f")
    x = lo + span * np.random.default_rng(0).random((50, 3))
    np.testing.assert_allclose(
        folded.forward(x), std * net.forward((x - lo) / span) + mean, atol=1e-10
    )


def test_build_selects_a_variant_and_is_deterministic(tmp_path):
    a = tmp_path / "a"
    b = tmp_path / "b"
    a.mkdir(), b.mkdir()
    meta = build("tiny", quick=True, time_limit=2.0, progress=False, out_dir=a, recipe=TINY)
    build("tiny", quick=True, time_limit=2.0, progress=False, out_dir=b, recipe=TINY)
    rows = meta["variants"]
    assert [r["variant"] for r in rows] == TINY["variants"]
    assert sum(r["shipped"] for r in rows) == 1
    shipped = next(r for r in rows if r["shipped"])
    plain = next(r for r in rows if r["variant"] == "plain")
    assert shipped["val_rmse"] <= 1.25 * plain["val_rmse"]
    assert meta["variant"] == shipped["variant"]
    na, nb = read_network(a / "tiny.pt"), read_network(b / "tiny.pt")
    for la, lb in zip(na.layers, nb.layers, strict=True):
        np.testing.assert_array_equal(la.weight, lb.weight)
    x = np.random.default_rng(1).random((20, 4))
    np.testing.assert_allclose(read_network(a / "tiny.onnx").forward(x), na.forward(x), atol=1e-5)
    assert json.loads((a / "tiny.json").read_text())["simulator"] == "halftone-cmyk"
