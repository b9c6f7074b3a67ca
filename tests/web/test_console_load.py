"""The console page loads from the daemon, talks gRPC-web, and shows the live status."""
import http.client
import urllib.error
import urllib.request

from conftest import TABLET, Console


def test_page_loads_with_no_console_errors_and_shows_serving(console, daemon):
    c = console.open()
    page = c.page
    assert page.text_content("#serving") == "SERVING"
    assert page.text_content("#conn") == "connected"
    assert page.text_content("#instrument") == "generic-tas"
    # The map came over gRPC-web and is drawn: the cells are the daemon's.
    m = page.evaluate("(() => { const m = window.__tasguard.map(); return [m.nx, m.ny, m.xAxis, m.yAxis]; })()")
    assert m[2:] == ["a4", "a2"] and m[0] * m[1] > 10000
    page.wait_for_timeout(300)
    assert c.errors == [], c.errors
    c.shot("console-laptop.png")


def test_map_is_fetched_once_and_compressed(console):
    """The page fetches the map once (again only after a rebuild), gzip-compressed
    (Content-Encoding) to under 60 % of its size."""
    c = console.open()
    c.page.wait_for_timeout(1500)
    sizes = c.page.evaluate(
        "performance.getEntriesByType('resource').filter((r) => r.name.endsWith('/GetMap'))"
        ".map((e) => [e.encodedBodySize, e.decodedBodySize])")
    assert len(sizes) == 1, f"GetMap fetched {len(sizes)} times"
    assert sizes[0][1] > 5_000 and sizes[0][0] < 0.6 * sizes[0][1], sizes


def test_tablet_width_has_one_column(browser, daemon):
    c = Console(browser, daemon, viewport=TABLET).open()
    try:
        boxes = [c.page.locator(s).bounding_box() for s in ("#map-card", "#floor-card")]
        # Stacked, each the full width of the page.
        assert boxes[1]["y"] >= boxes[0]["y"] + boxes[0]["height"] - 1
        assert boxes[0]["width"] > 700 and abs(boxes[0]["width"] - boxes[1]["width"]) < 2
        assert c.errors == [], c.errors
        c.shot("console-tablet.png")
    finally:
        c.close()


def test_page_is_same_origin_only(daemon):
    """No CORS grant, and a request from another origin is refused before any service."""
    req = urllib.request.Request(
        daemon.url + "tasguard.v1.GuardService/GetStatus",
        data=b"\x00\x00\x00\x00\x00",
        method="POST",
        headers={"Content-Type": "application/grpc-web+proto", "Origin": "http://evil.example"},
    )
    try:
        urllib.request.urlopen(req, timeout=5)
        raise AssertionError("a cross-origin call was answered")
    except urllib.error.HTTPError as e:
        assert e.code == 403
        assert e.headers.get("Access-Control-Allow-Origin") is None
    pre = urllib.request.Request(
        daemon.url + "tasguard.v1.GuardService/UpdateObstacles",
        method="OPTIONS",
        headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST",
                 "Access-Control-Request-Headers": "authorization,content-type,x-grpc-web"},
    )
    try:
        r = urllib.request.urlopen(pre, timeout=5)
        assert r.headers.get("Access-Control-Allow-Origin") is None
    except urllib.error.HTTPError as e:
        assert e.headers.get("Access-Control-Allow-Origin") is None
    # The page itself: security headers and compression.
    page = urllib.request.urlopen(urllib.request.Request(daemon.url, headers={"Accept-Encoding": "gzip"}), timeout=5)
    assert page.headers["Content-Encoding"] == "gzip"
    assert "frame-ancestors 'none'" in page.headers["Content-Security-Policy"]
    assert page.headers.get("Access-Control-Allow-Origin") is None


def test_browser_blocks_a_cross_origin_page(console, daemon):
    """A page on another origin (localhost vs 127.0.0.1) cannot call the daemon."""
    c = console.open()
    other = daemon.url.replace("127.0.0.1", "localhost") + "tasguard.v1.GuardService/GetStatus"
    outcome = c.page.evaluate(
        """async (url) => { try {
             await fetch(url, { method: 'POST', headers: { 'content-type': 'application/grpc-web+proto', 'x-grpc-web': '1' },
                               body: new Uint8Array([0, 0, 0, 0, 0]) });
             return 'answered'; } catch (e) { return 'blocked: ' + e.message; } }""",
        other,
    )
    assert outcome.startswith("blocked"), outcome


def test_with_tls_the_page_is_served_over_tls(browser, tmp_path):
    """The same port speaks TLS to the browser (HTTP/2 by ALPN) for the page and gRPC-web."""
    import shutil
    import subprocess

    import pytest

    from conftest import Daemon

    if not shutil.which("openssl"):
        pytest.skip("openssl not installed")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
                    "-keyout", str(key), "-out", str(cert)], check=True, capture_output=True)
    d = Daemon(extra=["--tls-cert", str(cert), "--tls-key", str(key)])
    try:
        assert d.url.startswith("https://")
        c = Console(browser, d, ignore_https_errors=True).open()
        assert c.page.url.startswith("https://")
        assert c.page.text_content("#serving") == "SERVING"
        # Plain HTTP on that port gets no page.
        try:
            urllib.request.urlopen(d.url.replace("https://", "http://"), timeout=5)
            raise AssertionError("the TLS port answered plain HTTP")
        except (urllib.error.URLError, http.client.HTTPException, OSError) as e:
            assert not isinstance(e, urllib.error.HTTPError), e
        c.close()
    finally:
        d.stop()
