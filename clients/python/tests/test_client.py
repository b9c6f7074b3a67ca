"""GuardClient against the real daemon: every method, errors, tokens, retries, events."""
import math
import threading
import time

import grpc
import pytest

import tasguard
from tasguard import GuardError

START = {"a2": 90, "a4": -90}
DEWAR = {"name": "dewar", "cylinder": {"base_m": [-1.0, -4.0, 0.0], "radius_m": 0.3, "height_m": 1.5}}


def test_health_and_status(client):
    assert client.health() == "SERVING"
    s = client.get_status()
    assert isinstance(s, tasguard.Status)
    assert s.serving and s.instrument and s.build_version
    assert s.versions.obstacles_etag and s.versions.roadmap_version >= 1
    assert s.rebuild_state in ("idle", "building")
    assert s.obstacle_count == len(client.get_obstacles())


def test_health_unknown_service(client):
    assert client.health(service="no.such.Service") == "SERVICE_UNKNOWN"


def test_validate_move_refused_is_a_verdict_not_an_error(client):
    v = client.validate_move(START, {"a4": -175})
    assert isinstance(v, tasguard.Verdict)
    assert not v.safe and not v
    assert v.outcome == "contact"
    assert v.contact is not None and len(v.contact.bodies) == 2
    assert set(v.contact.pose) == {"a1", "a2", "a3", "a4", "a5", "a6"}
    assert 0 < v.contact.fraction < 1
    assert v.last_safe_pose is not None
    assert v.duration_s > 0 and v.versions.obstacles_etag
    with pytest.raises(Exception):
        v.safe = True  # frozen


def test_validate_move_safe_and_modes(client):
    v = client.validate_move(START, {"a4": -60})
    assert v.safe and v.outcome == "safe" and v.contact is None and v.min_clearance_m > 0
    seq = client.validate_move(START, {"a2": 95, "a4": -60}, mode="sequential", order=["a4", "a2"],
                               speeds={"a4": 2.0})
    assert seq.safe
    lin = client.validate_move({"a2_deg": 90, "a4_deg": -90}, {"a4_deg": -60}, mode="linear")
    assert lin.safe


def test_validate_moves_in_order(client):
    verdicts = client.validate_moves([
        {"start": START, "target": {"a4": -60}},
        (START, {"a4": -175}),
        {"start": START, "target": {"a4": -70}, "mode": "linear"},
    ])
    assert [v.safe for v in verdicts] == [True, False, True]
    assert all(v.versions.obstacles_etag for v in verdicts)


def test_nan_names_the_field(client):
    with pytest.raises(tasguard.InvalidArgument) as e:
        client.validate_move(START, {"a4": math.nan})
    assert e.value.field == "command.target.a4_deg"
    assert e.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert isinstance(e.value, GuardError) and isinstance(e.value, ValueError)


def test_field_of_batch_command(client):
    with pytest.raises(tasguard.GuardError) as e:
        client.validate_moves([(START, {"a4": -60}), (START, {"a4": math.inf})])
    assert e.value.field and "a4_deg" in e.value.field and "commands" in e.value.field


def test_out_of_limits_is_out_of_range_or_invalid(client):
    with pytest.raises((tasguard.OutOfRange, tasguard.InvalidArgument)) as e:
        client.validate_move(START, {"a4": 100000})
    assert e.value.field and e.value.field.endswith("a4_deg")


def test_local_validation_of_keys(client):
    with pytest.raises(tasguard.InvalidArgument) as e:
        client.validate_move(START, {"a9": 1})
    assert e.value.field == "command.target.a9"
    with pytest.raises(tasguard.InvalidArgument):
        client.validate_move(START, {"a4": -60}, mode="sideways")
    with pytest.raises(tasguard.InvalidArgument):
        client.plan_path(START, {"a4": -60}, export="pdf")
    with pytest.raises(tasguard.InvalidArgument):
        client.compute_angles()


def test_plan_path_with_export(client):
    p = client.plan_path({"a2": 90, "a4": 90}, {"a2": 90, "a4": -90}, export="nicos")
    assert isinstance(p, tasguard.Plan)
    assert p.found and p.outcome == "found"
    assert len(p.waypoints) >= 2
    assert p.waypoints[0]["a4"] == pytest.approx(90) and p.waypoints[-1]["a4"] == pytest.approx(-90)
    assert p.length_deg > 0 and p.travel_time_s > 0
    assert "maw(" in p.export_text
    c = client.plan_path({"a2": 90, "a4": 90}, {"a2": 90, "a4": -90}, strategy="clearance", export="csv")
    assert c.found and c.min_clearance_deg >= p.min_clearance_deg - 1e-9
    d = client.plan_path(START, {"a4": -60})
    assert d.found and d.direct


