"""Before/after of the daemon's normal-path load (issue 12's "no worse"): one client binary,
the daemons alternated round by round, ValidateMove and PlanPath at 8 in flight, and the
daemon's CPU time per call from /proc. Writes /tmp/ab-result.json.

Usage: python3 benches/before-after.py CLIENT_BIN DAEMON_A,DAEMON_B ROUNDS SECONDS [validate,plan]
"""
import importlib.util
import json
import os
import sys
spec = importlib.util.spec_from_file_location("ra", os.path.join(os.path.dirname(os.path.abspath(__file__)), "run-all.py"))
ra = importlib.util.module_from_spec(spec); spec.loader.exec_module(ra)
client = sys.argv[1]; daemons = sys.argv[2].split(","); rounds = int(sys.argv[3]); dur = float(sys.argv[4])
rpcs = sys.argv[5].split(",") if len(sys.argv) > 5 else ["validate", "plan"]
res = {}
for r in range(rounds):
    for dbin in daemons:
        ra.BIN = dbin
        d = ra.Daemon()
        ra.BIN = client
        try:
            for rpc in rpcs:
                c = 4 if rpc == "evaluate" else 8
                def cpu():
                    f = open(f"/proc/{d.proc.pid}/stat").read().rsplit(")", 1)[1].split()
                    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
                c0 = cpu()
                out = ra.loadtest(d, rpc, c, dur)
                calls = out.get("ok", 0) or out["throughput_per_s"] * dur
                out["daemon_cpu_us_per_call"] = (cpu() - c0) / calls * 1e6
                key = f"{os.path.basename(dbin)}:{rpc}"
                res.setdefault(key, []).append(out)
                lat = out.get("latency_ms") or out.get("latency") or {}
                print(key, json.dumps({k: out[k] for k in out if k in ("throughput_per_s", "errors", "daemon_cpu_us_per_call", "ok")}), json.dumps(lat)[:200], flush=True)
        finally:
            d.stop()
json.dump(res, open("/tmp/ab-result.json", "w"), indent=1)
