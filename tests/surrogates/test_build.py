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


TINY_DECODER = {
    "simulator": "metasurface-4cyl",
    "hidden": [16, 150],
    "samples": 2000,
    "epochs": 50,
    "domain": "metasurface",
    "targets": "held-out",
    "variants": ["plain"],
    "architecture": {"fc": [16, 150], "start": [2, 75], "up": [[2, 4, 2, 1], [2, 4, 2, 1]],
                     "kernel": 3},
}  # fmt: skip


def test_convolutional_recipe_ships_conv_nodes_and_is_deterministic(tmp_path):
    import onnx
    import onnxruntime as ort

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    meta = build("dec", quick=True, time_limit=2.0, progress=False, out_dir=a, recipe=TINY_DECODER)
    build("dec", quick=True, time_limit=2.0, progress=False, out_dir=b, recipe=TINY_DECODER)
    assert not (a / "dec.pt").exists()  # a dense state dict would hold the convolutions' matrices
    ops = {n.op_type for n in onnx.load(a / "dec.onnx").graph.node}
    assert {"ConvTranspose", "Conv", "BatchNormalization"} <= ops
    assert meta["architecture"] == TINY_DECODER["architecture"]
    na, nb = read_network(a / "dec.onnx"), read_network(b / "dec.onnx")
    assert [layer.kind for layer in na.layers][-2:] == ["convtranspose1d", "conv1d"]
    for la, lb in zip(na.layers, nb.layers, strict=True):
        np.testing.assert_array_equal(la.weight, lb.weight)
    # the normalisation is folded: the file predicts spectra in the simulator's units
    from nsmlib.physics import get

    sim = get("metasurface-4cyl")
    x = sim.sample(50, seed=3)
    y = ort.InferenceSession(str(a / "dec.onnx")).run(None, {"x": x.astype(np.float32)})[0]
    np.testing.assert_allclose(na.forward(x), y, atol=1e-4)
    assert meta["val_rmse"] < 2 * sim.simulate(x).std()  # trained a little, in the right units