def test_plan_path_blocked_goal(client):
    p = client.plan_path(START, {"h": 1, "k": 0, "l": 0, "energy_mev": 0})
    assert not p.found and p.outcome in ("goal_blocked", "no_path") and p.reason


def test_evaluate_targets(client):
    ev = client.evaluate_targets(START, [{"a4": -60}, {"a4": -175}, {"h": 1, "k": 0, "l": 0, "energy_mev": 0}])
    assert isinstance(ev, tasguard.Evaluations) and len(ev) == 3
    assert ev[0].reachable and ev[0].safe_directly and ev[0].path_travel_time_s > 0
    assert not ev[1].safe_directly
    assert not ev[2].reachable and ev[2].reason
    assert ev[2].target_angles and "a4" in ev[2].target_angles
    assert ev.versions.obstacles_etag
    # The clearance of what is costed: the direct move's, as ValidateMove measures it.
    direct = client.validate_move(START, {"a4": -60})
    assert ev[0].min_clearance_m == pytest.approx(direct.min_clearance_m) and direct.min_clearance_m > 0
    no_plan = client.evaluate_targets(START, [{"a4": -60}], plan_paths=False)
    assert no_plan[0].safe_directly


def test_compute_angles_both_ways(client):
    fwd = client.compute_angles(hkle={"h": 1, "k": 0, "l": 0, "energy_mev": 0})
    assert set(fwd.angles) == {"a1", "a2", "a3", "a4", "a5", "a6"}
    assert fwd.ki_per_angstrom == pytest.approx(fwd.kf_per_angstrom)
    back = client.compute_angles(angles=fwd.angles)
    assert back.hkle["h"] == pytest.approx(1, abs=1e-6)
    assert back.hkle["energy_mev"] == pytest.approx(0, abs=1e-6)
    # From angles, the ki and kf that a2 and a6 give.
    assert (back.ki_per_angstrom, back.kf_per_angstrom) == pytest.approx(
        (fwd.ki_per_angstrom, fwd.kf_per_angstrom))
    kf = client.compute_angles(hkle={"h": 1, "k": 0, "l": 0, "energy_mev": 0}, kf=1.5)
    assert kf.kf_per_angstrom == pytest.approx(1.5)
    # One held wave number at most, and none with angles: refused, naming the field.
    with pytest.raises(tasguard.InvalidArgument) as e:
        client.compute_angles(hkle={"h": 1, "k": 0, "l": 0, "energy_mev": 0}, ki=2.6, kf=1.5)
    assert e.value.field == "ki_per_angstrom"
    with pytest.raises(tasguard.InvalidArgument) as e:
        client.compute_angles(angles=fwd.angles, kf=1.5)
    assert e.value.field == "kf_per_angstrom"


def test_compute_angles_unreachable_hkle(client):
    with pytest.raises((tasguard.OutOfRange, tasguard.InvalidArgument)) as e:
        client.compute_angles(hkle={"h": 50, "k": 0, "l": 0, "energy_mev": 0})
    assert e.value.field


def test_render_config_space(client):
    png = client.render_config_space()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with_path = client.render_config_space({"a2": 90, "a4": 90}, {"a2": 90, "a4": -90}, width_px=400, height_px=300)
    assert with_path[:4] == b"\x89PNG"
    with pytest.raises(tasguard.OutOfRange) as e:
        client.render_config_space(width_px=10)
    assert e.value.field and "width" in e.value.field


