"""A class at once: twelve headless-Chromium visitors open App 1 on ``make serve``'s server
(token, short ``IDLE``, a small cull interval, the solve queue) at the same instant, twice
over, and each solves for its own target.

Every page becomes the app (its controls, never the widget's text form), each visitor gets a
certified result for its own target (no cross-talk), every request a page makes goes to the
server, the visitors' kernels are culled after they leave (only the preheated pool stays),
and the server answers afterwards.  A page that logs that the browser failed to
initialise a widget model (``[anywidget] Failed to initialize model``) and is still no app 90 s
later (one page of 72 over three runs stayed without controls) is reloaded once, as its visitor
would, and must then become the app; the round's line says how many were.  Waits are
generous (a loaded 2-core machine starts twelve kernels at once); the assertions are on
outcomes, not on speed.
"""

from __future__ import annotations

import math
import time

import pytest

pytest.importorskip("psutil")

from _served import start_served, stop_served  # noqa: E402 (tests/apps is on sys.path)

NOTEBOOK = "01-inversion.ipynb"
VISITORS = 12
ROUNDS = 2
IDLE_S = 40  # longer than a page under load takes to connect its websocket
RENDER_TIMEOUT_MS = 420_000  # twelve kernels start at once on a loaded 2-core machine
SOLVE_TIMEOUT_MS = 240_000
CULL_TIMEOUT_S = IDLE_S + 150

#: what a page logs when the browser could not initialise a widget's model (plotly's
#: FigureWidget is an anywidget); most such pages still become the app
INIT_FAILED = "[anywidget] Failed to initialize model"
#: seconds a page that logged INIT_FAILED may take to become the app before it is reloaded
STUCK_S = 90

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

#: JS: the page became the app (its Solve button shows), or shows a widget's text form
APP_OR_TEXT_JS = """() => {
    const solve = document.querySelector('.nsm-solve');
    if (solve && solve.offsetParent !== null) return 'app';
    const cells = document.getElementById('rendered_cells');
    if (cells && cells.style.display !== 'none' && /AppBox\\(children=/.test(cells.innerText))
        return 'text form';
    return null;
}"""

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


def _wait_js(pg, js: str, timeout_ms: int, arg=None) -> None:
    pg.wait_for_function(js, arg=arg, timeout=timeout_ms, polling=500)


class Visitor:
    """One visitor: a browser context of its own, one page, what the page requested and
    what its console said."""

    def __init__(self, browser, i: int) -> None:
        self.i = i
        self.context = browser.new_context(viewport={"width": 1280, "height": 900})
        self.context.set_default_timeout(60_000)
        self.page = self.context.new_page()
        self.requests: list[str] = []
        self.console: list[str] = []
        self.reloads = 0  # reloads after the widget model failed to initialise
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("console", lambda m: self.console.append(f"{m.type}: {m.text[:300]}"))
        self.page.on("pageerror", lambda e: self.console.append(f"pageerror: {e}"))

    def diagnosis(self) -> str:
        try:
            text = self.page.evaluate("() => document.body.innerText.slice(0, 400)")
        except Exception as exc:  # the page crashed
            text = f"<{exc}>"
        console = "\n    ".join(self.console[-25:])
        return f"visitor {self.i}: {text!r}\n    {console}"


def _shown(v: Visitor) -> str | None:
    try:
        return v.page.evaluate(APP_OR_TEXT_JS)
    except Exception:  # the page is navigating: nothing shown yet
        return None


def _became_app(v: Visitor, url: str, r: int) -> str:
    """What the page shows once it is an app (or the widget's text form).  A page that logged
    ``INIT_FAILED`` and is still no app ``STUCK_S`` later is reloaded once, as its visitor
    would; a second failure, or no app within the timeout, fails the test."""
    for attempt in range(2):
        seen = len(v.console)
        deadline = time.monotonic() + RENDER_TIMEOUT_MS / 1000
        shown = failed_at = None
        while shown is None and time.monotonic() < deadline:
            shown = _shown(v)
            if failed_at is None and any(INIT_FAILED in c for c in v.console[seen:]):
                failed_at = time.monotonic()
            if shown is None and failed_at is not None and time.monotonic() > failed_at + STUCK_S:
                break
            if shown is None:
                v.page.wait_for_timeout(500)
        if shown is not None:
            return shown
        if failed_at is not None and attempt == 0:
            v.reloads += 1
            v.page.goto(url, wait_until="commit")
            continue
        raise AssertionError(f"round {r}: no app\n{v.diagnosis()}")
    raise AssertionError(f"round {r}: no app after a reload\n{v.diagnosis()}")


