"""The agent helpers with real gpCAM against the real daemon: driving as costed, batch asks
ordered into a tour, the straight-line cost, and the agents benchmark run small.

Runs in the gpCAM venv (.ci/test-all); elsewhere it skips unless TASGUARD_REQUIRE_GPCAM=1.
"""
import json
import os
import subprocess
import sys

import pytest

if os.environ.get("TASGUARD_REQUIRE_GPCAM") == "1":
    import gpcam  # noqa: F401
else:
    gpcam = pytest.importorskip("gpcam")
np = pytest.importorskip("numpy")

from test_gpcam import CANDIDATES, PILLAR, SPACE, START, first_point, guard, mdaemon, new_gp, signal  # noqa: E402,F401
from tasguard.integrations.agent import costed_seconds, tour_seconds  # noqa: E402
from tasguard.integrations.gpcam import (GuardCost, StraightLineCost, ask_batch, ask_reachable,  # noqa: E402
                                         axis_speeds, drive_as_costed)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))


class Recorder:
    """The motors: records each segment it is asked to drive and arrives at its goal."""

    def __init__(self):
        self.segments = []

    def __call__(self, start, goal):
        self.segments.append((dict(start), dict(goal)))
        return None


def test_drive_as_costed_follows_the_planned_path_checking_every_segment(guard, mdaemon):
    evs = guard.evaluate_targets(START, SPACE.hkles(CANDIDATES), plan_paths=True)
    detours = [i for i, e in enumerate(evs) if e.reachable and not e.safe_directly]
    assert detours, "some candidates need a path from START"
    ev = evs[max(detours, key=lambda i: evs[i].path_travel_time_s)]
    motors = Recorder()
    before = mdaemon.requests("ValidateMove")
    d = drive_as_costed(guard, START, ev, move=motors)
    assert d.ok, d.reason
    assert not d.direct and d.segments_driven >= 2 and len(motors.segments) == d.segments_driven
    assert mdaemon.requests("ValidateMove") - before == d.segments_driven, "one check before each segment"
    assert motors.segments[0][0] == START and motors.segments[-1][1] == ev.target_angles
    assert all(a[1] == b[0] for a, b in zip(motors.segments[:-1], motors.segments[1:])), "each from where it stands"
    assert d.pose == ev.target_angles
    assert d.travel_time_s == pytest.approx(costed_seconds(ev), rel=1e-6)
    # The direct move would have collided: what the drive avoided.
    assert not guard.validate_move(START, ev.target_angles).safe


def test_drive_as_costed_stops_when_the_hall_changed_since_the_cost(guard):
    here, pose = first_point(guard)
    before = guard.evaluate_targets(pose, SPACE.hkles(CANDIDATES), plan_paths=True)
    guard.update_obstacles(add=[PILLAR])
    after = guard.evaluate_targets(pose, SPACE.hkles(CANDIDATES), plan_paths=True)
    gone = [i for i, (a, b) in enumerate(zip(before, after)) if a.safe_directly and not (b.safe_directly or b.reachable)]
    assert gone, "the pillar blocks some targets that were safe directly"
    motors = Recorder()
    d = drive_as_costed(guard, pose, before[gone[0]], move=motors)
    assert not d.ok and "refused now" in d.reason and motors.segments == []
    assert d.pose == pose and d.segments_driven == 0 and d.travel_time_s == 0.0


def test_batch_ask_returns_reachable_points_ordered_into_a_tour(guard):
    here, pose = first_point(guard)
    cost = GuardCost(guard, SPACE, counting_time_s=30.0)
    gp = new_gp([here], signal(here), cost)
    cost.place(here, pose)
    with pytest.raises(ValueError, match="ask_batch"):
        ask_reachable(gp, cost, CANDIDATES, position=here, n=2)
    for acquisition in ("variance", "total correlation"):
        calls = cost.calls
        batch = ask_batch(gp, cost, CANDIDATES, position=here, n=5, acquisition_function=acquisition)
        assert len(batch.proposals) == 5 and len({tuple(p.x) for p in batch.proposals}) == 5
        assert cost.calls - calls == 6, "one EvaluateTargets for the ask, one per point for the pairwise times"
        refused = {tuple(x) for x, _ in batch.refused}
        assert refused and not any(tuple(p.x) in refused for p in batch.proposals)
        assert sorted(batch.gpcam_order) == list(range(5))
        # The tour's time is the sum of its legs' costed times; it is no longer than gpCAM's order.
        assert batch.tour_s == pytest.approx(sum(costed_seconds(e) for e in batch.legs), rel=1e-9)
        assert batch.tour_s <= batch.gpcam_order_s + 1e-9 and batch.saved_s >= 0
        # Driven leg by leg as costed, it ends at the last point.
        at = pose
        for p, leg in zip(batch.proposals, batch.legs):
            assert leg.target_angles == p.evaluation.target_angles
            d = drive_as_costed(guard, at, leg, move=lambda a, b: None)
            assert d.ok, d.reason
            at = d.pose
        assert at == batch.proposals[-1].evaluation.target_angles


