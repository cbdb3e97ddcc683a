"""nsmlib.report.exports: the JSON object and the CSV tables of a real solve, read back."""

import csv
import io
import json

import numpy as np
import pytest

from nsmlib import invert
from nsmlib.report import result_csv, result_json

SOLVE = {"time_limit": 20, "threads": 1}


@pytest.fixture(scope="module")
def no_design(peaks):
    """An infeasible result (the sum 5 is out of the box's reach): ``x`` is None."""
    s = peaks
    t = s.network.forward([0.4, 0.4])
    res = invert(s.network, t, s.lower, s.upper, total=5.0, **SOLVE)
    assert res.status == "infeasible" and res.x is None
    return res, t


@pytest.fixture(scope="module")
def several(peaks):
    """Two targets in one solve: ``x`` of shape (2, 2)."""
    s = peaks
    T = s.network.forward(np.array([[0.2, 0.3], [0.7, 0.9]]))
    res = invert(s.network, T, s.lower, s.upper, **SOLVE)
    assert res.x.shape == (2, 2)
    return res, T


def _strict(text):
    def bad(name):
        raise AssertionError(f"non-finite {name} in the JSON")

    return json.loads(text, parse_constant=bad)


@pytest.mark.parametrize("case", ["solved", "no_design", "several"])
def test_json_round_trips_the_result(request, peaks, case):
    res, t = request.getfixturevalue(case)
    out = _strict(result_json(res, t, surrogate=peaks, extra={"run": "test"}))
    base = res.to_dict()
    assert set(base) <= set(out)
    for key in ("status", "binaries", "unstable", "method", "bounds_method", "nodes", "message"):
        assert out[key] == base[key]
    for key in ("objective", "bound", "gap"):
        v = getattr(res, key)
        assert out[key] == (float(v) if np.isfinite(v) else None)
    assert out["timings"] == pytest.approx(res.timings)
    assert out["surrogate"] == "demo-peaks-2" and out["run"] == "test"
    assert out["nsmlib_version"] and out["certified"] == res.certified
    np.testing.assert_allclose(out["output_axis"], peaks.output_axis)
    np.testing.assert_allclose(out["target"], t)
    assert [e["time"] for e in out["trace"]] == [p.seconds for p in res.trace]
    assert all({"time", "incumbent", "bound", "source"} <= set(e) for e in out["trace"])
    if res.x is None:
        assert out["x"] is None and out["design"] is None and out["residual"] is None
        return
    np.testing.assert_array_equal(out["x"], res.x)
    np.testing.assert_array_equal(out["prediction"], res.prediction)
    np.testing.assert_allclose(out["residual"], res.prediction - t)
    x = np.atleast_2d(res.x)
    for i, name in enumerate(peaks.input_names):
        assert np.ravel(out["design"][name]).tolist() == x[:, i].tolist()


def test_json_generic_names_and_axis(solved):
    res, t = solved
    out = _strict(result_json(res, t))
    assert list(out["design"]) == ["x0", "x1"] and out["surrogate"] is None
    assert out["output_axis"] == list(range(len(t)))


def _table(text):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def _floats(text, columns):
    """The named columns of a CSV text as float arrays (empty fields as NaN)."""
    data = np.genfromtxt(io.StringIO(text), delimiter=",", names=True, dtype=None, encoding=None)
    return [np.atleast_1d(data[c]).astype(float) for c in columns]


@pytest.mark.parametrize("box", [False, True])
def test_csv_tables_read_back(solved, peaks, box):
    res, t = solved
    kw = {"lower": peaks.lower, "upper": peaks.upper} if box else {}
    tables = result_csv(res, t, input_names=peaks.input_names, output_axis=peaks.output_axis, **kw)
    head, body = _table(tables["design"])
    assert head == ["input", "value", *(["lower", "upper"] if box else [])]
    assert [r[0] for r in body] == peaks.input_names
    assert [float(r[1]) for r in body] == res.x.tolist()  # exact: floats written to round-trip
    if box:
        assert [float(r[2]) for r in body] == peaks.lower.tolist()
    axis, target, pred, resid = _floats(
        tables["prediction"], ["axis", "target", "prediction", "residual"]
    )
    np.testing.assert_array_equal(axis, peaks.output_axis)
    np.testing.assert_array_equal(target, t)
    np.testing.assert_array_equal(pred, res.prediction)
    np.testing.assert_allclose(resid, res.prediction - t)
    head, body = _table(tables["trace"])
    assert head == ["time", "incumbent", "bound", "gap", "source"]
    assert [r[4] for r in body] == [p.source for p in res.trace]
    assert [float(r[0]) for r in body] == [p.seconds for p in res.trace]


def test_csv_without_a_design(no_design):
    res, t = no_design
    tables = result_csv(res, t, input_names=["a", "b"])
    head, body = _table(tables["design"])
    assert head == ["input", "value"] and [r for r in body] == [["a", ""], ["b", ""]]
    _, body = _table(tables["prediction"])
    assert len(body) == len(t) and all(r[2] == "" and r[3] == "" for r in body)
    assert _table(tables["trace"]) == (["time", "incumbent", "bound", "gap", "source"], [])


def test_csv_of_several_targets(several):
    res, T = several
    tables = result_csv(res, T)
    head, body = _table(tables["design"])
    assert head == ["row", "input", "value"] and len(body) == res.x.size
    got = np.array([float(r[2]) for r in body]).reshape(res.x.shape)
    np.testing.assert_array_equal(got, res.x)
    row, pred = _floats(tables["prediction"], ["row", "prediction"])
    np.testing.assert_array_equal(pred.reshape(res.prediction.shape), res.prediction)
    assert row.tolist() == np.repeat([0, 1], T.shape[1]).tolist()
