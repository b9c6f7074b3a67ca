"""gpCAM (the real package from PyPI) with the guard as constraint and cost, against the real daemon.

Runs in the gpCAM venv that .ci/test-all makes (gpCAM needs numpy >= 2.1, apart from NICOS);
elsewhere it skips, unless TASGUARD_REQUIRE_GPCAM=1 makes a missing gpCAM a failure.
"""
import json
import os
import re
import subprocess
import sys
import urllib.request
import warnings

import pytest

if os.environ.get("TASGUARD_REQUIRE_GPCAM") == "1":
    import gpcam  # noqa: F401  (a missing gpCAM fails here)
else:
    gpcam = pytest.importorskip("gpcam")
np = pytest.importorskip("numpy")

from conftest import Daemon, free_port  # noqa: E402
from tasguard.integrations.agent import costed_seconds  # noqa: E402
from tasguard.integrations.gpcam import (GuardCost, HkleSpace, StraightLineCost, ask_batch,  # noqa: E402
                                         ask_reachable, axis_speeds, drive_as_costed)

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.join(HERE, "..", "examples")
START = {"a1": 45.0, "a2": 90.0, "a3": 45.0, "a4": -90.0, "a5": 45.0, "a6": 90.0}
SPACE = HkleSpace([[0.2, 1.8], [0.5, 4.5]], names=("h", "E"))
CANDIDATES = SPACE.grid((17, 11))  # 187 points, 0.1 r.l.u. x 0.4 meV
# A pillar in the hall where the analyser stands for the far end of the window (high h); it
# blocks a region of (h, E) that the default instrument can otherwise reach.
PILLAR = {"name": "pillar", "cylinder": {"base_m": [-0.5, -6.8, 0.0], "radius_m": 0.3, "height_m": 2.5}}


class MetricsDaemon(Daemon):
    def __init__(self):
        self.metrics_port = free_port()
        super().__init__(args=("--metrics-listen", f"127.0.0.1:{self.metrics_port}"))

    def requests(self, method):
        """tasguard_requests_total for this gRPC method, all status codes."""
        text = urllib.request.urlopen(f"http://127.0.0.1:{self.metrics_port}/metrics", timeout=10).read().decode()
        total = 0.0
        for line in text.splitlines():
            if line.startswith("tasguard_requests_total{") and re.search(rf'method="{method}"', line):
                total += float(line.rsplit(" ", 1)[1])
        return total


@pytest.fixture(scope="module")
def mdaemon():
    d = MetricsDaemon()
    yield d
    d.stop()


@pytest.fixture
def guard(mdaemon):
    c = mdaemon.client(timeout_s=60)
    yield c
    if "pillar" in c.get_obstacles().names():
        c.update_obstacles(remove=["pillar"])
    c.close()


def new_gp(x, y, cost):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gpcam.GPOptimizer(np.asarray(x), np.asarray(y), noise_variances=np.full(len(y), 0.01),
                                 cost_function=cost, init_hyperparameters=np.array([1.0, 0.3, 1.0]))


def signal(x):
    x = np.asarray(x).reshape(-1, 2)
    return np.exp(-0.5 * ((x[:, 1] - 1.0 - 1.8 * np.sin(np.pi * x[:, 0]) ** 2) / 0.3) ** 2)


def first_point(guard, near=(1.2, 2.5)):
    """The reachable candidate nearest ``near`` (in the open middle of the window), driven to
    from START along the planned path."""
    evs = guard.evaluate_targets(START, SPACE.hkles(CANDIDATES), plan_paths=True)
    ok = np.flatnonzero([e.reachable for e in evs])
    i = ok[np.argmin(np.linalg.norm(CANDIDATES[ok] - np.asarray(near), axis=1))]
    plan = guard.plan_path(START, evs[i].target_angles)
    assert plan.found, plan.reason
    return CANDIDATES[i], dict(plan.waypoints[-1])


