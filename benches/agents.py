#!/usr/bin/env python3
"""Autonomous-TAS agents benchmarked the way Front. Mater. 2022 ("Benchmarking autonomous
scattering experiments illustrated on TAS") does it: the benefit (an intensity-weighted error of
the reconstruction) reached at milestones of experiment time, over several test cases and seeds.

Test cases (clients/python/examples/dispersion_models.py) on the default instrument, window
h 0.55-2.05 r.l.u. along (h, 0, 0), E 1.5-5.5 meV, 25 x 17 candidates (--grid):
  spin-wave        ferromagnetic spin wave;
  two-branch       an acoustic and an optical branch;
  antiferromagnet  gapped magnon with minima at h = 1, 2, and a pillar placed in the hall once
                   the clock passes --obstacle-at-min (when it does not stand on the instrument).
Agents: gpCAM with cost none / straight (max over axes |delta angle| / speed) / guard (the
guard's costed travel time), each with the guard (filter + drive as costed) and without it
(every candidate, straight moves, collisions and refusals charged: see dispersion_sim.py).
The clock is the instrument's: travel (the daemon's times at the motor speeds), counting and
what is charged. Wall time (gpCAM's training) is not part of it.

    python3 benches/agents.py [--target HOST:PORT | --bin target/release/tasguard] --seeds 5 \
        --out benches/results/agents.json --png benches/results/agents.png

Cases can run in separate processes (--cases, each with its own daemon: the obstacle case
changes the hall) and be joined: `benches/agents.py --merge a.json b.json --out all.json --png p.png`.

Needs the gpCAM venv (.ci/test-all: .venv-gpcam). `--quick` is CI's smoke run (a few steps,
one seed, one case), not a measurement.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "clients", "python", "examples"))

import tasguard  # noqa: E402
from tasguard.integrations.agent import costed_reachable  # noqa: E402
from tasguard.integrations.gpcam import HkleSpace, StraightLineCost  # noqa: E402

from dispersion_models import MODELS  # noqa: E402
from dispersion_sim import COSTS, Settings, agent_name, error_at, run_agent  # noqa: E402

WINDOW = ((0.55, 2.05), (1.5, 5.5))
START_POSE = {"a1": 45.0, "a2": 90.0, "a3": 45.0, "a4": -90.0, "a5": 45.0, "a6": 90.0}
MILESTONES_MIN = (15, 30, 45, 60, 90)
# Where the analyser stands for high h at low E: it takes a region of the window away.
PILLAR = {"name": "pillar", "cylinder": {"base_m": [-0.5, -6.8, 0.0], "radius_m": 0.3, "height_m": 2.5}}
CASES = {"spin-wave": ("spin-wave", False), "two-branch": ("two-branch", False),
         "antiferromagnet+obstacle": ("antiferromagnet", True)}
AGENTS = [(c, g) for g in (True, False) for c in COSTS]


def machine():
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), model)
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            mem = f.readline().split(":", 1)[1].strip()
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "memory": mem, "os": platform.platform(),
            "python": platform.python_version(), "shared": "yes: other engineers' builds and tests ran alongside"}


class Daemon:
    """`tasguard serve` on a free loopback port with a fresh data dir (the embedded instrument)."""

    def __init__(self, binary: str):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.target = f"127.0.0.1:{port}"
        self.dir = tempfile.TemporaryDirectory(prefix="tasguard-agents-")
        env = {k: v for k, v in os.environ.items() if k != "TASGUARD_TOKEN"}
        self.log = open(os.path.join(self.dir.name, "daemon.log"), "wb")
        self.proc = subprocess.Popen([binary, "serve", "--listen", self.target, "--data-dir", self.dir.name],
                                     stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()
        self.dir.cleanup()


def stats(values):
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if not len(v):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": round(float(v.mean()), 4), "std": round(float(v.std(ddof=1)) if len(v) > 1 else 0.0, 4),
            "n": int(len(v))}


def run_case(client, case: str, args, seeds, straight: StraightLineCost, test: np.ndarray, settings_of):
    model_name, obstacle = CASES[case]
    out = {}
    for cost, guarded in AGENTS:
        name = agent_name(cost, guarded)
        per_seed = []
        for seed in seeds:
            settings = settings_of(MODELS[model_name], obstacle)
            t0 = time.monotonic()
            run = run_agent(client, settings, seed, cost, guarded, straight=straight)
            errors = {str(m): error_at(run, settings, test, seed, until_s=60.0 * m) for m in MILESTONES_MIN}
            s = run.summary()
            per_seed.append({"seed": seed, "errors": {k: (round(v, 4) if np.isfinite(v) else None)
                                                     for k, v in errors.items()},
                             "points": s["steps"], "experiment_time_s": s["experiment_time_s"],
                             "travel_time_s": s["travel_time_s"], "lost_time_s": s["lost_time_s"],
                             "collisions": run.collisions, "refused_proposals": s["refused_proposals"],
                             "obstacle_placed_s": run.obstacle_placed_s,
                             "wall_time_s": round(time.monotonic() - t0, 1)})
            print(f"{case:26s} {name:20s} seed {seed}: " + " ".join(
                f"{k}m {v if v is not None else float('nan'):.3f}" for k, v in per_seed[-1]["errors"].items())
                + f"  collisions {run.collisions}, points {s['steps']}", file=sys.stderr, flush=True)
        out[name] = {
            "cost": cost, "guard": guarded, "runs": per_seed,
            "error": {str(m): stats([r["errors"][str(m)] for r in per_seed]) for m in MILESTONES_MIN},
            "collisions": stats([r["collisions"] for r in per_seed]),
            "lost_time_s": stats([r["lost_time_s"] for r in per_seed]),
            "points": stats([r["points"] for r in per_seed]),
        }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target", help="a running tasguard daemon HOST:PORT (default: start --bin)")
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "tasguard"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated subset of " + ",".join(CASES))
    ap.add_argument("--counting-time-s", type=float, default=60.0)
    ap.add_argument("--steps", type=int, default=1000, help="points per run at most (the clock stops at 90 min)")
    ap.add_argument("--grid", default="25,17", help="candidates along h and E")
    ap.add_argument("--train-every", type=int, default=10)
    ap.add_argument("--train-iter", type=int, default=20)
    ap.add_argument("--collision-charge-s", type=float, default=600.0)
    ap.add_argument("--refusal-charge-s", type=float, default=10.0)
    ap.add_argument("--obstacle-at-min", type=float, default=30.0)
    ap.add_argument("--quick", action="store_true", help="CI smoke run: 6 steps, 1 seed, first case (not a measurement)")
    ap.add_argument("--out", help="write the JSON here (default: stdout)")
    ap.add_argument("--png", help="write the plot here (needs matplotlib)")
    ap.add_argument("--merge", nargs="+", help="join these reports (one per case) instead of running")
    args = ap.parse_args(argv)
    if args.merge:
        return merge(args.merge, args.out, args.png)
    cases = [c for c in args.cases.split(",") if c]
    if set(cases) - set(CASES):
        ap.error(f"--cases: unknown {sorted(set(cases) - set(CASES))}")
    if args.quick:
        args.seeds, args.steps, cases, args.train_iter = 1, 6, cases[:1], 10
    seeds = list(range(1, args.seeds + 1))
    daemon = None if args.target else Daemon(args.bin)
    target = args.target or daemon.target
    t0 = time.monotonic()
    try:
        with tasguard.GuardClient(target, timeout_s=120) as client:
            client.wait_serving(timeout_s=120)
            space = HkleSpace(WINDOW, names=("h", "E"))
            candidates = space.grid(tuple(int(n) for n in args.grid.split(",")))
            evs = client.evaluate_targets(START_POSE, space.hkles(candidates), plan_paths=True)
            test = candidates[np.array([costed_reachable(e) for e in evs])]
            straight = StraightLineCost.from_guard(client, space, candidates, args.counting_time_s)

            def settings_of(model, obstacle):
                return Settings(space=space, candidates=candidates, start_pose=dict(START_POSE),
                                counting_time_s=args.counting_time_s, budget_s=60.0 * max(MILESTONES_MIN),
                                steps=args.steps, train_every=args.train_every, train_iter=args.train_iter,
                                model=model, collision_charge_s=args.collision_charge_s,
                                refusal_charge_s=args.refusal_charge_s, obstacle=PILLAR if obstacle else None,
                                obstacle_at_s=60.0 * args.obstacle_at_min)

            results = {case: run_case(client, case, args, seeds, straight, test, settings_of) for case in cases}
    finally:
        if daemon is not None:
            daemon.stop()
    report = {
        "benchmark": "autonomous TAS agents, Front. Mater. 2022 style (benches/agents.py)",
        "machine": machine(), "quick": bool(args.quick), "wall_time_s": round(time.monotonic() - t0, 1),
        "settings": {
            "seeds": seeds, "milestones_min": list(MILESTONES_MIN), "counting_time_s": args.counting_time_s,
            "window": {"h": WINDOW[0], "energy_mev": WINDOW[1]}, "candidates": int(len(candidates)), "grid": args.grid,
            "test_points": int(len(test)), "start_pose": START_POSE, "steps_max": args.steps,
            "train_every": args.train_every, "train_iter": args.train_iter,
            "error": "intensity-weighted relative L2 error sqrt(sum w (f_est - f)^2 / sum w f^2), w = f, of a "
                     "log-GP fitted to the points counted by the milestone, on the candidates reachable from "
                     "the start",
            "charges": {"collision": f"2 x time to the contact + {args.collision_charge_s} s recovery; pose unchanged",
                        "refusal": f"{args.refusal_charge_s} s (no angles, or outside the software limits)"},
            "obstacle": {"case": "antiferromagnet+obstacle", "shape": PILLAR, "at_min": args.obstacle_at_min},
        },
        "results": results,
    }
    return write(report, args.out, args.png)


def write(report, out, png) -> int:
    text = json.dumps(report, indent=1)
    if out:
        with open(out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    if png:
        from agents_plot import plot

        plot(report, png)
    return 0


def merge(paths, out, png) -> int:
    """One report from several (the same settings, different cases)."""
    reports = []
    for p in paths:
        with open(p) as f:
            reports.append(json.load(f))
    first = dict(reports[0])
    for r in reports[1:]:
        if r["settings"] != first["settings"]:
            raise SystemExit(f"--merge: {r['settings']} differs from {first['settings']}")
    first["results"] = {case: res for r in reports for case, res in r["results"].items()}
    first["wall_time_s"] = {case: r["wall_time_s"] for r in reports for case in r["results"]}
    return write(first, out, png)


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    sys.exit(main())
