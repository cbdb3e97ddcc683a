"""App 5's logic (:class:`nsmlib.apps.robust.RobustDesignsApp`), no browser.

Searches run on ``photonics-4shell`` (4 shell thicknesses in [0, 70] nm -> 201 cross-sections)
at eps = 0.7 nm: the neural adjoint finds several distinct candidates within a few seconds and
the branch-and-bound certifies each worst case in well under a second; the MILP
(``method="milp"``) takes seconds per worst case, which leaves time to press Stop.
"""

from __future__ import annotations

import re
import time
from types import SimpleNamespace

import numpy as np
import pytest

from nsmlib import surrogates
from nsmlib.apps import robust as app_module
from nsmlib.apps.robust import MAX_COUNT, MAX_TIME_LIMIT, RobustDesignsApp, default_eps
from nsmlib.plots import robustness as rb

NET = "photonics-4shell"


@pytest.fixture(scope="module")
def app() -> RobustDesignsApp:
    return RobustDesignsApp(NET, count=4, time_limit=3, search_s=4)


@pytest.fixture(scope="module")
def searched(app) -> app_module.RobustSearch:
    res = app.run(blocking=True)
    assert res is not None, app.status.value
    return res


def _traces(app) -> dict:
    return {tr.name: tr for tr in app.figure.data}


def test_defaults_and_server_limits(app):
    names = surrogates.names()
    default = next(n for n in app_module.DEFAULT_SURROGATES if n in names)
    assert RobustDesignsApp.__init__.__defaults__[0] is None  # surrogate=None picks `default`
    assert default in ("metasurface-8cyl", NET)
    s = app.surrogate
    assert s.name == NET and app.picker.preset == "simulated"
    assert app.eps == pytest.approx(0.01 * 70.0) == pytest.approx(default_eps(s))
    assert "1 % of [0, 70]" in app.eps_hint.value
    assert "gray-0.45" not in app.picker.presets()  # no gray for a cross-section surrogate
    opts = app.search_options()
    assert opts["threads"] == 1 and opts["count"] == 4 and opts["time_limit"] == 3
    app.time_limit = 500
    app.count = 1000
    try:
        opts = app.search_options()
        assert opts["time_limit"] == MAX_TIME_LIMIT and opts["count"] == MAX_COUNT
    finally:
        app.time_limit, app.count = 3, 4
    with pytest.raises(ValueError, match="eps"):
        app.eps = 0.0
    assert [tr.name for tr in app.figure.data] == list(rb.BUBBLE_TRACES)
    assert "data-state='idle'" in app.status.value


def test_search_certifies_sorted_candidates(app, searched):
    res, s = searched, app.surrogate
    net, t, eps = s.network, app.target, searched.eps
    rows = res.rows
    assert 2 <= len(rows) <= 4 and res.count == 4
    nominal = [r["objective"] for r in rows]
    assert nominal == sorted(nominal) and [r["index"] for r in rows] == list(range(len(rows)))
    designs = res.designs
    for a in range(len(rows)):  # distinct candidates
        for b in range(a):
            assert np.abs(designs[a] - designs[b]).max() > 0.01 * 70
    for row in rows:
        x, r = row["design"], row["result"]
        assert row["status"] in ("optimal", "time_limit"), row["status"]
        assert np.all(x >= s.lower) and np.all(x <= s.upper)
        assert row["objective"] == pytest.approx(np.abs(net.forward(x) - t).sum(), abs=1e-9)
        assert row["bound"] >= row["worst"] - 1e-9 >= row["objective"] - 2e-9
        xw = r.worst_design  # in the eps-box, and re-simulated it attains the worst case
        assert np.all(xw >= np.maximum(s.lower, x - eps) - 1e-9)
        assert np.all(xw <= np.minimum(s.upper, x + eps) + 1e-9)
        assert np.abs(net.forward(xw) - t).sum() == pytest.approx(row["worst"], abs=1e-9)
        assert np.allclose(r.prediction, net.forward(xw))
    assert res.status == ("optimal" if res.certified == len(rows) else "time_limit")
    fig = _traces(app)
    drawn = len(fig[rb.CERTIFIED].x) + len(fig[rb.UNCERTIFIED].x)
    assert drawn == len(rows) and len(fig[rb.WAITING].x) == 0
    assert sorted(fig[rb.CERTIFIED].customdata + fig[rb.UNCERTIFIED].customdata) == list(
        range(len(rows))
    )
    assert f"data-status='{res.status}'" in app.status.value
    assert f"data-candidates='{len(rows)}'" in app.status.value
    assert app.updates >= 2 and not app.running and not app.search_button.disabled
    # the most robust design is selected at the end
    best = min(rows, key=lambda r: r["bound"])
    assert app.selected == best["index"]
    assert f"most robust: design {best['index']}" in app.status.value


