"""Surrogate-training figures (:mod:`nsmlib.plots.training`): every builder draws what it is
given, with the documented traces, and refuses inconsistent input."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import training as tp


def _variant(name, rmse, unstable, shipped=False, ok=True):
    return {
        "variant": name,
        "options": {} if name == "plain" else {"l1": 3e-6},
        "val_rmse": rmse,
        "unstable_ibp": [u + 5 for u in unstable],
        "unstable_lp": unstable,
        "solves": [{"status": "optimal", "seconds": 1.5, "gap": 0.0, "objective": 0.1}],
        "accurate_enough": ok,
        "shipped": shipped,
    }


META = {
    "name": "toy",
    "output_std": 0.2,
    "selection": {"rule": "fastest inversion among variants with val RMSE <= 1.25 x plain"},
    "variants": [
        _variant("plain", 0.010, [30, 20]),
        _variant("l1", 0.011, [10, 8], shipped=True),
        _variant("stability", 0.020, [2, 1], ok=False),
    ],
}


def test_training_curves_train_and_validation():
    hist = [(0, 1.0, 1.1), (25, 0.2, 0.25), (49, 0.1, 0.12)]
    fig = tp.training_curves(hist)
    assert [t.name for t in fig.data] == ["train", "validation"]
    assert list(fig.data[1].y) == [1.1, 0.25, 0.12]
    fig = tp.training_curves({"a": hist, "b": hist})
    assert len(fig.data) == 4 and fig.data[2].name == "b · train"


def test_parity_plot_reports_rmse_and_subsamples():
    rng = np.random.default_rng(1)
    sim = rng.random((50, 31))
    fig = tp.parity_plot({"s": (sim, sim + 0.1)}, max_points=100)
    assert fig.data[0].name == "diagonal" and len(fig.data[1].x) == 100
    assert "RMSE 0.1" in fig.layout.annotations[0].text
    fig = tp.parity_plot({"a": (sim, sim), "b": (sim[:3], sim[:3])})
    assert len(fig.data) == 4 and len(fig.data[3].x) == 3 * 31
    with pytest.raises(DimensionError):
        tp.parity_plot({"s": (sim, sim[:, :3])})


def test_variant_tradeoff_marks_shipped_and_limit():
    fig = tp.variant_tradeoff(META)
    limit, variants, shipped = fig.data
    assert limit.y[0] == pytest.approx(1.25 * 0.010)
    assert list(variants.x) == [50, 18, 3] and list(variants.text) == [
        "plain",
        "l1",
        "stability",
    ]
    assert list(shipped.x) == [18]
    assert variants.marker.color[2] == "#bdbdbd"  # too inaccurate to ship
    fig = tp.variant_tradeoff({"one": META, "two": META})
    assert len(fig.data) == 6
    with pytest.raises(InputError, match="no training variants"):
        tp.variant_tradeoff({"name": "x", "variants": []})


def test_variant_table_rows():
    fig = tp.variant_table(META)
    (table,) = fig.data
    assert isinstance(table, go.Table)
    cells = dict(zip(table.header.values, table.cells.values, strict=True))
    assert list(cells["shipped"]) == ["", "yes", ""]
    assert list(cells["unstable LP"]) == ["50", "18", "3"]
    assert list(cells["RMSE / std"])[0] == "0.050"
    assert "fastest inversion" in fig.layout.title.text
