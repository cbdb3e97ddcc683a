"""Swatch figures (:mod:`nsmlib.plots.colours`): every builder draws what it is given, with the
documented traces, and refuses inconsistent input."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from nsmlib.errors import DimensionError, InputError
from nsmlib.plots import colours as sw


@pytest.mark.parametrize(
    ("colors", "expected"),
    [
        (["#000000", "#ffffff"], ["#000000", "#ffffff"]),
        ("#123456", ["#123456"]),
        (np.array([[0.0, 0.5, 1.0], [2.0, -1.0, 1.0]]), ["#0080ff", "#ff00ff"]),
        ([1.0, 0.0, 0.0], ["#ff0000"]),
    ],
)
def test_as_hex_accepts_strings_and_floats(colors, expected):
    assert sw.as_hex(colors) == expected


def test_as_hex_refuses_other_shapes():
    with pytest.raises(DimensionError):
        sw.as_hex(np.zeros((2, 4)))


def test_display_colours_from_spectra_or_given():
    spectra = np.stack([np.full(31, 0.8), np.full(31, 0.05)])
    white, black = sw.display_colours(spectra)
    assert int(white[1:3], 16) > 200 and int(black[1:3], 16) < 90
    assert sw.display_colours(spectra, ["#010203", "#040506"]) == ["#010203", "#040506"]
    with pytest.raises(InputError, match="1 colours for 2 ramp levels"):
        sw.display_colours(spectra, ["#010203"], stem="ramp levels")
    with pytest.raises(DimensionError, match="pass colors"):
        sw.display_colours(np.ones((2, 5)))


def test_swatch_grid_lays_out_rows():
    fig = sw.swatch_grid(["#ff0000"] * 5, list("abcde"), columns=2, outline=[1, 0, 0, 0, 1])
    (tr,) = fig.data
    assert list(tr.x) == [0, 1, 0, 1, 0] and list(tr.y) == [0, 0, 1, 1, 2]
    assert list(tr.text) == list("abcde")
    assert list(tr.marker.line.width) == [3, 1, 1, 1, 3]


@pytest.mark.parametrize(
    ("labels", "kw"),
    [(["a", "b"], {}), (None, {"columns": 0}), (None, {"outline": [True, False]})],
)
def test_swatch_grid_refuses_inconsistent_input(labels, kw):
    with pytest.raises(InputError):
        sw.swatch_grid(["#ff0000"], labels, **kw)


def test_ink_swatches_outline_selected_inks():
    inks = [
        SimpleNamespace(name="cyan", color="#00bfdd", kind="process", lab=(68.8, -46.0, -30.0)),
        SimpleNamespace(name="red", color="#dd2020", kind="spot", lab=(50.0, 60.0, 40.0)),
    ]
    fig = sw.ink_swatches(inks, selected=["red"])
    assert list(fig.data[0].marker.color) == ["#00bfdd", "#dd2020"]
    assert list(fig.data[0].marker.line.width) == [1, 3]
    assert "L*a*b* 68.8" in fig.data[0].hovertext[0]
    with pytest.raises(InputError, match="not in the library"):
        sw.ink_swatches(inks, selected=["gold"])


def test_ink_swatches_of_the_real_library():
    from nsmlib.physics import halftone

    inks = halftone.ink_library()
    fig = sw.ink_swatches(inks, selected=[i.name for i in inks[:4]])
    assert len(fig.data[0].x) == len(inks)


def test_swatch_matrix_rows_and_columns():
    fig = sw.swatch_matrix(
        {"target": ["#111111", "#222222"], "print": np.full((2, 3), 0.5)}, ["t0", "t1"]
    )
    (tr,) = fig.data
    assert list(tr.y) == ["target", "target", "print", "print"]
    assert list(tr.marker.color)[2:] == ["#808080", "#808080"]
    assert list(fig.layout.xaxis.ticktext) == ["t0", "t1"]


@pytest.mark.parametrize(
    ("rows", "error"),
    [({"a": ["#000000"], "b": ["#000000", "#111111"]}, DimensionError), ({}, InputError)],
)
def test_swatch_matrix_refuses_inconsistent_rows(rows, error):
    with pytest.raises(error):
        sw.swatch_matrix(rows)
