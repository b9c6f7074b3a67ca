"""Log volume and latency at the default log level, before and after: the daemons alternated
round by round, one client binary, ValidateMove at 8 in flight (closed loop), the daemon's
stderr captured. Reports, per daemon and round, calls, p50/p99 (client side) and the log bytes
and lines written during the load, per 10,000 calls. Writes JSON to stdout.

Usage: python3 benches/log-volume.py CLIENT_BIN DAEMON_A,DAEMON_B [ROUNDS] [SECONDS] [RPC]
"""
import json
import os
import socket
import subprocess
import sys
import tempfile
import time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(client, daemon, seconds, rpc):
    with tempfile.TemporaryDirectory() as d:
        port = free_port()
        log_path = os.path.join(d, "stderr.log")
        env = {k: v for k, v in os.environ.items() if k not in ("RUST_LOG", "TASGUARD_TOKEN", "NOTIFY_SOCKET")}
        with open(log_path, "wb") as log:
            proc = subprocess.Popen([daemon, "serve", "--listen", f"127.0.0.1:{port}",
                                     "--data-dir", os.path.join(d, "data")],
                                    env=env, stdout=subprocess.DEVNULL, stderr=log)
        try:
            until = time.monotonic() + 120
            while b"road map ready" not in open(log_path, "rb").read():
                if proc.poll() is not None or time.monotonic() > until:
                    raise SystemExit(f"{daemon} did not start: {open(log_path).read()}")
                time.sleep(0.05)
            time.sleep(0.5)
            before = open(log_path, "rb").read()
            r = subprocess.run([client, "loadtest", "--target", f"127.0.0.1:{port}", "--rpc", rpc,
                                "--concurrency", "8", "--duration", str(seconds), "--warmup", "0",
                                "--json"], capture_output=True, text=True, env=env)
            out = json.loads(r.stdout)
            time.sleep(0.5)
            after = open(log_path, "rb").read()
        finally:
            proc.terminate()
            proc.wait(10)
        grown = after[len(before):]
        per10k = 10_000 / max(out["calls"], 1)
        return {
            "calls": out["calls"],
            "errors": out["errors"],
            "p50_ms": out["latency_ms"]["p50"],
            "p99_ms": out["latency_ms"]["p99"],
            "log_bytes": len(grown),
            "log_lines": grown.count(b"\n"),
            "log_bytes_per_10k_calls": len(grown) * per10k,
            "log_lines_per_10k_calls": grown.count(b"\n") * per10k,
        }


def main():
    client = sys.argv[1]
    daemons = sys.argv[2].split(",")
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    seconds = float(sys.argv[4]) if len(sys.argv) > 4 else 6
    rpc = sys.argv[5] if len(sys.argv) > 5 else "validate"
    res = {"rpc": rpc, "concurrency": 8, "seconds": seconds, "machine": os.uname().nodename,
           "load_average": os.getloadavg(), "rounds": {}}
    for _ in range(rounds):
        for dbin in daemons:
            r = run(client, dbin, seconds, rpc)
            res["rounds"].setdefault(dbin, []).append(r)
            print(dbin, json.dumps(r), file=sys.stderr, flush=True)
    res["load_average_after"] = os.getloadavg()
    json.dump(res, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
