"""Figure helpers of notebook 07 (:mod:`nsmlib.plots.robustness`): every builder draws what it
is given, with the documented traces, and refuses inconsistent input."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import robustness as rb

RANK = [
    {"index": 2, "objective": 0.06, "worst": 0.10, "bound": 0.11, "status": "optimal"},
    {"index": 0, "objective": 0.05, "worst": 0.11, "bound": 0.12, "status": "time_limit"},
    {"index": 1, "objective": 0.07, "worst": 0.12, "bound": float("inf"), "status": "time_limit"},
]


def test_nominal_vs_worst_draws_the_certified_interval():
    fig = rb.nominal_vs_worst(RANK, sampled_max=[0.09, 0.10, 0.11], eps=0.02)
    worst, sampled, diag = fig.data
    assert list(worst.text) == ["design 2", "design 0", "design 1"]
    assert np.allclose(worst.x, [0.06, 0.05, 0.07]) and np.allclose(worst.y, [0.10, 0.11, 0.12])
    assert np.allclose(worst.error_y.array, [0.01, 0.01, 0.0])  # no bar without a finite bound
    assert np.allclose(sampled.y, [0.09, 0.10, 0.11])
    assert diag.mode == "lines" and "0.02" in fig.layout.title.text
    named = rb.nominal_vs_worst(RANK, labels=["a", "b", "c"])
    assert list(named.data[0].text) == ["a", "b", "c"]
    with pytest.raises(InputError):
        rb.nominal_vs_worst(RANK, labels=["a"])
    with pytest.raises(DimensionError):
        rb.nominal_vs_worst(RANK, sampled_max=[0.1])
    with pytest.raises(InputError):
        rb.nominal_vs_worst([])


def test_robustness_curves_lines_per_design():
    fig = rb.robustness_curves(
        [0.01, 0.02],
        {"A": [0.07, 0.11], "B": [0.08, float("inf")]},
        attained={"A": [0.07, 0.10]},
        nominal={"A": 0.05, "B": 0.06},
    )
    assert [t.name for t in fig.data] == [
        "A · certified bound",
        "A · attained",
        "B · certified bound",
    ]
    assert list(fig.data[0].x) == [0.0, 0.01, 0.02] and fig.data[0].y[0] == 0.05
    assert np.isnan(fig.data[2].y[-1])
    assert fig.data[1].line.dash == "dot"
    with pytest.raises(DimensionError):
        rb.robustness_curves([0.01], {"A": [0.1, 0.2]})
    with pytest.raises(InputError):
        rb.robustness_curves([0.01], {})


def test_perturbation_samples_boxes_and_markers():
    samples = {"A": np.array([0.05, 0.06, 0.09]), "B": np.array([0.06, 0.1])}
    fig = rb.perturbation_samples(
        samples,
        {"A": 0.1, "B": float("inf")},
        attained={"A": 0.095, "B": 0.11},
        nominal={"A": 0.05, "B": 0.06},
    )
    boxes = [t for t in fig.data if isinstance(t, go.Box)]
    assert [b.name for b in boxes] == ["A", "B"]
    marks = {t.name: t for t in fig.data if isinstance(t, go.Scatter)}
    assert list(marks["certified bound"].x) == ["A"]  # B has no finite bound
    assert list(marks["worst case attained"].y) == [0.095, 0.11]
    assert list(marks["nominal"].x) == ["A", "B"]
    with pytest.raises(InputError):
        rb.perturbation_samples(samples, {"A": 0.1})
    with pytest.raises(InputError):
        rb.perturbation_samples({}, {})
