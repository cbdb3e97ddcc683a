"""Spectral-separation figures (:mod:`nsmlib.plots.separation`): every builder draws what it is
given, with the documented traces, and refuses inconsistent input."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from nsmlib.errors import InputError
from nsmlib.plots import separation as sep


def test_gray_ramp_figure_selected_targets():
    ramp = np.repeat(np.linspace(0.01, 0.8, 11)[:, None], 31, axis=1)
    fig = sep.gray_ramp_figure(ramp, [0, 5, 10])
    assert len(fig.data[0].x) == 11 and list(fig.data[1].x) == [0, 5, 10]
    assert fig.data[1].y[1] == pytest.approx(ramp[5, 0])
    with pytest.raises(InputError):
        sep.gray_ramp_figure(ramp, [11])


def test_delta_e_bars_panels_and_illuminants():
    de = {"4-ink": {"D65": [0.1, 0.2], "A": [0.3, 0.4]}, "44-ink": {"D65": [1, 2], "A": [3, 4]}}
    fig = sep.delta_e_bars(de, ["t0", "t1"])
    assert len(fig.data) == 4
    assert [t.name for t in fig.data] == ["D65", "A", "D65", "A"]
    assert fig.data[1].marker.color == sep.ILLUMINANT_COLORS["A"]
    assert [t.showlegend for t in fig.data] == [True, True, False, False]


def test_inversion_table_rows_and_shading():
    ok = SimpleNamespace(status="optimal", objective=0.1, bound=0.1, gap=0.0, seconds=1.0,
                         binaries=12)  # fmt: skip
    late = SimpleNamespace(status="time_limit", objective=0.2, bound=0.05, gap=0.75, seconds=5,
                           binaries=12)  # fmt: skip
    fig = sep.inversion_table({"a": [ok, late]}, ["t0", "t1"])
    cells = dict(zip(fig.data[0].header.values, fig.data[0].cells.values, strict=True))
    assert list(cells["status"]) == ["optimal", "time limit"]
    assert list(cells["gap"]) == ["0 %", "75 %"]
    assert fig.data[0].cells.fill.color[0][0] != fig.data[0].cells.fill.color[0][1]
