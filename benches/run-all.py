#!/usr/bin/env python3
"""Runs the whole benchmark suite and writes one JSON report (standard library only).

    python3 benches/run-all.py [--out target/bench-report.json] [--quick] [--skip-criterion]

1. criterion benches (release): pose check, sweep check, grid, road map (1°, 1°×0.5°, 0.1°),
   plan query; the median of each, from target/criterion/**/new/estimates.json;
2. a release daemon on loopback (embedded instrument, temporary data dir) and
   `tasguard loadtest` against it: ValidateMove at concurrency 8, PlanPath at 8,
   EvaluateTargets at 4, and obstacle update -> new road map serving;
3. the daemon's resident memory (VmRSS, VmHWM) with a 0.1° road map.

The machine (CPU model, cores) is recorded in the report. `--quick` shortens every run (a
smoke test, not a measurement).
"""
import argparse
import glob
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "tasguard")
CRITERION_BENCHES = ["checks", "grid", "roadmap", "plan"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def machine():
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "os": platform.platform(),
            "python": platform.python_version()}


def criterion(quick):
    args = ["cargo", "bench", "--locked"]
    for b in CRITERION_BENCHES:
        args += ["--bench", b]
    if quick:
        args += ["--", "--warm-up-time", "0.2", "--measurement-time", "0.5"]
    subprocess.run(args, cwd=ROOT, check=True)
    out = {}
    for path in sorted(glob.glob(os.path.join(ROOT, "target", "criterion", "**", "new", "estimates.json"),
                                 recursive=True)):
        rel = os.path.relpath(os.path.dirname(os.path.dirname(path)), os.path.join(ROOT, "target", "criterion"))
        with open(path) as f:
            est = json.load(f)
        out[rel] = {"median_s": est["median"]["point_estimate"] * 1e-9,
                    "mean_s": est["mean"]["point_estimate"] * 1e-9}
    return out