def drive(guard, pose, ev, versions):
    """Drives to an evaluated target the way it was costed (drive_as_costed: the direct move when
    it is safe directly, else the planned path, every segment checked again). Returns the
    waypoints. The driven time equals the costed one when both used the same road map (a
    rebuild after an obstacle update may land between the two calls)."""
    d = drive_as_costed(guard, pose, ev, move=lambda a, b: None)
    assert d.ok, f"the guard refused the proposal: {d.reason}"
    if d.direct or d.versions.roadmap_version == versions.roadmap_version:
        assert d.travel_time_s == pytest.approx(costed_seconds(ev), rel=1e-6, abs=1e-6)
    return list(d.waypoints)


def run_loop(guard, gp, cost, here, pose, steps, acquisition="variance"):
    """``steps`` asks, each proposal driven to and measured."""
    proposals = []
    for _ in range(steps):
        cost.place(here, pose)
        prop = ask_reachable(gp, cost, CANDIDATES, position=here, acquisition_function=acquisition)
        assert prop.found
        proposals.append(prop)
        here, pose = prop.x, dict(drive(guard, pose, prop.evaluation, prop.versions)[-1])
        gp.tell(here.reshape(1, -1), signal(here), noise_variances=np.array([0.01]))
    return here, pose, proposals


def test_cost_is_the_costed_travel_time_of_evaluate_targets(guard):
    cost = GuardCost(guard, SPACE)
    here = CANDIDATES[0]
    cost.place(here, START)
    got = cost(here, CANDIDATES)
    evs = guard.evaluate_targets(START, SPACE.hkles(CANDIDATES), plan_paths=True)
    want = np.array([e.direct_travel_time_s if e.safe_directly else e.path_travel_time_s if e.reachable else np.inf
                     for e in evs])
    assert got.shape == (len(CANDIDATES),)
    np.testing.assert_allclose(got, np.maximum(want, cost.min_cost_s), rtol=1e-12)
    reachable = np.array([e.reachable or e.safe_directly for e in evs])
    detour = np.array([e.reachable and not e.safe_directly for e in evs])
    assert reachable.any() and (~reachable).any(), "the window should hold reachable and unreachable points"
    assert detour.any(), "some candidates need a planned detour (plan_paths counts it)"
    assert all(evs[i].path_travel_time_s > evs[i].direct_travel_time_s for i in np.flatnonzero(detour))
    counting = GuardCost(guard, SPACE, counting_time_s=30.0)
    counting.place(here, START)
    np.testing.assert_allclose(counting(here, CANDIDATES), want + 30.0, rtol=1e-12)
    assert cost.calls == 1 and counting.calls == 1
    # Without a placed pose the origin's angles come from the daemon (ComputeAngles).
    fresh = GuardCost(guard, SPACE)
    assert fresh.pose(here) == guard.compute_angles(hkle=SPACE.hkle(here)).angles


def test_a_target_whose_direct_move_is_safe_costs_the_direct_time(guard):
    """The over-costing case: from (h, E) = (0.6, 3.5) the straight move to (0.8, 2.1) is safe
    in ~18 s, but the road map's path detours (~183 s); the cost is what will be driven, the
    direct move, and so for every candidate the sweep check passes from that pose."""
    space = HkleSpace([[0.55, 2.05], [1.5, 5.5]], names=("h", "E"))
    here, there = np.array([0.6, 3.5]), np.array([0.8, 2.1])
    pose = guard.compute_angles(hkle=space.hkle(here)).angles
    cost = GuardCost(guard, space, counting_time_s=30.0)
    cost.place(here, pose)
    ev = guard.evaluate_targets(pose, [space.hkle(there)], plan_paths=True)[0]
    v = guard.validate_move(pose, ev.target_angles)
    assert v.safe and ev.safe_directly, v.reason
    assert float(cost(here, there)[0]) == pytest.approx(v.duration_s + 30.0, rel=1e-9)
    assert v.duration_s < 30.0, "the direct move takes about 18 s"
    # Every candidate of the window from this pose: a safe direct move costs its ValidateMove time.
    cands = space.grid((31, 21))
    got = cost(here, cands)
    evs = cost.last[1]
    direct = [i for i, e in enumerate(evs) if e.safe_directly]
    verdicts = guard.validate_moves([(pose, evs[i].target_angles) for i in direct])
    assert len(direct) > 100 and all(x.safe for x in verdicts)
    np.testing.assert_allclose(got[direct], [x.duration_s + 30.0 for x in verdicts], rtol=1e-9)
    # ... and it is driven that way: one segment, the time charged.
    d = drive_as_costed(guard, pose, ev, move=lambda a, b: None)
    assert d.ok and d.direct and d.segments_driven == 1
    assert d.travel_time_s == pytest.approx(float(cost(here, there)[0]) - 30.0, rel=1e-9)


