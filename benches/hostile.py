"""Issue 12's attack figure: 8 hostile clients (`tasguard loadtest --hostile 8`: batches of
10,000 swings, 2,000-target evaluations, extreme speeds, plans across the clearance) for 30 s,
while a ninth client's health checks and plain ValidateMoves (200/s) are measured and the
daemon's RSS sampled; then SIGTERM under the same load and the time to exit.

Usage: python3 benches/hostile.py DAEMON_BIN [SECONDS]
"""
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
spec = importlib.util.spec_from_file_location("ra", os.path.join(os.path.dirname(os.path.abspath(__file__)), "run-all.py"))
ra = importlib.util.module_from_spec(spec); spec.loader.exec_module(ra)
dbin = sys.argv[1]; dur = sys.argv[2] if len(sys.argv) > 2 else "30"
ra.BIN = dbin
d = ra.Daemon()
env = dict(os.environ, TASGUARD_TOKEN="")
base = [dbin, "loadtest", "--target", f"127.0.0.1:{d.port}", "--json"]
r = subprocess.run(base + ["--rpc", "validate", "--concurrency", "1", "--rate", "200", "--duration", dur,
                           "--hostile", "8", "--health", "--daemon-pid", str(d.proc.pid), "--threads", "2"],
                   capture_output=True, text=True, env=env)
out = json.loads(r.stdout)
out["daemon_after"] = d.memory()
print(json.dumps(out, indent=1))
# SIGTERM during hostile load
p = subprocess.Popen(base + ["--rpc", "validate", "--concurrency", "1", "--duration", "20", "--hostile", "8"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
time.sleep(5)
t = time.monotonic(); d.proc.send_signal(signal.SIGTERM)
try:
    rc = d.proc.wait(timeout=30); print("SIGTERM under hostile load: exit", rc, "after", round(time.monotonic() - t, 3), "s")
except subprocess.TimeoutExpired:
    print("SIGTERM: no exit within 30 s"); d.proc.kill()
p.kill()
d.dir.cleanup()
