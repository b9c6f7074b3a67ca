"""Cost of a guarded move in real NICOS over instant motors (a benchmark, not a test).

    TASGUARD_BIN=target/release/tasguard PYTHONPATH=<nicos root> \\
        .venv-nicos/bin/python clients/python/tests/bench_nicos_moves.py [--moves N]

Runs the release daemon (embedded default instrument), loads the shipped demo setup (six
VirtualMotors at speed 0, the guard with its watcher on, the GuardedTAS) and times ``maw(stt, x)``
(one axis, safe) and ``maw(mtt, a, stt, b)`` (two axes) N times each, alternating targets, then
the same moves in a session without the guard. Prints one JSON object (the last line): per case the median,
p90 and max in milliseconds, the guard's share (median guarded - median unguarded), and the bare
round trip of one ValidateMove from the same process (the part of the share that is the daemon
and the link).
"""
import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import conftest  # noqa: E402
import nicos_harness as h  # noqa: E402
from nicos.commands.device import maw  # noqa: E402


def timed(n, move):
    out = []
    for i in range(n):
        t0 = time.perf_counter()
        move(i)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def stats(ms):
    ms = sorted(ms)
    return {"median_ms": round(statistics.median(ms), 3), "p90_ms": round(ms[int(0.9 * (len(ms) - 1))], 3),
            "max_ms": round(ms[-1], 3), "n": len(ms)}


def cases(n):
    one = timed(n, lambda i: maw(h.dev("stt"), -60 - (i % 2)))
    two = timed(n, lambda i: maw(h.dev("mtt"), 89 - (i % 2), h.dev("stt"), -60 - (i % 2)))
    return {"maw_one_axis": stats(one), "maw_two_axes": stats(two)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=300)
    args = ap.parse_args()
    daemon = conftest.Daemon()
    try:
        d = tempfile.mkdtemp(prefix="tasguard-bench-")
        h.shipped_setups(d, daemon.target, rpctimeout=5.0)
        h.load(d)
        guarded = cases(args.moves)
        with daemon.client() as c:  # the bare round trip of one check, for comparison
            pose = dict(zip(("a1", "a2", "a3", "a4", "a5", "a6"), (45.0, 90.0, 45.0, -60.0, 45.0, 90.0)))
            rpc = stats(timed(args.moves, lambda i: c.validate_move(dict(pose, a4=-61.0 + (i % 2)),
                                                                    {"a4": -60.0 - (i % 2)})))

            def idle_then_rpc(i):  # as between two maw: the daemon's threads have gone idle
                time.sleep(0.003)
                t0 = time.perf_counter()
                c.validate_move(dict(pose, a4=-61.0 + (i % 2)), {"a4": -60.0 - (i % 2)})
                return (time.perf_counter() - t0) * 1e3
            rpc_idle = stats([idle_then_rpc(i) for i in range(args.moves)])
        h.motors_setup(d, "plain")
        h.load(d, "plain")
        plain = cases(args.moves)
        h.unload()
    finally:
        daemon.stop()
    out = {"machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cpus (shared)",
           "daemon": os.path.basename(conftest.BIN), "guarded": guarded, "unguarded": plain,
           "validate_move_rpc": rpc, "validate_move_rpc_after_3ms_idle": rpc_idle,
           "guard_median_ms": {k: round(guarded[k]["median_ms"] - plain[k]["median_ms"], 3) for k in guarded}}
    print(json.dumps(out))  # one line, the last: NICOS logs to stdout before it


if __name__ == "__main__":
    main()