def test_obstacles_round_trip_open_daemon(daemon, wait_for):
    c = daemon.client()
    before = c.get_obstacles()
    assert isinstance(before, tasguard.Obstacles) and before.etag
    assert all(o.shape in ("box", "cylinder", "sphere", "capsule") for o in before)
    dry = c.update_obstacles(add=[DEWAR], validate_only=True, probe_poses=[START, {"a2": 90, "a4": -60}])
    assert not dry.applied and dry.etag_before == before.etag and dry.etag_after != before.etag
    assert c.get_obstacles().etag == before.etag
    r = c.update_obstacles(add=[DEWAR], expected_etag=before.etag, request_id="add-dewar-1")
    assert r.applied and r.obstacles_version == before.versions.obstacles_version + 1
    again = c.update_obstacles(add=[DEWAR], expected_etag=before.etag, request_id="add-dewar-1")
    assert again.replayed and again.etag_after == r.etag_after
    after = c.get_obstacles()
    assert "dewar" in after.names() and after.etag == r.etag_after
    dewar = [o for o in after if o.name == "dewar"][0]
    assert dewar.to_dict()["cylinder"]["radius_m"] == pytest.approx(0.3)
    with pytest.raises(tasguard.FailedPrecondition) as e:
        c.update_obstacles(remove=["dewar"], expected_etag=before.etag)
    assert e.value.code == grpc.StatusCode.FAILED_PRECONDITION
    moved = c.update_obstacles(move=[("dewar", [0.5, 0.0, 0.0])])
    assert moved.applied
    cyl = [o for o in c.get_obstacles() if o.name == "dewar"][0]
    assert cyl.params["base_m"][0] == pytest.approx(-0.5)
    rep = c.update_obstacles(replace=[{"name": "dewar", "obstacle": {
        "name": "dewar", "sphere": {"center": {"x_m": -1, "y_m": -4, "z_m": 0.5}, "radius_m": 0.4}}}])
    assert rep.applied
    assert [o.shape for o in c.get_obstacles() if o.name == "dewar"] == ["sphere"]
    gone = c.update_obstacles(remove=["dewar"])
    assert gone.applied and "dewar" not in c.get_obstacles().names()
    with pytest.raises(tasguard.GuardError) as e:
        c.update_obstacles(remove=["no such obstacle"])
    assert e.value.code in (grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND,
                            grpc.StatusCode.FAILED_PRECONDITION)
    with pytest.raises(tasguard.InvalidArgument) as e:
        c.update_obstacles(add=[{"name": "bad", "sphere": {"center_m": [0, 0, 0], "radius_m": -1}}],
                           validate_only=True)
    assert e.value.field and "radius" in e.value.field
    c.close()


def test_token_required(token_daemon):
    anon = token_daemon.client(token=None)
    assert anon.get_status().serving  # reads are open
    with pytest.raises(tasguard.Unauthenticated) as e:
        anon.update_obstacles(add=[DEWAR], validate_only=True)
    assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
    wrong = token_daemon.client(token="wrong")
    with pytest.raises(tasguard.PermissionDenied):
        wrong.update_obstacles(add=[DEWAR], validate_only=True)
    good = token_daemon.client()
    r = good.update_obstacles(add=[DEWAR], validate_only=True)
    assert not r.applied and r.etag_after
    for c in (anon, wrong, good):
        c.close()


def test_watch_sees_obstacle_update(daemon):
    c = daemon.client()
    events = []
    stream = c.watch_events()
    first = next(stream)
    assert isinstance(first, tasguard.StatusEvent) and first.status.serving

    def reader():
        for ev in stream:
            events.append(ev)
            if isinstance(ev, tasguard.RebuildFinishedEvent):
                break

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    time.sleep(0.2)
    name = "watch-probe"
    r = c.update_obstacles(add=[{"name": name, "sphere": {"center_m": [5, 5, 0.5], "radius_m": 0.2}}])
    th.join(timeout=30)
    stream.cancel()
    changed = [e for e in events if isinstance(e, tasguard.ObstaclesChangedEvent)]
    assert changed and changed[0].obstacles_version == r.obstacles_version
    assert changed[0].obstacles_etag == r.etag_after
    assert any(isinstance(e, tasguard.RebuildFinishedEvent) for e in events)
    c.update_obstacles(remove=[name])
    c.close()


def test_watch_cancel_ends_iteration(client):
    with client.watch_events() as stream:
        assert next(stream).kind == "status"
    assert list(stream) == []


def test_daemon_down_is_unreachable():
    from conftest import free_port
    c = tasguard.GuardClient(f"127.0.0.1:{free_port()}", timeout_s=1, retries=2, backoff_s=0.05)
    for call in (c.get_status, c.health, c.get_obstacles, lambda: c.validate_move(START, {"a4": -60})):
        with pytest.raises(tasguard.Unreachable) as e:
            call()
        assert "\n" not in str(e.value) and "unreachable" in str(e.value)
        assert isinstance(e.value, tasguard.Unavailable)
    with pytest.raises(tasguard.Unreachable):
        c.update_obstacles(remove=["x"])
    c.close()


