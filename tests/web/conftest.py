"""Browser tests of the operator console: the real release daemon (TASGUARD_BIN), the real
Debian Chromium (CHROMIUM, default `chromium` on PATH) driven by Playwright. Nothing is faked.

Screenshots go to TASGUARD_SCREENSHOT_DIR when it is set (the README's pictures come from
`TASGUARD_SCREENSHOT_DIR=config/figures`), else to a temporary directory.
"""
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import grpc
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "clients", "python", "src"))
from tasguard.v1 import guard_pb2 as pb  # noqa: E402
from tasguard.v1 import guard_pb2_grpc as pb_grpc  # noqa: E402

BIN = os.environ.get("TASGUARD_BIN", os.path.join(ROOT, "target", "release", "tasguard"))
TOKEN = "console-test-token"
LAPTOP = {"width": 1440, "height": 900}
TABLET = {"width": 820, "height": 1180}


def missing(why):
    """Skip, or fail where CI requires the browser tests (TASGUARD_REQUIRE_BROWSER=1)."""
    if os.environ.get("TASGUARD_REQUIRE_BROWSER") == "1":
        pytest.fail(why)
    pytest.skip(why)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    """`tasguard serve` on 127.0.0.1:<free port> with its own data directory."""

    def __init__(self, token=TOKEN, extra=(), port=None, data_dir=None):
        if not os.path.exists(BIN):
            missing(f"daemon binary not built: {BIN} (cargo build --release)")
        self.token = token
        self.extra = list(extra)
        self.port = port or free_port()
        self.target = f"127.0.0.1:{self.port}"
        self.data_dir = data_dir or tempfile.mkdtemp(prefix="tasguard-web-")
        self.proc = None
        self.start()

    @property
    def url(self):
        scheme = "https" if "--tls-cert" in self.extra else "http"
        return f"{scheme}://{self.target}/"

    def start(self):
        env = dict(os.environ)
        env.pop("TASGUARD_TOKEN", None)
        if self.token:
            env["TASGUARD_TOKEN"] = self.token
        self.log = open(os.path.join(self.data_dir, "daemon.log"), "ab")
        self.proc = subprocess.Popen(
            [BIN, "serve", "--listen", self.target, "--data-dir", self.data_dir, *self.extra],
            stdout=self.log, stderr=subprocess.STDOUT, env=env,
        )
        self.wait_serving()

    def channel(self):
        if "--tls-cert" in self.extra:
            with open(self.extra[self.extra.index("--tls-cert") + 1], "rb") as f:
                return grpc.secure_channel(self.target, grpc.ssl_channel_credentials(root_certificates=f.read()))
        return grpc.insecure_channel(self.target)

    def wait_serving(self, timeout_s=90):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"daemon exited with {self.proc.returncode}; log in {self.data_dir}")
            try:
                with self.channel() as ch:
                    st = pb_grpc.GuardServiceStub(ch).GetStatus(pb.GetStatusRequest(), timeout=2)
                    if st.serving:
                        return st
            except grpc.RpcError:
                pass
            time.sleep(0.2)
        raise RuntimeError("daemon did not become SERVING")

    def stub(self):
        ch = self.channel()
        return ch, pb_grpc.GuardServiceStub(ch)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()


@pytest.fixture(scope="module")
def daemon():
    d = Daemon()
    yield d
    d.stop()


@pytest.fixture(scope="module")
def stub(daemon):
    ch, s = daemon.stub()
    yield s
    ch.close()


@pytest.fixture(scope="session")
def browser():
    try:
        from playwright import sync_api
    except ImportError:
        missing("Playwright not installed (pip install playwright==1.66.0)")
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        missing("Chromium not installed (apt-get install -y chromium chromium-driver)")
    pw = sync_api.sync_playwright().start()
    b = pw.chromium.launch(executable_path=exe, args=["--no-sandbox"])
    yield b
    b.close()
    pw.stop()


class Console:
    """A page of the console with its console errors recorded."""

    def __init__(self, browser, daemon, viewport=LAPTOP, **ctx):
        self.ctx = browser.new_context(viewport=viewport, device_scale_factor=1, **ctx)
        self.page = self.ctx.new_page()
        self.errors = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.daemon = daemon

    def open(self):
        self.page.goto(self.daemon.url)
        self.page.wait_for_function("() => window.__tasguard && window.__tasguard.map() !== undefined", timeout=30000)
        self.page.wait_for_selector("#serving:has-text('SERVING')")
        return self

    def unlock(self, token=TOKEN):
        self.page.fill("#token-input", token)
        self.page.click("#token-unlock")
        self.page.wait_for_selector("#token-state:has-text('edits unlocked')")

    def tab(self, name):
        self.page.click(f"#tabs button[data-tab='{name}']")

    def click_map(self, x_deg, y_deg):
        px, py = self.page.evaluate(f"window.__tasguard.mapPixel({x_deg}, {y_deg})")
        self.page.locator("#map").click(position={"x": px, "y": py})

    def pixel(self, canvas, px, py):
        """RGBA of a canvas pixel at CSS position (px, py)."""
        return self.page.evaluate(
            """([id, x, y]) => { const c = document.getElementById(id); const d = window.devicePixelRatio || 1;
                 return Array.from(c.getContext('2d').getImageData(Math.round(x * d), Math.round(y * d), 1, 1).data); }""",
            [canvas, px, py],
        )

    def shot(self, name, full_page=True):
        out = os.environ.get("TASGUARD_SCREENSHOT_DIR") or os.path.join(tempfile.gettempdir(), "tasguard-web-shots")
        os.makedirs(out, exist_ok=True)
        if full_page:
            # Grow the viewport to the page (a full-page capture would repeat the sticky bar).
            size = self.page.viewport_size
            height = self.page.evaluate("document.documentElement.scrollHeight")
            self.page.set_viewport_size({"width": size["width"], "height": max(size["height"], height)})
            self.page.wait_for_timeout(200)
            self.page.screenshot(path=os.path.join(out, name))
            self.page.set_viewport_size(size)
        else:
            self.page.screenshot(path=os.path.join(out, name))

    def close(self):
        self.ctx.close()


@pytest.fixture
def console(browser, daemon):
    c = Console(browser, daemon)
    yield c
    c.close()
