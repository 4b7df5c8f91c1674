"""Fixtures of the browser tests: the real service (``trackvib serve`` as a uvicorn
subprocess on a free loopback port with a temporary data directory) and Debian's chromium
driven by Playwright (never a downloaded browser): its old headless mode
(chromium-headless-shell, ``chromium_executable``) where installed."""
from __future__ import annotations

import functools
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SHOTS = HERE / "screenshots"

pytestmark = pytest.mark.e2e

#: Whether the tests write their screenshots (tests/e2e/screenshots/, docs/dashboard.md).
#: ``TRACKVIB_E2E_SCREENSHOTS=0`` (``make test`` sets it; ``make screenshots`` writes them):
#: a screenshot is for a person to look at, no test reads one, and rasterising them (and the
#: resizes to their widths) cost 53 CPU-s over 25 of the 32 browser tests: 383.6 -> 330.2 CPU-s,
#: test CPU + child CPU from TRACKVIB_TEST_TIMELINE, one file at a time, load 3-6 (issue 17).
#: Without them a screenshot call still waits until its element is visible, as Playwright's
#: screenshot does, so each call keeps that check.
SCREENSHOTS = os.environ.get("TRACKVIB_E2E_SCREENSHOTS", "1") != "0"
#: The window widths of the screenshots. Without screenshots a loop over them runs once at
#: the page's own width (``page``: 1280 px), so whatever it waits for and checks still runs,
#: without the two resizes that re-lay out every plot on the page.
VIEWPORT = {"width": 1280, "height": 900}
SHOT_WIDTHS = (1440, 1024) if SCREENSHOTS else (VIEWPORT["width"],)

#: Where the dashboard looks for plotly.js (frontend/js/plotly-loader.js), in order.
PLOTLY_PATHS = ["/vendor/plotly.min.js", "/static/vendor/plotly.min.js", "/static/plotly.min.js"]


