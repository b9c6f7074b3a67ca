"""An autonomous TAS experiment with gpCAM, the guard as its constraint and cost.

The agent maps a simulated spin wave (Gaussian line shape, Poisson counts) over an (h, 0, 0)
against energy window on the daemon's instrument (the default one: fixed kf = 1.4 1/A). Three
cases with the same seed (dispersion_sim.py says what each does):

- guarded: gpCAM with tasguard.integrations.gpcam (the guard's costed travel time as gpCAM's
  cost, unreachable candidates never proposed), each point driven as costed;
- unguarded: gpCAM with no cost and no guard, driving straight;
- naive_cost: gpCAM with the straight-line axis-time cost of the Front. Mater. 2022 benchmark
  (max over axes |delta angle| / speed) and no guard, driving straight;
- grid: a plain serpentine constant-Q grid scan of about as many points, driven as costed.

Without the guard, each proposal the control system refuses (no angles, outside limits) is
charged ``--refusal-charge-s`` and each straight move that collides twice the time to the
contact plus ``--collision-charge-s`` (the time a real instrument loses); the point is dropped.
The clock advances by travel (the daemon's travel time at the motor speeds) + counting time +
those charges. Each case stops after ``--steps`` points or when the next point would pass
``--budget-s``.

    python examples/autonomous_dispersion.py --target 127.0.0.1:50051 --seed 1 --steps 40 --json \
        --png dispersion.png

prints one JSON object {"guarded": {...}, "unguarded": {...}, "naive_cost": {...}, "grid": {...},
"settings": {...}}.
Needs ``pip install "tasguard[gpcam]"`` (gpCAM 8.x, numpy >= 2.1) and matplotlib for ``--png``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import tasguard  # noqa: E402
from tasguard.integrations.agent import costed_reachable  # noqa: E402
from tasguard.integrations.gpcam import HkleSpace  # noqa: E402

from dispersion_models import SpinWave  # noqa: E402
from dispersion_sim import Settings, error_at, run_agent, run_grid  # noqa: E402

CASES = {"guarded": ("guard", True), "unguarded": ("none", False), "naive_cost": ("straight", False)}

# The window: h along (h, 0, 0) in r.l.u., E in meV. On the default instrument the shielding
# blocks on the floor make its low-h, low-E corner unreachable (the analyser would stand in
# them), its high-E, low-h corner has no angles, and straight moves across it can collide.
WINDOW = ((0.55, 2.05), (1.5, 5.5))
START_POSE = {"a1": 45.0, "a2": 90.0, "a3": 45.0, "a4": -90.0, "a5": 45.0, "a6": 90.0}


def settings_from(args, client) -> Settings:
    space = HkleSpace(WINDOW, names=("h", "E"))
    candidates = space.grid((args.grid_h, args.grid_e))
    return Settings(space=space, candidates=candidates, start_pose=dict(START_POSE),
                    counting_time_s=args.counting_time_s, budget_s=args.budget_s, steps=args.steps,
                    train_every=args.train_every, train_iter=args.train_iter, model=SpinWave(),
                    collision_charge_s=args.collision_charge_s, refusal_charge_s=args.refusal_charge_s)


def reachable_candidates(client, settings: Settings):
    """One EvaluateTargets call from the start pose: which candidates the guard can reach."""
    evs = client.evaluate_targets(settings.start_pose, settings.space.hkles(settings.candidates), plan_paths=True)
    mask = np.array([costed_reachable(e) for e in evs])
    return mask


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target", default="127.0.0.1:50051", help="tasguard daemon HOST:PORT")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=40, help="measured points per case, at most")
    ap.add_argument("--budget-s", type=float, default=float("inf"), help="experiment time budget per case (s)")
    ap.add_argument("--counting-time-s", type=float, default=30.0, help="counting time per point (s)")
    ap.add_argument("--grid-h", type=int, default=31, help="candidate grid points along h")
    ap.add_argument("--grid-e", type=int, default=21, help="candidate grid points along E")
    ap.add_argument("--train-every", type=int, default=5, help="retrain the GP every N points")
    ap.add_argument("--train-iter", type=int, default=40, help="iterations of each local GP training")
    ap.add_argument("--collision-charge-s", type=float, default=600.0,
                    help="recovery charged per collision without the guard, on top of twice the time to the contact (s)")
    ap.add_argument("--refusal-charge-s", type=float, default=10.0,
                    help="charged per target the control system refuses without the guard (s)")
    ap.add_argument("--cases", default="guarded,unguarded,naive_cost,grid", help="comma-separated subset to run")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--png", help="write the picture here (needs matplotlib)")
    args = ap.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    unknown = set(cases) - set(CASES) - {"grid"}
    if unknown:
        ap.error(f"--cases: unknown {sorted(unknown)}")

    with tasguard.GuardClient(args.target, timeout_s=60) as client:
        client.wait_serving(timeout_s=60)
        settings = settings_from(args, client)
        mask = reachable_candidates(client, settings)
        reachable = settings.candidates[mask]
        runs, seconds = {}, {}
        for name in cases:
            t0 = time.monotonic()
            if name in CASES:
                cost, guarded = CASES[name]
                run = run_agent(client, settings, args.seed, cost, guarded, name=name)
            else:
                # About as many reachable points as the agents may measure.
                run = run_grid(client, settings, int(round(args.steps / max(mask.mean(), 0.1))), args.seed)
            run.reconstruction_error = error_at(run, settings, reachable, args.seed)
            runs[name], seconds[name] = run, time.monotonic() - t0
        out = {name: dict(run.summary(), wall_time_s=round(seconds[name], 1)) for name, run in runs.items()}
        out["settings"] = {
            "seed": args.seed, "steps": args.steps, "budget_s": args.budget_s if np.isfinite(args.budget_s) else None,
            "counting_time_s": args.counting_time_s, "window": {"h": WINDOW[0], "energy_mev": WINDOW[1]},
            "candidates": int(len(settings.candidates)), "reachable_candidates": int(mask.sum()),
            "error": "intensity-weighted relative L2 error of the log-GP mean intensity on the reachable candidates",
            "collision_charge_s": args.collision_charge_s, "refusal_charge_s": args.refusal_charge_s,
        }
        if args.png:
            from dispersion_plot import plot

            plot(args.png, client, settings, mask, runs)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for name, run in runs.items():
            print(name, json.dumps(out[name]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