def test_twenty_step_loop_proposes_nothing_the_guard_refuses(guard, mdaemon):
    cost = GuardCost(guard, SPACE, counting_time_s=30.0)
    here, pose = first_point(guard)
    gp = new_gp([here], signal(here), cost)
    before = mdaemon.requests("EvaluateTargets")
    calls_before = cost.calls
    _, _, props = run_loop(guard, gp, cost, here, pose, 20)
    asked = mdaemon.requests("EvaluateTargets") - before
    assert asked == 20, f"{asked} EvaluateTargets calls for 20 asks (want one per ask)"
    assert cost.calls - calls_before == 20
    # Reachability depends on the pose: each proposal is outside its own ask's refusals (and was
    # driven to above); candidates refused from every pose visited were never proposed.
    assert all(tuple(p.x) not in {tuple(x) for x, _ in p.refused} for p in props)
    always = set.intersection(*({tuple(x) for x, _ in p.refused} for p in props))
    assert len(always) >= 10, "the hole in the window (no angles, or colliding) is refused every time"
    assert not any(tuple(p.x) in always for p in props)
    assert len({tuple(p.x) for p in props}) > 10, "the agent explores"


def test_obstacle_added_while_running_removes_its_region_from_proposals(guard):
    cost = GuardCost(guard, SPACE, counting_time_s=30.0)
    here, pose = first_point(guard)
    cost.place(here, pose)
    pillar_free = cost.evaluate(here, CANDIDATES)
    dry = guard.update_obstacles(add=[PILLAR], validate_only=True)
    assert not dry.applied
    # The region: candidates reachable now that the pillar will block (asked of the guard after
    # adding it below). Prefer them strongly, so that the agent goes there while it can.
    guard.update_obstacles(add=[PILLAR])
    blocked_evs = cost.evaluate(here, CANDIDATES)
    guard.update_obstacles(remove=["pillar"])
    region = np.array([a.reachable and not b.reachable for a, b in zip(pillar_free, blocked_evs)])
    assert region.sum() >= 5, f"the pillar should block a region of the window, blocked {region.sum()}"
    keys = {tuple(x) for x in CANDIDATES[region]}

    def preferring(weight_inside):
        def acquisition(x, gpo):
            std = np.sqrt(gpo.posterior_covariance(x, variance_only=True)["v(x)"])
            inside = np.array([tuple(r) in keys for r in np.asarray(x).reshape(-1, 2)])
            return std * np.where(inside, weight_inside, 1.0)
        return acquisition

    gp = new_gp([here], signal(here), cost)
    here, pose, before = run_loop(guard, gp, cost, here, pose, 3, acquisition=preferring(100.0))
    assert all(tuple(p.x) in keys for p in before), "before the pillar the agent goes to its region"
    # One step out of the region (the pillar would stand on the instrument otherwise), then the
    # pillar arrives while the loop runs.
    here, pose, out = run_loop(guard, gp, cost, here, pose, 1, acquisition=preferring(0.01))
    assert tuple(out[0].x) not in keys
    guard.update_obstacles(add=[PILLAR])
    _, _, after = run_loop(guard, gp, cost, here, pose, 6, acquisition=preferring(100.0))
    assert not any(tuple(p.x) in keys for p in after), "the blocked region left the proposals"
    assert all(p.versions.obstacles_version > out[0].versions.obstacles_version for p in after)
    assert all({tuple(x) for x, _ in p.refused} >= keys for p in after)