class Daemon:
    """A release daemon on free ports with a temporary data dir and metrics."""

    def __init__(self, resolution=None):
        self.dir = tempfile.TemporaryDirectory()
        self.port, self.mport = free_port(), free_port()
        config = os.path.join(self.dir.name, "tasguard.toml")
        with open(config, "w") as f:
            if resolution is not None:
                f.write(f"resolution_deg = {resolution}\n")
        env = dict(os.environ, TASGUARD_TOKEN="")
        env.pop("NOTIFY_SOCKET", None)
        self.proc = subprocess.Popen(
            [BIN, "serve", "--config", config, "--listen", f"127.0.0.1:{self.port}",
             "--data-dir", os.path.join(self.dir.name, "data"),
             "--metrics-listen", f"127.0.0.1:{self.mport}"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.wait_serving()

    def metrics(self):
        with urllib.request.urlopen(f"http://127.0.0.1:{self.mport}/metrics", timeout=5) as r:
            return r.read().decode()

    def wait_serving(self, timeout=300):
        until = time.monotonic() + timeout
        while time.monotonic() < until:
            if self.proc.poll() is not None:
                raise SystemExit(f"daemon exited with {self.proc.returncode}")
            try:
                for line in self.metrics().splitlines():
                    if line.startswith("tasguard_roadmap_version ") and float(line.split()[1]) >= 1:
                        return
            except OSError:
                pass
            time.sleep(0.05)
        raise SystemExit("daemon did not serve a road map in time")

    def memory(self):
        mem = {}
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in ("VmRSS", "VmHWM"):
                    mem[key] = int(rest.split()[0]) / 1024.0  # kB -> MiB
        return {"rss_mib": mem.get("VmRSS"), "peak_rss_mib": mem.get("VmHWM")}

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.dir.cleanup()


METHOD = {"validate": "ValidateMove", "plan": "PlanPath", "evaluate": "EvaluateTargets",
          "update": "UpdateObstacles"}


def buckets(text, method):
    """{upper bound (s): cumulative count} of the daemon's latency histogram for `method`."""
    out = {}
    for line in text.splitlines():
        if line.startswith("tasguard_request_duration_seconds_bucket{") and f'method="{method}"' in line:
            le = line.split('le="', 1)[1].split('"', 1)[0]
            out[float("inf") if le == "+Inf" else float(le)] = float(line.rsplit(" ", 1)[1])
    return out


def server_quantiles(before, after):
    """Upper bounds (ms) of the server-side p50/p90/p99 from the histogram's change."""
    delta = sorted((le, after[le] - before.get(le, 0.0)) for le in after)
    total = delta[-1][1] if delta else 0.0
    q = {}
    for name, frac in (("p50", 0.5), ("p90", 0.9), ("p99", 0.99), ("p999", 0.999)):
        q[name] = next((le * 1e3 for le, n in delta if total and n >= frac * total), None)
    return {"count": total, "upper_bound_ms": q}


def loadtest(d, rpc, concurrency, duration, warmup=1.0, threads=2, rate=None, monitors=0):
    before = buckets(d.metrics(), METHOD[rpc])
    r = subprocess.run([BIN, "loadtest", "--target", f"127.0.0.1:{d.port}", "--rpc", rpc,
                        "--concurrency", str(concurrency), "--duration", str(duration),
                        "--warmup", str(warmup), "--threads", str(threads), "--json"]
                       + (["--rate", str(rate)] if rate else [])
                       + (["--monitors", str(monitors), "--monitor-rate", "20"] if monitors else []),
                       capture_output=True, text=True, env=dict(os.environ, TASGUARD_TOKEN=""))
    if r.returncode not in (0, 1):
        raise SystemExit(f"loadtest {rpc} failed: {r.stderr}")
    out = json.loads(r.stdout)
    # Server side (the daemon's own histogram, warm-up included): time from request to
    # response headers, without the client's and the kernel's share.
    out["server_latency"] = server_quantiles(before, buckets(d.metrics(), METHOD[rpc]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "bench-report.json"))
    ap.add_argument("--quick", action="store_true", help="short runs: a smoke test, not a measurement")
    ap.add_argument("--skip-criterion", action="store_true")
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--locked", "--bin", "tasguard"], cwd=ROOT, check=True)
    report = {"machine": machine(), "date": time.strftime("%Y-%m-%d"), "quick": args.quick,
              "git": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                    text=True).stdout.strip()}
    if not args.skip_criterion:
        report["criterion"] = criterion(args.quick)
    dur = 1.0 if args.quick else 10.0
    d = Daemon()  # the instrument's own resolution (default: 0.5°)
    try:
        report["loadtest"] = {
            "validate_c8": loadtest(d, "validate", 8, dur),
            "validate_c4": loadtest(d, "validate", 4, dur),
            "validate_c8_rate10k": loadtest(d, "validate", 8, dur, rate=10000),
            # 10 MonitorMotion streams at 20 Hz while ValidateMove load runs (issue 15).
            "monitor_x10_validate_c8_rate5k": loadtest(d, "validate", 8, dur, rate=5000, monitors=10),
            "plan_c8": loadtest(d, "plan", 8, dur),
            "evaluate_c4": loadtest(d, "evaluate", 4, dur),
            "update_to_serving": loadtest(d, "update", 1, dur),
        }
        report["daemon_memory_default_map"] = d.memory()
    finally:
        d.stop()
    d = Daemon(resolution=0.1)
    try:
        report["daemon_memory_0.1deg_map"] = d.memory()
        report["loadtest"]["update_to_serving_0.1deg"] = loadtest(d, "update", 1, dur)
        report["daemon_memory_0.1deg_map_after_rebuilds"] = d.memory()
    finally:
        d.stop()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(report, f, indent=2, sort_keys=True)
    lt = report["loadtest"]
    print(json.dumps({k: {"throughput_per_s": round(v["throughput_per_s"], 1),
                          "p50_ms": round(v["latency_ms"]["p50"], 3), "p99_ms": round(v["latency_ms"]["p99"], 3),
                          "server_p99_ms_at_most": v["server_latency"]["upper_bound_ms"]["p99"],
                          "errors": v["errors"]} for k, v in lt.items()}, indent=1))
    for k in ("daemon_memory_default_map", "daemon_memory_0.1deg_map", "daemon_memory_0.1deg_map_after_rebuilds"):
        print(k, report[k])
    print(f"report: {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