def _round(browser, served, r: int) -> tuple[list[str], list[str], str]:
    """Twelve visitors open App 1 at the same instant, each sets its own target and solves;
    their kernels, every URL their pages requested, and a line of timings."""
    t_start = time.monotonic()
    visitors = [Visitor(browser, i) for i in range(VISITORS)]
    try:
        url = f"{served.url}/voila/render/{NOTEBOOK}?token={served.token}"
        # all navigations started together: each page sets its location, none waits
        for v in visitors:
            v.page.evaluate("(u) => { setTimeout(() => { window.location.href = u; }, 0); }", url)
        for v in visitors:
            shown = _became_app(v, url, r)
            assert shown == "app", f"round {r}: {shown}\n{v.diagnosis()}\n{served.log(40)}"
        for v in visitors:
            _wait_js(
                v.page,
                f"() => {{ const d = ({TRACES_JS})(); return !!d && !!d.target"
                " && d.target.length > 0; }",
                RENDER_TIMEOUT_MS,
            )
        t_rendered = time.monotonic() - t_start

        # each its own target: seed 100 r + i + 1
        first = visitors[0].page.evaluate(TRACES_JS)["target"]
        targets = []
        for v in visitors:
            box = v.page.locator(".nsm-seed input").first
            box.fill(str(100 * r + v.i + 1))
            box.press("Enter")
            try:
                _wait_js(
                    v.page,
                    f"(t0) => {{ const d = ({TRACES_JS})(); return !!d && !!d.target"
                    " && JSON.stringify(d.target) !== JSON.stringify(t0); }",
                    120_000,
                    arg=first,
                )
            except Exception as exc:
                status = v.page.locator(".nsm-status").first.inner_text()
                raise AssertionError(
                    f"round {r}: the target did not follow the seed: {status}\n{v.diagnosis()}"
                ) from exc
            targets.append(v.page.evaluate(TRACES_JS)["target"])
        assert len({tuple(t) for t in targets}) == VISITORS, "targets must differ"

        # all press Solve
        kernels = [v.page.evaluate(KERNEL_JS) for v in visitors]
        assert all(kernels) and len(set(kernels)) == VISITORS
        for v in visitors:
            v.page.evaluate(WATCH_QUEUE_JS)
        for v in visitors:
            v.page.locator(".nsm-solve").first.click()

        # each certified, for its own target
        queued = []
        for v, target in zip(visitors, targets, strict=True):
            pg = v.page
            try:
                pg.wait_for_selector(
                    ".nsm-status .nsm-state[data-state='done']",
                    state="attached",
                    timeout=SOLVE_TIMEOUT_MS,
                )
            except Exception as exc:
                raise AssertionError(f"round {r}: no result\n{v.diagnosis()}") from exc
            state = pg.locator(".nsm-status .nsm-state").first
            text = pg.locator(".nsm-status").first.inner_text()
            assert state.get_attribute("data-status") == "optimal", text
            pg.bring_to_front()  # a page in the background may hold its plot's redraw back
            _wait_js(
                pg,
                f"() => {{ const d = ({TRACES_JS})(); return !!d && !!d.prediction"
                " && d.prediction.length > 0; }",
                120_000,
            )
            drawn = pg.evaluate(TRACES_JS)
            assert drawn["target"] == target  # nobody else's target
            pred = drawn["prediction"]
            assert len(pred) == len(target) and all(math.isfinite(v) for v in pred)
            assert pg.locator(".nsm-progress").count() == 1  # the bar of the time used
            queued.append(pg.evaluate("() => window.__nsmQueued || 0"))
        t_solved = time.monotonic() - t_start
        requests = [u for v in visitors for u in v.requests]
    finally:
        for v in visitors:
            v.context.close()  # they leave (no unload beacon: only the culler frees kernels)
    timing = (
        f"round {r}: {VISITORS} pages rendered in {t_rendered:.1f} s, all solved at"
        f" {t_solved:.1f} s; most ahead in the queue per visitor: {queued}; reloaded (stuck"
        f" after a widget model failed to initialise): {sum(v.reloads for v in visitors)}"
    )
    return kernels, requests, timing


def test_a_class_arrives_at_once_twice_then_leaves(browser, served):
    # no token, no page
    status, _ = served.get(f"/voila/render/{NOTEBOOK}", token=False)
    assert status in (302, 403)

    kernels, requests = [], []
    for r in range(ROUNDS):
        got_kernels, got_requests, timing = _round(browser, served, r)
        kernels += got_kernels
        requests += got_requests
        print(f"\n{timing}")
    assert len(set(kernels)) == VISITORS * ROUNDS

    # the pages fetched nothing from outside the server (Font Awesome, MathJax...)
    assert requests
    outside = {u for u in requests if not u.startswith(("http://127.0.0.1:", "data:", "blob:"))}
    assert not outside, sorted(outside)[:20]

    # their kernels are culled; only the preheated pool stays
    def culled():
        return all(served.get(f"/api/kernels/{k}")[0] == 404 for k in kernels)

    _wait(culled, CULL_TIMEOUT_S, "the visitors' kernels culled", served)
    _wait(lambda: len(served.kernel_pids()) <= 1, 90, "only the pool's kernel left", served)
    # the server still answers, at once
    t0 = time.monotonic()
    status, _ = served.get("/voila/tree", timeout=10)
    assert status == 200 and time.monotonic() - t0 < 5
    assert "Culling" in served.log(400)