def plotly_file() -> Path:
    import plotly
    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    """``python -m backend.service_cli serve`` on 127.0.0.1 with its own data directory."""

    def __init__(self, data_dir: Path):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.data_dir = data_dir
        self.log = data_dir / "service.log"
        env = dict(os.environ)
        env.update(TRACKVIB_DATA_DIR=str(data_dir), TRACKVIB_PORT=str(self.port), TRACKVIB_HOST="127.0.0.1",
                   TRACKVIB_WORKERS="2", PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]))
        self.proc = subprocess.Popen([sys.executable, "-m", "backend.service_cli", "serve", "--log-level", "warning"],
                                     cwd=ROOT, env=env, stdout=open(self.log, "ab"), stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def wait(self, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"service exited with {self.proc.returncode}:\n{self.log.read_text()[-3000:]}")
            try:
                r = httpx.get(self.url + "/api/v1/health", timeout=2)
                if r.status_code == 200 and r.json().get("status") == "ok" and r.json().get("workers", 0) > 0:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.3)
        raise RuntimeError(f"service not healthy after {timeout} s:\n{self.log.read_text()[-3000:]}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                pass
        try:  # the LocalCluster's worker processes live in the same process group
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(5)

    def api(self, method: str, path: str, **kw) -> httpx.Response:
        return httpx.request(method, self.url + "/api/v1" + path, timeout=30, **kw)

    def served_plotly(self) -> str | None:
        """The first path under which the service itself serves plotly.js, or None."""
        for p in PLOTLY_PATHS:
            r = httpx.get(self.url + p, timeout=10)
            if r.status_code == 200 and b"plotly" in r.content[:2000].lower():
                return p
        return None

    @functools.cached_property
    def plotly_path(self) -> str | None:
        """``served_plotly()`` asked once, for the ``page`` fixture: the service's static files
        do not change while it runs, and each asking fetched the 4.6 MB file (0.07 CPU-s
        before every browser test)."""
        return self.served_plotly()


@pytest.fixture(scope="session")
def service(tmp_path_factory):
    s = Service(tmp_path_factory.mktemp("trackvib-e2e"))
    try:
        s.wait()
        yield s
    finally:
        s.stop()


def chromium_executable() -> str | None:
    """The browser the tests drive: ``TRACKVIB_E2E_CHROMIUM`` (a command or path) if set, else
    Debian's chromium-headless-shell where installed (``make install-test`` installs it), else
    Debian's chromium.

    The headless shell is the same engine and version (both 156.0.8078.149 from Debian's
    chromium source; WebGL on the same SwiftShader) in the old headless mode, the one Playwright
    runs when it drives its own Chromium headless; the full chromium runs its new headless mode,
    the whole browser without a window. The browser is the largest CPU cost of the suite
    (~245 CPU-s over the browser tests). Measured with TRACKVIB_TEST_TIMELINE, test + child CPU
    (the service's jobs included), nice 10, load 13-22, over the 25 browser tests that were not
    the last of a worker (whose children are lost at teardown): e2e-a 260.7 CPU-s with chromium,
    223.7 with the shell (18 tests; test_forms_ui's four 27.7 -> 15.9, test_jobs_ui 10.0 -> 4.0);
    e2e-b 162.0 -> 138.5 (7 tests); together 422.7 -> 362.2 (-14 %). The gain is in the pages'
    life (contexts, navigation, forms): a page drawing eight 40 000-point figures in four fresh
    contexts costs about the same in both (47.7 / 47.2 CPU-s with chromium, 47.1 / 44.9 with
    the shell)."""
    name = os.environ.get("TRACKVIB_E2E_CHROMIUM")
    if name:
        return shutil.which(name)
    return shutil.which("chromium-headless-shell") or shutil.which("chromium")


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright
    exe = chromium_executable()
    assert exe, "Debian's chromium is not installed (apt-get install chromium); the tests never download a browser"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-gpu", "--disable-background-networking"])
        yield b
        b.close()


def _no_screenshot(monkeypatch) -> None:
    """Page/Locator/ElementHandle ``screenshot`` write nothing (``SCREENSHOTS`` off): the
    locator's still waits until its element is visible (what Playwright's waits for first)."""
    from playwright.sync_api import ElementHandle, Locator, Page

    def page_shot(self, **kw) -> bytes:
        return b""

    def locator_shot(self, **kw) -> bytes:
        self.wait_for(state="visible", timeout=kw.get("timeout"))
        return b""

    def handle_shot(self, **kw) -> bytes:
        self.wait_for_element_state("visible", timeout=kw.get("timeout"))
        return b""
    monkeypatch.setattr(Page, "screenshot", page_shot)
    monkeypatch.setattr(Locator, "screenshot", locator_shot)
    monkeypatch.setattr(ElementHandle, "screenshot", handle_shot)


#: The interval [ms] at which ``page.wait_for_function`` evaluates its predicate when a test names
#: none (Playwright's default is ``"raf"``: every animation frame, which keeps the renderer
#: producing frames at 60 Hz for as long as the test waits). Measured on a passage's result page
#: and on the Run form (/tmp benchmark: one chromium, a predicate that stays false for 8 s, two
#: rounds, load 7): 0.36-0.55 CPU-s of chromium per 8 s with "raf", 0.02-0.06 polling every
#: 100 ms, 0.03-0.18 idle (issue 17). Every predicate of the browser tests waits for a state
#: that then holds (a job's state or percentage, a drawn plot, a message), none for one that
#: lasts less than a frame or two, so 100 ms (the loop of ``wait_succeeded``) checks the same.
POLL_MS = 100


def _poll_by_default(monkeypatch) -> None:
    from playwright.sync_api import Page
    real = Page.wait_for_function

    def wait_for_function(self, expression, *, arg=None, timeout=None, polling=None):
        return real(self, expression, arg=arg, timeout=timeout, polling=POLL_MS if polling is None else polling)
    monkeypatch.setattr(Page, "wait_for_function", wait_for_function)


@pytest.fixture
def page(browser, service, monkeypatch):
    """A fresh page on the service. plotly.js comes from the service; while the service does
    not serve it yet, the file of the installed plotly package is handed to the page at the
    first path the dashboard asks for (test_service_serves_plotly reports that gap)."""
    SHOTS.mkdir(exist_ok=True)
    if not SCREENSHOTS:
        _no_screenshot(monkeypatch)
    _poll_by_default(monkeypatch)
    ctx = browser.new_context(viewport=dict(VIEWPORT), accept_downloads=True)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    if service.plotly_path is None:
        body = plotly_file().read_bytes()
        pg.route("**/vendor/plotly.min.js", lambda route: route.fulfill(status=200, body=body, content_type="application/javascript"))
    pg.set_default_timeout(30_000)
    pg.js_errors = errors
    yield pg
    ctx.close()
    assert not errors, f"JavaScript errors on the page: {errors}"


def settle(page, ms: float) -> None:
    """Give the page ``ms`` to settle (Plotly's relayout after a resize, a job's progress to
    show) before a screenshot that follows; without screenshots it waits for nothing: what it
    settles is only photographed, no check reads it. The waits at the end of a test stay plain
    waits (they also give a late JavaScript error the time to reach the ``page`` fixture's check)."""
    if SCREENSHOTS:
        page.wait_for_timeout(ms)


def shot(page, name: str, full_page: bool = True) -> Path:
    path = SHOTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path
