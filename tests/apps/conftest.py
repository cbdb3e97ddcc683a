"""Pytest fixtures for driving the voila apps in a real headless Chromium.

Fixtures
--------
voila_apps_dir  (session)  directory served by voila; default ``<repo>/apps``.
                           Override with env ``NSM_VOILA_APPS_DIR`` or by
                           redefining the fixture in a nested conftest.
voila_server    (session)  starts ``python -m voila <apps dir>`` on a free
                           port; yields the base URL ``http://127.0.0.1:<port>``.
                           Notebook ``apps/X.ipynb`` is at
                           ``<base>/voila/render/X.ipynb``.
browser         (session)  playwright (sync API) Chromium using the system
                           ``/usr/bin/chromium``; skips if unavailable.
page            (function) fresh browser context + page (1280x900). Chromium
                           resolves no host but 127.0.0.1/localhost, so runs
                           are offline-deterministic. Teardown shuts the
                           page's voila kernel down.
page_errors     (function) list of JS page errors / console errors seen by
                           ``page`` (requests to blocked external hosts excluded).
open_app        (function) ``open_app("01-inversion.ipynb", ready=".sel")``
                           loads a notebook, waits until voila has executed it
                           and its widgets are rendered, fails with the Python
                           traceback if a cell raised, and returns the page.
app_page        (function) :class:`AppPage` on ``page``: the app figure's traces as the
                           browser draws them, its status line's state, waits on both,
                           and a full-page screenshot.

Environment knobs: ``NSM_CHROMIUM`` (browser binary, default /usr/bin/chromium),
``NSM_VOILA_TIMEOUT`` (seconds to wait for a notebook to execute + render,
default 120), ``NSM_HEADED=1`` (no --headless, for debugging with a display).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from _served import free_port, tail  # tests/apps is on sys.path (pytest's rootdir import mode)

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_APPS_DIR = REPO_ROOT / "apps"

CHROMIUM = os.environ.get("NSM_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    # Offline: every host except the local voila server fails DNS at once
    # (voila's template links Font Awesome from cdn.jsdelivr.net). Done in the
    # resolver, not with page.route(): routing drops voila's unload beacon.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
]
SERVER_START_TIMEOUT_S = 60.0
APP_TIMEOUT_S = float(os.environ.get("NSM_VOILA_TIMEOUT", "120"))
ACTION_TIMEOUT_MS = 30_000

# Any stderr output area containing this marks a cell that raised.
_TRACEBACK_MARK = "Traceback (most recent call last)"
_BLOCKED_HOST_ERRORS = ("ERR_NAME_NOT_RESOLVED", "ERR_FAILED")


def _skip_or_fail(reason: str) -> None:
    """Skip where a browser is optional; fail in CI, which sets ``NSMLIB_REQUIRE_BROWSER=1``."""
    if os.environ.get("NSMLIB_REQUIRE_BROWSER") == "1":
        pytest.fail(f"browser tests are required here but cannot run: {reason}")
    pytest.skip(reason)


def pytest_collection_modifyitems(items):
    """Tag every test that needs the browser with the ``browser`` marker
    (declared in pyproject.toml) so ``-m "not browser"`` deselects them."""
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)


# --------------------------------------------------------------------------
# voila server
# --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def voila_apps_dir() -> Path:
    apps = Path(os.environ.get("NSM_VOILA_APPS_DIR", DEFAULT_APPS_DIR)).resolve()
    if not apps.is_dir():
        pytest.fail(f"voila apps directory not found: {apps}")
    return apps


@pytest.fixture(scope="session")
def voila_server(voila_apps_dir: Path, tmp_path_factory):
    """Serve ``voila_apps_dir`` with voila; yield ``http://127.0.0.1:<port>``."""
    try:
        import voila  # noqa: F401
    except ImportError:
        _skip_or_fail("voila is not installed in this interpreter")

    port = free_port()
    workdir = tmp_path_factory.mktemp("voila")
    log_path = workdir / "voila.log"
    cmd = [
        sys.executable,
        "-m",
        "voila",
        "--no-browser",
        f"--port={port}",
        "--Voila.ip=127.0.0.1",
        "--Voila.port_retries=0",  # fail loudly instead of moving port
        # the project's configuration, as `make app` loads it (the kernel websocket guard)
        f"--Voila.config_file_paths={REPO_ROOT / 'serve'}",
        "--show_tracebacks=True",  # tracebacks rendered into the page
        "--VoilaConfiguration.file_allowlist=.*",  # /voila/files/<any> (not .py/.ipynb)
        # Voila's POST /voila/api/shutdown/<kernel> (page unload beacon, and
        # the page fixture's teardown) carries no valid _xsrf (voila sets no
        # _xsrf cookie) and gets a 403, so kernels would pile up until the
        # session ends. Local test server only: skip the xsrf check.
        "--Voila.tornado_settings={'disable_check_xsrf': True}",
        "--VoilaExecutor.startup_timeout=120",
        "--VoilaExecutor.timeout=300",  # per-cell execution bound
        str(voila_apps_dir),
    ]
    env = dict(os.environ)
    # kernels run with cwd = notebook dir; make the repo importable there.
    extra_path = [str(REPO_ROOT / "src"), str(REPO_ROOT)]
    env["PYTHONPATH"] = os.pathsep.join(
        [p for p in extra_path if Path(p).is_dir()]
        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    env.setdefault("MPLBACKEND", "Agg")
    env.setdefault("JUPYTER_PLATFORM_DIRS", "1")
    env.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    env["JUPYTER_RUNTIME_DIR"] = str(workdir / "runtime")
    env["PYTHONUNBUFFERED"] = "1"

    log = open(log_path, "wb")
    proc = subprocess.Popen(
        cmd,
        cwd=str(voila_apps_dir),
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # own process group -> killpg at teardown
    )
    base_url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                pytest.fail(f"voila exited with {proc.returncode}:\n{tail(log_path)}")
            try:
                with urllib.request.urlopen(base_url + "/voila/tree", timeout=2) as r:
                    if r.status == 200:
                        break
            except (TimeoutError, urllib.error.URLError, ConnectionError):
                pass
            if time.monotonic() > deadline:
                pytest.fail(
                    f"voila did not answer within {SERVER_START_TIMEOUT_S}s:\n{tail(log_path)}"
                )
            time.sleep(0.1)
        yield base_url
    finally:
        _stop_process_group(proc)
        log.close()
        if os.environ.get("NSM_VOILA_SHOW_LOG"):
            print(f"\n----- voila log ({log_path}) -----\n{tail(log_path, 200)}")


def _stop_process_group(proc: subprocess.Popen) -> None:
    """SIGTERM the group (voila shuts its kernels down), SIGKILL if it hangs."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5)


# --------------------------------------------------------------------------
# browser
# --------------------------------------------------------------------------


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        _skip_or_fail(f"Chromium not found at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _skip_or_fail("playwright (python) is not importable")
    args = list(CHROMIUM_ARGS)
    if os.environ.get("NSM_HEADED"):
        args.remove("--headless")
    pw = sync_playwright().start()
    try:
        try:
            b = pw.chromium.launch(
                executable_path=CHROMIUM,
                args=args,
                headless=not os.environ.get("NSM_HEADED"),
                timeout=60_000,
            )
        except Exception as exc:  # e.g. missing shared libs
            _skip_or_fail(f"could not launch {CHROMIUM}: {exc}")
        yield b
        b.close()
    finally:
        pw.stop()


@pytest.fixture
def page_errors() -> list:
    return []


@pytest.fixture
def page(browser, page_errors):
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    context.set_default_timeout(ACTION_TIMEOUT_MS)
    pg = context.new_page()
    pg.on("pageerror", lambda exc: page_errors.append(f"pageerror: {exc}"))

    def _console(msg):
        if msg.type == "error" and not any(e in msg.text for e in _BLOCKED_HOST_ERRORS):
            page_errors.append(f"console: {msg.text}")

    pg.on("console", _console)
    yield pg
    # Voila stops a page's kernel from a beforeunload sendBeacon(), which
    # context.close() never fires; without this every test's kernel would
    # live until the server exits. Shut the current page's kernel down
    # explicitly (navigations inside a test fire the beacon themselves).
    _shutdown_page_kernel(pg)
    context.close()


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def _shutdown_page_kernel(page) -> None:
    try:
        kernel_id = page.evaluate(
            """() => { const el = document.getElementById('jupyter-config-data');
                       return el ? JSON.parse(el.textContent).kernelId || null : null; }"""
        )
        if kernel_id and page.url.startswith("http"):
            base = page.url.split("/voila/")[0]
            page.request.post(f"{base}/voila/api/shutdown/{kernel_id}", timeout=10_000)
    except Exception:  # page crashed/closed, server gone: nothing to clean
        pass


def wait_for_voila(page, ready: str | None = None, timeout_s: float = APP_TIMEOUT_S):
    """Wait until voila executed all cells and widgets are live.

    * ``#rendered_cells`` becomes visible once the server has executed the
      whole notebook (``window.voila_finish``), spinner ``#loading`` removed;
    * widget views appear only after the browser's widget manager connected
      to the kernel over the websocket, so waiting for a widget (``ready``
      selector, default any ``.jupyter-widgets``) means callbacks will work.
    Fails with the traceback if a cell raised.
    """
    timeout_ms = timeout_s * 1000
    page.wait_for_selector("#rendered_cells", state="visible", timeout=timeout_ms)
    _raise_on_traceback(page)
    page.wait_for_selector(ready or ".jupyter-widgets", state="visible", timeout=timeout_ms)
    return page


def _raise_on_traceback(page) -> None:
    outputs = page.locator('#rendered_cells [data-mime-type="application/vnd.jupyter.stderr"]')
    for i in range(outputs.count()):
        text = outputs.nth(i).inner_text()
        if _TRACEBACK_MARK in text:
            pytest.fail(f"notebook cell raised:\n{text}")


@pytest.fixture
def open_app(page, voila_server):
    """``open_app(name, ready=None, timeout_s=...) -> page`` for apps/<name>."""

    def _open(name: str, ready: str | None = None, timeout_s: float = APP_TIMEOUT_S):
        url = f"{voila_server}/voila/render/{name.lstrip('/')}"
        resp = page.goto(url, wait_until="commit", timeout=timeout_s * 1000)
        if resp is not None and resp.status >= 400:
            pytest.fail(f"GET {url} -> HTTP {resp.status}")
        return wait_for_voila(page, ready=ready, timeout_s=timeout_s)

    return _open


# --------------------------------------------------------------------------
# the app's figure and status line, read in the page
# --------------------------------------------------------------------------

#: JS: the plotly graph div of the app's FigureWidget (``.nsm-figure``), or null
GRAPH_JS = """() => {
    const root = document.querySelector('.nsm-figure');
    if (!root) return null;
    return root.classList.contains('js-plotly-plot') ? root
         : root.querySelector('.js-plotly-plot');
}"""

#: JS: the traces ({name, x, y, customdata}) of the app's figure, or null
TRACES_JS = f"""() => {{
    const gd = ({GRAPH_JS})();
    if (!gd || !gd.data) return null;
    return gd.data.map(t => ({{
        name: t.name,
        x: Array.from(t.x || []),
        y: Array.from(t.y || []),
        customdata: Array.from(t.customdata || []),
    }}));
}}"""

#: JS: the status line's state ({state, status, updates}), or null
STATE_JS = """() => {
    const s = document.querySelector('.nsm-status .nsm-state');
    return s ? {state: s.dataset.state, status: s.dataset.status || null,
                updates: parseInt(s.dataset.updates || '0')} : null;
}"""


class AppPage:
    """The app on a page: its figure's traces and its status line, waited for in the page."""

    def __init__(self, page) -> None:
        self.page = page

    def traces(self) -> dict:
        """``{name: {name, x, y, customdata}}`` of the figure's traces as the browser draws them."""
        data = self.page.evaluate(TRACES_JS)
        return {} if data is None else {t["name"]: t for t in data}

    def wait_traces(self, predicate_js: str, timeout_ms: int = 60_000) -> dict:
        """Wait until ``predicate_js`` (JS taking ``{name: trace}``) holds for the figure."""
        self.page.wait_for_function(
            f"""() => {{ const d = ({TRACES_JS})();
                        if (!d) return false;
                        const t = Object.fromEntries(d.map(tr => [tr.name, tr]));
                        return ({predicate_js})(t); }}""",
            timeout=timeout_ms,
        )
        return self.traces()

    def on_graph(self, js: str, arg=None):
        """Evaluate ``js``, a JS function of the figure's graph div and ``arg``."""
        return self.page.evaluate(f"(arg) => ({js})(({GRAPH_JS})(), arg)", arg)

    def wait_graph(self, predicate_js: str, arg=None, timeout_ms: int = ACTION_TIMEOUT_MS):
        """Wait until ``predicate_js`` (JS taking the graph div and ``arg``) holds."""
        self.page.wait_for_function(
            f"(arg) => {{ const gd = ({GRAPH_JS})(); return !!gd && ({predicate_js})(gd, arg); }}",
            arg=arg,
            timeout=timeout_ms,
        )

    def state(self) -> dict | None:
        return self.page.evaluate(STATE_JS)

    def wait_state(self, predicate_js: str, timeout_ms: int) -> dict:
        """Wait until ``predicate_js`` (JS taking ``{state, status, updates}``) holds."""
        self.page.wait_for_function(
            f"() => {{ const s = ({STATE_JS})(); return !!s && ({predicate_js})(s); }}",
            timeout=timeout_ms,
        )
        return self.state()

    def wait_buttons_idle(self, run: str, timeout_ms: int = 10_000) -> None:
        """Wait until the run button (CSS selector ``run``) is enabled and Stop disabled."""
        self.page.wait_for_function(
            "(run) => !document.querySelector(run).disabled"
            " && document.querySelector('.nsm-stop').disabled",
            arg=run,
            timeout=timeout_ms,
        )

    def screenshot(self, env: str, height: int) -> None:
        """A full-page screenshot at ``$env`` (default ``/tmp/<app>.png``), ``height`` px tall."""
        default = f"/tmp/{env.removeprefix('NSM_').removesuffix('_SCREENSHOT').lower()}.png"
        self.page.set_viewport_size({"width": 1280, "height": height})
        self.page.wait_for_timeout(500)  # voila scrolls inside the page
        self.page.screenshot(path=os.environ.get(env, default), full_page=True)


@pytest.fixture
def app_page(page) -> AppPage:
    """:class:`AppPage` on ``page``."""
    return AppPage(page)
