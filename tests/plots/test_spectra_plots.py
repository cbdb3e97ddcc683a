"""Spectra and nanosphere figures (:mod:`nsmlib.plots.spectra`): every builder draws what it is
given, with the documented traces, and refuses inconsistent input."""

from __future__ import annotations

import numpy as np
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import spectra as sp

WL = np.arange(400.0, 701.0, 10.0)


def test_spectra_with_swatches_colours_each_line():
    spectra = np.stack([np.full(31, 0.8), np.full(31, 0.05)])
    fig = sp.spectra_with_swatches(WL, spectra, ["white", "black"])
    lines, swatches = fig.data[:2], fig.data[2]
    assert [t.name for t in lines] == ["white", "black"]
    assert [t.line.color for t in lines] == list(swatches.marker.color)
    white, black = swatches.marker.color
    assert int(white[1:3], 16) > 200 and int(black[1:3], 16) < 90  # colours from the spectra
    long = sp.spectra_with_swatches(WL, spectra, ["short", "a rather long label"])
    assert list(long.layout.xaxis2.ticktext) == ["short", "#1"]
    assert long.data[1].name == "#1 a rather long label"
    fig = sp.spectra_with_swatches(WL, spectra, colors=["#010203", "#040506"])
    assert fig.data[0].line.color == "#010203"
    with pytest.raises(DimensionError):
        sp.spectra_with_swatches(WL[:-1], spectra)
    with pytest.raises(DimensionError, match="pass colors"):
        sp.spectra_with_swatches(np.arange(5), np.ones((2, 5)))


def test_overlay_spectra_one_colour_per_design_one_dash_per_kind():
    y = np.random.default_rng(0).random((3, 31))
    fig = sp.overlay_spectra(WL, {"simulator": y, "surrogate": y + 0.01}, ["a", "b", "c"])
    assert len(fig.data) == 6
    assert [t.line.dash for t in fig.data] == ["solid"] * 3 + ["dash"] * 3
    assert fig.data[0].line.color == fig.data[3].line.color
    assert fig.data[4].name == "b · surrogate"
    with pytest.raises(DimensionError):
        sp.overlay_spectra(WL, {"a": y, "b": y[:2]})
    with pytest.raises(InputError):
        sp.overlay_spectra(WL, {})


def test_nanosphere_cross_sections_draw_each_nonzero_layer():
    designs = np.array([[10.0, 20.0, 0.0, 30.0], [70.0, 70.0, 70.0, 70.0]])
    fig = sp.nanosphere_cross_sections(designs)
    circles = [s for s in fig.layout.shapes if s.type == "circle"]
    assert len(circles) == 3 + 4
    assert max(s.x1 for s in circles) == pytest.approx(280.0)
    assert {t.name for t in fig.data} == {"SiO2", "TiO2"}
    fig = sp.nanosphere_cross_sections(designs, spectra=np.ones((2, 201)), axis=np.arange(201))
    assert [t.name for t in fig.data][-2:] == ["(10, 20, 0, 30) nm", "(70, 70, 70, 70) nm"]
    with pytest.raises(InputError):
        sp.nanosphere_cross_sections(-designs)
    with pytest.raises(InputError):
        sp.nanosphere_cross_sections(designs, materials=("SiO2",))