def test_retry_only_idempotent_calls(monkeypatch):
    c = tasguard.GuardClient("127.0.0.1:1", retries=3, backoff_s=0.0)
    calls = []

    class FakeErr(grpc.RpcError):
        def code(self):
            return grpc.StatusCode.UNAVAILABLE

        def details(self):
            return "road map rebuilding, retry in 1 s"

        def trailing_metadata(self):
            return ()

    def flaky(req, timeout=None, metadata=None):
        calls.append(timeout)
        if len(calls) < 3:
            raise FakeErr()
        return "ok"

    assert c._call(flaky, None) == "ok" and len(calls) == 3 and calls[0] == c.timeout_s
    calls.clear()
    with pytest.raises(tasguard.Unavailable) as e:
        c._call(flaky, None, idempotent=False)
    assert len(calls) == 1 and not isinstance(e.value, tasguard.Unreachable)

    class BadArg(FakeErr):
        def code(self):
            return grpc.StatusCode.INVALID_ARGUMENT

        def details(self):
            return "goal.angles.a2_deg: out of limits"

    def bad(req, timeout=None, metadata=None):
        calls.append(1)
        raise BadArg()

    calls.clear()
    with pytest.raises(tasguard.InvalidArgument) as e:
        c._call(bad, None)
    assert len(calls) == 1 and e.value.field == "goal.angles.a2_deg"  # parsed from the message prefix
    c.close()


def test_get_axis_ranges(client):
    """Each axis' free interval at the current pose and at a given one; bad poses name their field."""
    r = client.get_axis_ranges()
    assert not r.collides and len(r.ranges) == 6 and r.pose["a4"] == -90
    a4 = r["a4"]
    assert r["stt"] is a4 and a4.value_deg == -90
    # a4 runs up to the contact of the monochromator shielding at 112.75 deg.
    assert a4.upper.bound == "contact" and "monochromator shielding" in a4.upper.bodies
    assert 112.75 - 0.1 < a4.upper.deg < 112.75
    assert a4.allows(100) and not a4.allows(113)
    assert r["a3"].upper.bound == "endless" and r.resolution_deg > 0
    # The reported end is a move the guard calls safe, and a little further is not.
    assert client.validate_move(r.pose, {"a4": a4.upper.deg}).safe
    assert not client.validate_move(r.pose, {"a4": a4.upper.deg + 0.1}).safe
    assert r.versions.obstacles_etag == client.get_obstacles().versions.obstacles_etag
    # A given pose (unset axes from the current one), a touching pose, bad poses.
    assert client.get_axis_ranges({"a4": 0})["a4"].value_deg == 0
    stuck = client.get_axis_ranges({"a4": 125})
    assert stuck.collides and all(x.interval == (x.value_deg, x.value_deg) for x in stuck.ranges)
    assert stuck["a4"].upper.bound == "collision" and stuck["a4"].upper.bodies
    with pytest.raises(tasguard.OutOfRange) as e:
        client.get_axis_ranges({"a6": 200})
    assert e.value.field == "pose.a6_deg"
    with pytest.raises(tasguard.InvalidArgument) as e:
        client.get_axis_ranges({"a9": 1})
    assert e.value.field == "pose.a9"


def test_mesh_and_hull_obstacles_are_read():
    """An instrument file may hold mesh and hull obstacles: listing them must not fail."""
    from tasguard.client import obstacle_from_pb
    from tasguard.v1 import guard_pb2 as pb

    hull = pb.Obstacle(name="rock", hull=pb.Hull(points_m=[0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1]))
    o = obstacle_from_pb(hull)
    assert o.shape == "hull" and o.params["points_m"] == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    mesh = pb.Obstacle(name="tet", mesh=pb.Mesh(vertices_m=[0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                triangles=[0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
                                                offset=pb.Vec3(x_m=1, y_m=2, z_m=0), yaw_deg=30))
    m = obstacle_from_pb(mesh)
    assert m.shape == "mesh" and len(m.params["vertices_m"]) == 4 and m.params["triangles"][1] == [0, 1, 3]
    assert m.params["offset_m"] == [1, 2, 0] and m.params["yaw_deg"] == 30