def test_selecting_fills_the_table_and_the_spectra(app, searched):
    s, rows = app.surrogate, searched.rows
    i = 0 if app.selected != 0 else 1
    # a click on a bubble (plotly's point indices within the trace) selects its design
    trace = next(tr for tr in app.figure.data if i in (tr.customdata or ()))
    app._on_click(trace, SimpleNamespace(point_inds=[list(trace.customdata).index(i)]), None)
    assert app.selected == i
    d = app.details.value
    assert f"data-selected='{i}'" in d and d.count("<tr>") == s.network.input_size + 1
    r = rows[i]["result"]
    for k in range(s.network.input_size):
        assert f"{r.worst_design[k] - rows[i]['design'][k]:+.3g}" in d
    assert "worst attained" in d and "certified bound" in d
    spec = {tr.name: tr for tr in app.spectra_figure.data}
    axis = app.picker.output_axis
    assert np.allclose(spec[app_module.TARGET].y, app.target)
    assert np.allclose(spec[app_module.DESIGN].y, s.network.forward(rows[i]["design"]))
    assert np.allclose(spec[app_module.WORST].y, r.prediction) and len(
        spec[app_module.WORST].x
    ) == len(axis)
    ring = _traces(app)[rb.SELECTED]
    assert list(ring.customdata) == [i] and list(ring.x) == [i + 1]
    with pytest.raises(ValueError):
        app.select(99)


def test_exports_hold_every_candidate(app, searched):
    import csv
    import io
    import json

    names = app.surrogate.input_names
    doc = json.loads(next(iter(app.export.files("json").values())))
    assert doc["status"] == searched.status and doc["eps"] == searched.eps
    assert len(doc["candidates"]) == len(searched.rows)
    for got, row in zip(doc["candidates"], searched.rows, strict=True):
        assert got["index"] == row["index"] and got["status"] == row["status"]
        assert got["bound"] == pytest.approx(row["bound"]) and list(got["design"]) == names
        assert list(got["design"].values()) == pytest.approx(list(row["design"]))
    table = list(csv.reader(io.StringIO(next(iter(app.export.files("csv").values())))))
    assert table[0][:3] == ["index", "objective", "worst"] and table[0][-len(names) :] == names
    assert [int(r[0]) for r in table[1:]] == [r["index"] for r in searched.rows]
    page = next(iter(app.export.files("html").values()))
    assert page.count("<h2>") >= 3 and "Fig. 7" in page and f"{searched.eps:g}" in page
    assert app.export.make("html") and "robust-report.html" in app.export.links.value


@pytest.mark.slow
def test_stop_keeps_what_was_certified(app, searched):
    app.method, app.count, app.time_limit = "milp", 6, 5
    try:
        app.run(blocking=False)
        assert app.running and not app.stop_button.disabled
        deadline = time.perf_counter() + 60
        while not any("bound" in r for r in app.rows):
            assert time.perf_counter() < deadline, "no worst case within 60 s"
            assert app.running, app.status.value
            time.sleep(0.05)
        app.stop()
        t0 = time.perf_counter()
        res = app.wait(timeout=30)
        assert time.perf_counter() - t0 < 5, "Stop waited for the running worst case"
    finally:
        app.method, app.count, app.time_limit = "auto", 4, 3
    assert res is not None, app.status.value
    done = [r for r in res.rows if "bound" in r]
    rest = [r for r in res.rows if "bound" not in r]
    assert done and all(r["result"].method == "milp" for r in done)
    if rest:  # the usual case: stopped between worst cases
        assert res.status == "interrupted" and all(r["status"] == "stopped" for r in rest)
        assert "data-status='interrupted'" in app.status.value
    fig = _traces(app)
    assert len(fig[rb.CERTIFIED].x) + len(fig[rb.UNCERTIFIED].x) == len(done)
    assert len(fig[rb.WAITING].x) == len(rest)
    m = re.search(r"data-certified='(\d+)'", app.status.value)
    assert m and int(m.group(1)) == sum(r["status"] == "optimal" for r in done)
    assert not app.running and app.stop_button.disabled


def test_a_new_target_clears_the_search(app, searched):
    app.set_target_preset("reachable", seed=2)
    assert app.result is None and app.selected == -1 and app.rows == []
    assert all(len(tr.x) == 0 for tr in app.figure.data if tr.name != rb.SIZE_KEY)
    assert app.details.value == "" and "data-state='idle'" in app.status.value
    assert np.allclose(app.target, app.surrogate.network.forward(app.preset_design))


@pytest.mark.slow
def test_the_default_search_certifies_at_least_half():
    """The notebook's defaults (surrogate None, eps None, 6 candidates, 5 s per worst case):
    measured 6 of 6 certified, 12.5 s for the whole search on photonics-4shell (on the
    convolutional metasurface-8cyl: 0 of 6)."""
    app = RobustDesignsApp(count=6, time_limit=5)
    assert app.surrogate.name == app_module.DEFAULT_SURROGATES[0] == NET
    res = app.run(blocking=True)
    assert res is not None, app.status.value
    assert len(res.rows) >= 3 and 2 * res.certified >= len(res.rows), [
        (r.get("status"), r.get("gap")) for r in res.rows
    ]
    m = re.search(r"data-certified='(\d+)'", app.status.value)
    assert m and int(m.group(1)) == res.certified
