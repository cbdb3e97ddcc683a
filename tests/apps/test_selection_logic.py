"""App 2 (:mod:`nsmlib.apps.selection`) without a browser: targets, solve, swatches, uploads."""

from __future__ import annotations

import html
import io
from types import SimpleNamespace

import numpy as np
import pytest

from nsmlib.apps.selection import (
    MAX_SIDE,
    SelectionApp,
    UploadError,
    spectral_libraries,
    swatches_html,
    validate_upload,
)


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def test_spectral_libraries():
    libs = spectral_libraries()
    assert "spectral-44ink" in libs and "spectral-4ink" in libs
    assert all(name.startswith("spectral") for name in libs)


def test_targets_toggle_and_random():
    app = SelectionApp(library="spectral-4ink")
    assert app.image.shape[2] == 31 and app.truth is not None
    app.toggle_point(1, 2)
    app.toggle_point(3, 4)
    assert app.points == [(1, 2), (3, 4)]
    app.toggle_point(1, 2)
    assert app.points == [(3, 4)]
    assert list(app.figure.data[1].x) == [4] and list(app.figure.data[1].y) == [3]
    # a click on the painting (plotly passes the pixel's x = column, y = row)
    app._on_image_click(None, SimpleNamespace(xs=[5.0], ys=[2.0]), None)
    assert (2, 5) in app.points
    app.pick_random(3)
    first = list(app.points)
    assert len(first) == 3 and len(set(first)) == 3
    app.pick_random(3)
    assert app.points == first  # seeded
    assert app.targets.shape == (3, 31)
    np.testing.assert_array_equal(app.targets[0], app.image[first[0]])
    # no targets: a message, no solve
    app.clear_targets()
    assert app.solve(blocking=True) is None
    assert "no targets" in app.status.value


@pytest.mark.slow
def test_solve_shared_selection():
    app = SelectionApp(time_limit=6.0)
    app.d_slider.value = 2
    app.pick_random(3)
    res = app.solve(blocking=True)
    assert res is not None, app.error
    assert res.selected is not None and 1 <= len(res.selected) <= 2
    assert res.x.shape == (3, app.surrogate.network.input_size)
    unselected = np.setdiff1d(np.arange(res.x.shape[1]), res.selected)
    assert np.all(np.abs(res.x[:, unselected]) <= 1e-9)
    np.testing.assert_allclose(res.prediction, app.surrogate.network.forward(res.x), atol=1e-9)
    assert np.isfinite(res.gap)
    names = [app.surrogate.input_names[i] for i in res.selected]
    for n in names:
        assert f"data-ink='{n}'" in app.swatches.value
    assert app.swatches.value.count("class='nsm-swatch'") == len(names)
    assert "nsm-verdict" in app.swatches.value
    assert "data-state='done'" in app.status.value and "gap" in app.status.value
    assert len(app.figure.data[5].y) == 3 * 32  # 3 spectra joined by None
    inc = list(app.figure.data[2].y)
    assert inc and inc[-1] == pytest.approx(res.objective, rel=1e-6, abs=1e-9)
    assert app.solve_button.disabled is False and app.stop_button.disabled is True


def test_swatches_html_marks_truth():
    out = swatches_html(["a", "b"], ["#ff0000", "#00ff00"], truth={"a"})
    assert "background:#ff0000" in out and "a ✓" in out and "b ✗" in out


@pytest.mark.parametrize(
    ("name", "arr", "needle"),
    [
        ("img.png", np.zeros((2, 2, 31)), "not a .npy"),
        ("img.npy", np.zeros((4, 4)), "expected (h, w, 31)"),
        ("img.npy", np.zeros((4, 4, 30)), "expected (h, w, 31)"),
        ("img.npy", np.zeros((MAX_SIDE + 1, 4, 31)), "at most"),
        ("img.npy", np.full((2, 2, 31), np.nan), "NaN"),
        ("img.npy", np.full((2, 2, 31), 1.5), "[0, 1]"),
        ("img.npy", np.full((2, 2, 31), -0.1), "[0, 1]"),
        ("img.npy", np.array(["a", "b"]), "no numeric"),
    ],
)
def test_upload_rejected(name, arr, needle):
    with pytest.raises(UploadError, match=None) as info:
        validate_upload(name, _npy(arr))
    assert needle in str(info.value)


def test_upload_garbage_and_size():
    with pytest.raises(UploadError, match="could not read"):
        validate_upload("x.npy", b"not a numpy file")
    with pytest.raises(UploadError, match="limit"):
        validate_upload("x.npy", b"\0" * 3_000_000)


def test_upload_through_app():
    app = SelectionApp(library="spectral-4ink")
    assert not app.load_upload("bad.npy", _npy(np.full((3, 3, 31), 2.0)))
    assert "upload rejected" in app.status.value and "data-state='error'" in app.status.value
    img = np.random.default_rng(0).uniform(0, 1, (5, 7, 31))
    assert app.load_upload("good.npy", _npy(img))
    np.testing.assert_array_equal(app.image, img)
    assert app.truth is None and app.points == []
    assert "loaded good.npy" in app.status.value
    assert app.figure.data[0].z.shape == (5, 7, 3)
    # the FileUpload widget path (ipywidgets 8 value: tuple of dicts)
    app._on_upload({"new": ({"name": "bad.txt", "content": memoryview(b"x")},)})
    assert "not a .npy" in app.status.value


@pytest.mark.slow
def test_default_pixels_give_a_verdict_worth_reading():
    app = SelectionApp(targets=3, threads=1)  # the notebook's default
    truth = list(app.truth)
    assert len(app.points) == 3
    for r, c in app.points:  # pixels where both true inks show
        assert np.all(app.coverages[r, c] >= 0.25)
    res = app.solve(blocking=True)
    assert res is not None and res.status == "optimal", app.error
    chosen = {app.surrogate.input_names[i] for i in res.selected}
    assert chosen == set(truth)
    assert "data-match='true'" in app.swatches.value
    assert app.explanation.startswith(f"the painting's true pair is {' + '.join(truth)}")
    assert "the MILP chose it" in app.explanation and "nsm-verdict-why" in app.swatches.value
    # pixels where one true ink barely shows: another ink stands in, and the words say why
    app.pick_random(3, seed=0)
    res = app.solve(blocking=True)
    chosen = [app.surrogate.input_names[i] for i in res.selected]
    assert res.status == "optimal" and set(chosen) != set(truth)  # seeded: blue 3 at 8 %
    assert "data-match='false'" in app.swatches.value
    assert "in place of" in app.explanation and "of the true pair" in app.explanation
    assert f"the MILP chose {' + '.join(chosen)}" in app.explanation


@pytest.mark.parametrize(
    ("typed", "said", "d"),
    [
        ("9", "D: 9 is above the upper limit 4; set to 4", 4),
        ("0", "D: 0 is below the lower limit 1; set to 1", 1),
        ("2.6", "D: 2.6 is not a whole number; set to 3", 3),
        ("two", "D: 'two' is not a number; value kept", 2),
        ("3", "", 3),
    ],
)
def test_a_typed_d_out_of_range_is_said(typed, said, d):
    app = SelectionApp(library="spectral-4ink", D=2)
    assert app.d_slider.readout is False  # the browser's readout would clamp in silence
    app.d_entry.type(typed)
    assert app.d_slider.value == d and app.d_entry.text.value == str(d)
    shown = html.unescape(app.d_entry.message.value)
    assert (said in shown) if said else shown == ""
    row = next(c for c in app.widget.children if app.d_slider in getattr(c, "children", ()))
    assert app.d_entry.text in row.children and app.d_entry.message in row.children
