"""Measures the console (not a test; no timed assertions anywhere): first-load bytes as
transferred (gzip), time until the page is usable, and the click-to-plan round trip, in
the real Chromium against the real release daemon on loopback.

    TASGUARD_BIN=target/release/tasguard .venv/bin/python tests/web/measure_console.py

Prints a JSON report. "Usable" = SERVING shown, the map drawn and the floor view showing a
pose, measured from navigation start (performance.now() in the page). The round trip is
from the click handler's PlanPath request to the path drawn on the map.
"""
import json
import os
import statistics
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from conftest import Daemon, LAPTOP, pb  # noqa: E402
from console_plane import FREE, Plane, angles  # noqa: E402


def first_load(browser, d):
    ctx = browser.new_context(viewport=LAPTOP)
    page = ctx.new_page()
    cdp = ctx.new_cdp_session(page)
    cdp.send("Network.enable")
    sizes, urls = {}, {}
    cdp.on("Network.responseReceived", lambda e: urls.__setitem__(e["requestId"], e["response"]["url"]))
    cdp.on("Network.loadingFinished", lambda e: sizes.__setitem__(e["requestId"], e["encodedDataLength"]))
    page.goto(d.url)
    usable_ms = page.evaluate("""() => new Promise((done) => { const t = () => {
        const ok = document.getElementById('serving')?.textContent === 'SERVING' && window.__tasguard?.map()
          && window.__tasguard.scene();
        if (ok) done(performance.now()); else requestAnimationFrame(t); }; t(); })""")
    page.wait_for_timeout(500)
    assets = {u.split("/")[-1] or "index.html": sizes[r] for r, u in urls.items() if r in sizes and "GuardService" not in u}
    rpcs = sum(sizes[r] for r, u in urls.items() if r in sizes and "GuardService" in u)
    ctx.close()
    return usable_ms, assets, rpcs


def round_trips(browser, d, n=40):
    ch, stub = d.stub()
    plane = Plane(stub)
    ch.close()
    free = plane.cells_of(FREE)
    ctx = browser.new_context(viewport=LAPTOP)
    page = ctx.new_page()
    page.goto(d.url)
    page.wait_for_function("() => window.__tasguard && window.__tasguard.map()")
    out = []
    step = max(1, len(free) // (2 * n))
    picks = free[::step]
    for k in range(min(n, len(picks) // 2)):
        a, b = plane.xy(*picks[k]), plane.xy(*picks[-1 - k])
        for x, y in (a, b):
            px, py = page.evaluate(f"window.__tasguard.mapPixel({x}, {y})")
            page.locator("#map").click(position={"x": px, "y": py})
        page.wait_for_function("() => window.__tasguard.plan() && window.__tasguard.plan().roundTripMs > 0")
        out.append(page.evaluate("window.__tasguard.plan().roundTripMs"))
    ctx.close()
    return {"cells": plane.m.nx * plane.m.ny, "plans": len(out), "median_ms": statistics.median(out),
            "p95_ms": sorted(out)[int(0.95 * (len(out) - 1))], "max_ms": max(out)}


def main():
    from playwright.sync_api import sync_playwright
    import shutil
    exe = os.environ.get("CHROMIUM") or shutil.which("chromium")
    report = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        d = Daemon(token=None)
        try:
            loads = [first_load(browser, d) for _ in range(5)]
            report["first_load_assets_bytes"] = loads[0][1]
            report["first_load_assets_total_bytes"] = sum(loads[0][1].values())
            report["first_load_rpc_bytes"] = loads[0][2]
            report["usable_ms"] = [round(x[0], 1) for x in loads]
            report["default_map"] = round_trips(browser, d)
        finally:
            d.stop()
        cfg = os.path.join(tempfile.mkdtemp(), "coarse.toml")
        with open(cfg, "w") as f:
            f.write("resolution_deg = 2.7\n")
        d = Daemon(token=None, extra=["--config", cfg])
        try:
            report["coarse_map"] = round_trips(browser, d)
        finally:
            d.stop()
        browser.close()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