def test_straight_line_cost_is_the_constant_speed_axis_time(guard):
    speeds = axis_speeds(guard)
    assert speeds["a2"] == (0.5, False) and speeds["a3"] == (3.0, True)
    straight = StraightLineCost.from_guard(guard, SPACE, CANDIDATES, counting_time_s=30.0)
    here = CANDIDATES[40]
    pose = straight.angles(here)
    got = straight(here, CANDIDATES)
    have = [i for i, r in enumerate(CANDIDATES) if straight.angles(r) is not None]
    assert len(have) > 100 and np.isinf(got[[i for i in range(len(CANDIDATES)) if i not in have]]).all()
    # max over axes |delta| / speed is the duration of the simultaneous move at constant speeds.
    for i in have[::17]:
        v = guard.validate_move(pose, straight.angles(CANDIDATES[i]), ignore_acceleration=True)
        assert got[i] == pytest.approx(max(v.duration_s, 1e-3) + 30.0, rel=1e-9, abs=1e-9)
    # It knows nothing of collisions: candidates the guard refuses still have finite costs.
    evs = guard.evaluate_targets(pose, SPACE.hkles(CANDIDATES), plan_paths=True)
    assert any(np.isfinite(got[i]) and not (evs[i].reachable or evs[i].safe_directly) for i in have)


def test_tour_ordering_is_optimal_for_small_batches():
    start = [5.0, 1.0, 9.0, 4.0]
    between = [[0, 8, 1, 3], [2, 0, 7, 1], [1, 9, 0, 6], [6, 2, 1, 0]]
    from itertools import permutations
    from tasguard.integrations.agent import order_tour
    best = min(tour_seconds(o, start, between) for o in permutations(range(4)))
    assert tour_seconds(order_tour(start, between), start, between) == best
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 10, size=(10, 2))
    here = np.array([0.0, 0.0])
    s = list(np.linalg.norm(pts - here, axis=1))
    m = [list(np.linalg.norm(pts - p, axis=1)) for p in pts]
    m[0][1] = float("inf")
    order = order_tour(s, m)
    assert sorted(order) == list(range(10)) and np.isfinite(tour_seconds(order, s, m))
    assert tour_seconds(order, s, m) <= tour_seconds(list(range(10)), s, m)


def test_agents_benchmark_runs_small(mdaemon, tmp_path):
    out, png = tmp_path / "agents.json", tmp_path / "agents.png"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "benches", "agents.py"), "--target", mdaemon.target,
                        "--quick", "--out", str(out), "--png", str(png)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    assert report["quick"] and report["settings"]["milestones_min"] == [15, 30, 45, 60, 90]
    (case, agents), = report["results"].items()
    assert set(agents) == {f"{c}-cost{g}" for c in ("none", "straight", "guard") for g in ("", "+guard")}
    for name, a in agents.items():
        (run,) = a["runs"]
        assert 3 <= run["points"] <= 6 and set(run["errors"]) == {"15", "30", "45", "60", "90"}
        assert all(v is None or 0 <= v < 2 for v in run["errors"].values())
        if a["guard"]:
            assert run["collisions"] == 0 and run["lost_time_s"] == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_docs_snippet_runs_as_written(mdaemon):
    """docs/agents.md's Python block, against the daemon (only its address replaced)."""
    with open(os.path.join(ROOT, "docs", "agents.md")) as f:
        text = f.read()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert "127.0.0.1:50051" in block
    r = subprocess.run([sys.executable, "-c", block.replace("127.0.0.1:50051", mdaemon.target)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "tour" in r.stdout and "gpCAM's order" in r.stdout