def test_example_runs_its_cases_and_writes_the_picture(mdaemon, tmp_path):
    png = tmp_path / "dispersion.png"
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, "autonomous_dispersion.py"), "--target",
                        mdaemon.target, "--seed", "3", "--steps", "10", "--grid-h", "13", "--grid-e", "9",
                        "--train-iter", "15", "--json", "--png", str(png)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for case in ("guarded", "unguarded", "naive_cost", "grid"):
        s = out[case]
        for key in ("steps", "experiment_time_s", "travel_time_s", "reconstruction_error", "refused_proposals"):
            assert key in s, (case, key)
        assert 0 < s["steps"] <= 10 and s["experiment_time_s"] >= s["travel_time_s"] > 0
        assert s["experiment_time_s"] == pytest.approx(s["travel_time_s"] + 30.0 * s["steps"] + s["lost_time_s"],
                                                       abs=0.2)
        assert 0 < s["reconstruction_error"] < 2
    for case in ("guarded", "grid"):  # with the guard nothing is charged
        assert out[case]["lost_time_s"] == 0 and out[case]["would_collide"] == 0
    assert out["guarded"]["refused_proposals"] == 0
    assert out["grid"]["refused_proposals"] > 0  # the grid crosses the unreachable hole; the guard skips it
    # Without the guard each refusal is charged: at least the refusal charge (10 s) apiece.
    for case in ("unguarded", "naive_cost"):
        assert out[case]["lost_time_s"] >= 10.0 * out[case]["refused_proposals"] - 0.2
    assert out["settings"]["collision_charge_s"] == 600.0
    assert png.stat().st_size > 20_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_space_maps_points_to_hkle_and_checks_its_bounds():
    cut = HkleSpace([[0.0, 1.0], [-1.0, 1.0], [0.0, 8.0]], origin=(1, 0, 0), directions=((0, 1, 0), (0, 0, 1)))
    assert cut.dim == 3
    assert cut.hkle([0.5, -0.25, 3.0]) == {"h": 1.0, "k": 0.5, "l": -0.25, "energy_mev": 3.0}
    full = HkleSpace.full([[0, 1], [0, 1], [0, 1], [0, 10]])
    assert full.hkles([[0.1, 0.2, 0.3, 4.0]]) == [{"h": 0.1, "k": 0.2, "l": 0.3, "energy_mev": 4.0}]
    grid = SPACE.grid((3, 2))
    assert grid.tolist() == [[0.2, 0.5], [0.2, 4.5], [1.0, 0.5], [1.0, 4.5], [1.8, 0.5], [1.8, 4.5]]
    assert all(isinstance(c, np.ndarray) and c.shape == (2,) for c in SPACE.candidates((3, 2)))
    for bad in ([[0, 1]], [[0, 1], [2, 1]], [[0, np.nan], [0, 1]]):
        with pytest.raises(ValueError, match="bounds"):
            HkleSpace(bad)
    with pytest.raises(ValueError, match="counts"):
        SPACE.grid((3,))


def test_ask_reachable_needs_the_cost_in_gpcam_and_a_position(guard):
    cost = GuardCost(guard, SPACE)
    other = new_gp([CANDIDATES[0]], signal(CANDIDATES[0]), None)
    with pytest.raises(ValueError, match="cost_function"):
        ask_reachable(other, cost, CANDIDATES, position=CANDIDATES[0])
    gp = new_gp([CANDIDATES[0]], signal(CANDIDATES[0]), cost)
    with pytest.raises(ValueError, match="position"):
        ask_reachable(gp, cost, CANDIDATES, position=None)
    with pytest.raises(ValueError, match="counting_time_s"):
        GuardCost(guard, SPACE, counting_time_s=-1.0)
    assert cost.calls == 0
