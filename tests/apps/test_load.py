"""A class at once: six headless-Chromium visitors on ``make serve``'s server (token, short
``IDLE``, a small cull interval, the solve queue) each solve App 1 for their own target.

Each gets a certified result for its own target (no cross-talk), their kernels are culled after
they leave (only the preheated pool stays), and the server answers afterwards.
"""

from __future__ import annotations

import math
import time

import pytest

pytest.importorskip("psutil")

from _served import start_served, stop_served  # noqa: E402 (tests/apps is on sys.path)

NOTEBOOK = "01-inversion.ipynb"
VISITORS = 6
IDLE_S = 40  # longer than a page under load takes to connect its websocket
RENDER_TIMEOUT_MS = 240_000  # six kernels start at once on a loaded 2-core machine
SOLVE_TIMEOUT_MS = 180_000
CULL_TIMEOUT_S = IDLE_S + 120

#: JS: the figure's target and prediction traces ({target, prediction}), or null
TRACES_JS = """() => {
    const root = document.querySelector('.nsm-figure');
    if (!root) return null;
    const gd = root.classList.contains('js-plotly-plot') ? root
             : root.querySelector('.js-plotly-plot');
    if (!gd || !gd.data) return null;
    const t = Object.fromEntries(gd.data.map(tr => [tr.name, Array.from(tr.y || [])]));
    return {target: t['target'] || null, prediction: t['prediction F(x)'] || null};
}"""

KERNEL_JS = """() => { const el = document.getElementById('jupyter-config-data');
                       return el ? JSON.parse(el.textContent).kernelId || null : null; }"""

#: JS: remember whether the status line ever said "queued" (set before Solve is pressed)
WATCH_QUEUE_JS = """() => {
    window.__nsmQueued = 0;
    new MutationObserver(() => {
        const q = document.querySelector('.nsm-status .nsm-queued');
        if (q) window.__nsmQueued = Math.max(window.__nsmQueued, parseInt(q.dataset.ahead));
    }).observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    work = tmp_path_factory.mktemp("load")
    server = start_served(
        work,
        NSM_IDLE=str(IDLE_S),
        NSM_CULL_INTERVAL="2",
        NSM_POOL="1",
        NSM_PREHEAT_DENY=".*/0[2-9]-",  # a pool for App 1 only (matched on the full path)
        NSM_SOLVE_SLOTS="2",
        NSM_MAX_SOLVE="60",
    )
    try:
        yield server
    finally:
        stop_served(server)


def _wait(cond, timeout_s: float, what: str, served=None):
    deadline = time.monotonic() + timeout_s
    while True:
        got = cond()
        if got:
            return got
        if time.monotonic() > deadline:
            log = f"\n{served.log(80)}" if served is not None else ""
            raise AssertionError(f"{what} not within {timeout_s:.0f} s{log}")
        time.sleep(0.5)


def test_six_visitors_solve_at_once_then_leave(browser, served):
    t_start = time.monotonic()
    contexts = [browser.new_context(viewport={"width": 1280, "height": 900}) for _ in range(6)]
    pages = []
    for ctx in contexts:
        ctx.set_default_timeout(60_000)
        pg = ctx.new_page()
        pages.append(pg)
    try:
        # no token, no page
        status, _ = served.get(f"/voila/render/{NOTEBOOK}", token=False)
        assert status in (302, 403)

        # six visitors open App 1 at once (each request starts its kernel at once)
        url = f"{served.url}/voila/render/{NOTEBOOK}?token={served.token}"
        for pg in pages:
            resp = pg.goto(url, wait_until="commit", timeout=RENDER_TIMEOUT_MS)
            assert resp is None or resp.status < 400
        for pg in pages:
            pg.wait_for_selector(".nsm-solve", state="visible", timeout=RENDER_TIMEOUT_MS)
            pg.wait_for_function(
                f"() => {{ const d = ({TRACES_JS})(); return !!d && !!d.target"
                " && d.target.length > 0; }",
                timeout=RENDER_TIMEOUT_MS,
            )
        t_rendered = time.monotonic() - t_start

        # each its own target: seed i + 1
        first = pages[0].evaluate(TRACES_JS)["target"]
        targets = []
        for i, pg in enumerate(pages):
            box = pg.locator(".nsm-seed input").first
            box.fill(str(i + 1))
            box.press("Enter")
            try:
                pg.wait_for_function(
                    f"(t0) => {{ const d = ({TRACES_JS})(); return !!d && !!d.target"
                    " && JSON.stringify(d.target) !== JSON.stringify(t0); }",
                    arg=first,
                    timeout=90_000,
                )
            except Exception as exc:
                status = pg.locator(".nsm-status").first.inner_text()
                raise AssertionError(
                    f"visitor {i}: the target did not follow seed {i + 1} ({box.input_value()!r}):"
                    f" {status}\n{served.log(40)}"
                ) from exc
            targets.append(pg.evaluate(TRACES_JS)["target"])
        assert len({tuple(t) for t in targets}) == VISITORS, "targets must differ"

        # all press Solve
        kernels = [pg.evaluate(KERNEL_JS) for pg in pages]
        assert all(kernels) and len(set(kernels)) == VISITORS
        for pg in pages:
            pg.evaluate(WATCH_QUEUE_JS)
        for pg in pages:
            pg.locator(".nsm-solve").first.click()

        # each certified, for its own target
        queued = []
        for pg, target in zip(pages, targets, strict=True):
            pg.wait_for_selector(
                ".nsm-status .nsm-state[data-state='done']",
                state="attached",
                timeout=SOLVE_TIMEOUT_MS,
            )
            state = pg.locator(".nsm-status .nsm-state").first
            text = pg.locator(".nsm-status").first.inner_text()
            assert state.get_attribute("data-status") == "optimal", text
            pg.bring_to_front()  # a page in the background may hold its plot's redraw back
            pg.wait_for_function(
                f"() => {{ const d = ({TRACES_JS})(); return !!d && !!d.prediction"
                " && d.prediction.length > 0; }",
                timeout=120_000,
            )
            drawn = pg.evaluate(TRACES_JS)
            assert drawn["target"] == target  # nobody else's target
            pred = drawn["prediction"]
            assert len(pred) == len(target) and all(math.isfinite(v) for v in pred)
            # the bar of the time used is drawn beside the status line
            assert pg.locator(".nsm-progress").count() == 1
            queued.append(pg.evaluate("() => window.__nsmQueued || 0"))
        t_solved = time.monotonic() - t_start
        print(
            f"\nrendered {VISITORS} pages in {t_rendered:.1f} s, all solved at {t_solved:.1f} s;"
            f" most ahead in the queue per visitor: {queued}"
        )
    finally:
        for ctx in contexts:
            ctx.close()  # they leave (no unload beacon: only the culler frees their kernels)

    # their kernels are culled; only the preheated pool stays
    def culled():
        return all(served.get(f"/api/kernels/{k}")[0] == 404 for k in kernels)

    _wait(culled, CULL_TIMEOUT_S, "the visitors' kernels culled", served)
    _wait(lambda: len(served.kernel_pids()) <= 1, 60, "only the pool's kernel left", served)
    # the server still answers, at once
    t0 = time.monotonic()
    status, _ = served.get("/voila/tree", timeout=10)
    assert status == 200 and time.monotonic() - t0 < 5
    assert "Culling" in served.log(400)
