"""guard.monitor(...) and `tasguard-ctl monitor` against the real daemon (default instrument:
a4 turning towards -175 swings the sample arm into the shielding)."""
import json

import pytest

import tasguard
from conftest import run_ctl


def sweep(n, a4_0=-120.0, v=-1.0, dt=0.05):
    """a4 (and a3 = a4/2) turning at v deg/s, sampled every dt s."""
    for k in range(n):
        t = k * dt
        a4 = a4_0 + v * t
        yield {"t_s": t, "a1": 45.0, "a2": 90.0, "a3": a4 / 2, "a4": a4, "a5": 45.0, "a6": 90.0,
               "moving": ["a3", "a4"]}


def test_context_manager_stops_the_arm_before_the_shielding(client):
    stop = None
    with client.monitor() as m:
        for s in sweep(1200):
            a = m.sample(s["t_s"], {k: s[k] for k in tasguard.AXES}, moving=s["moving"])
            assert a.t_s == s["t_s"]
            if a.stop:
                stop = (s["a4"], a)
                break
            assert a.advice == "CONTINUE", a.reason
            assert a.clearance_m > 0
    a4, a = stop
    assert a.cause == "contact_ahead", a.reason
    assert a.stop_axes == ("a3", "a4")
    assert a.time_to_contact_s is not None and a.time_to_contact_s > 0
    assert a4 > -175.0
    assert "stop a3, a4" in a.reason


def test_iterator_with_a_command_reports_the_deviation(client):
    command = {"start": {"a2": 90.0, "a4": -100.0}, "target": {"a4": -110.0}}
    samples = [{"t_s": 0.0, "a2": 90.0, "a4": -100.0}, {"t_s": 0.5, "a2": 90.0, "a4": -99.0}]
    with client.monitor(command=command, start_t_s=0.0, samples=samples) as m:
        answers = list(m)
    assert [a.t_s for a in answers] == [0.0, 0.5]
    assert answers[0].deviation_deg["a4"] == pytest.approx(0.0)
    # At 0.5 s the command has a4 near -100.1 (accelerating); the sample is 1° the wrong way.
    assert answers[1].deviation_deg["a4"] > 0.9
    assert any("off the validated trajectory" in w for w in answers[1].warnings), answers[1].warnings


def test_bad_sample_breaks_the_stream_into_a_stop(client):
    with client.monitor() as m:
        a = m.sample(0.0, {"a4": float("nan")}, moving=["a4"])
    assert a.stop and a.cause == "stream_broken"
    assert "sample.angles.a4_deg" in a.reason


def test_ctl_replays_a_recording_as_json_lines(daemon, tmp_path):
    path = tmp_path / "samples.jsonl"
    path.write_text("".join(json.dumps(s) + "\n" for s in sweep(1200)))
    r = run_ctl("--target", daemon.target, "monitor", "--from-file", str(path), "--no-pace", "--json")
    assert r.returncode == 1, r.stderr  # a STOP was advised
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert len(lines) == 1200
    for x in lines:
        assert {"t_s", "advice", "time_to_contact_s", "stopping_margin_s", "reason"} <= set(x)
    first_stop = next(i for i, x in enumerate(lines) if x["advice"] == "STOP")
    assert all(x["advice"] == "CONTINUE" for x in lines[:first_stop])
    assert all(x["advice"] == "STOP" for x in lines[first_stop:])
    assert lines[0]["time_to_contact_s"] is None or lines[0]["time_to_contact_s"] > 0


def test_ctl_command_file_and_bad_lines(daemon, tmp_path):
    cmd = tmp_path / "cmd.json"
    cmd.write_text(json.dumps({"start": {"a2Deg": 90.0, "a4Deg": -100.0}, "target": {"a4Deg": -101.0}}))
    path = tmp_path / "samples.jsonl"
    path.write_text(json.dumps({"t_s": 0.0, "a2": 90.0, "a4": -100.0}) + "\n")
    r = run_ctl("--target", daemon.target, "monitor", "--from-file", str(path), "--command-file", str(cmd),
                "--no-pace")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("t=0.000 CONTINUE"), r.stdout
    path.write_text('{"t_s": 0.0, "a7": 1.0}\n')
    r = run_ctl("--target", daemon.target, "monitor", "--from-file", str(path), "--no-pace")
    assert r.returncode == 3
    assert "samples.jsonl:1: unknown key 'a7'" in r.stderr


def test_an_obstacle_added_mid_move_is_used_from_the_next_sample(client):
    """a4 turns at -1 deg/s from -100 (a2 = 90): clear for a long while. A pillar added 3 m from
    the sample, 24.5 deg ahead of the analyser arm (its shielding, r = 1 m, touches it within 23 deg),
    is about a second ahead: the next answer is a STOP naming it."""
    pillar = {"name": "monitor-probe pillar", "cylinder": {"base_m": [-2.5277, -6.1995, 0.0], "radius_m": 0.2,
                                                           "height_m": 2.0}}

    def at(t):
        return {"a1": 45.0, "a2": 90.0, "a3": 45.0, "a4": -100.0 - t, "a5": 45.0, "a6": 90.0}
    added = False
    try:
        with client.monitor() as m:
            for k in range(6):
                a = m.sample(0.1 * k, at(0.1 * k), velocities={"a4": -1.0}, moving=["a4"])
                assert a.advice == "CONTINUE" and a.time_to_contact_s is None, a.reason
            added = client.update_obstacles(add=[pillar]).applied
            assert added
            a = m.sample(0.6, at(0.6), velocities={"a4": -1.0}, moving=["a4"])
        assert a.stop and a.cause == "contact_ahead", a.reason
        assert "monitor-probe pillar" in a.contact_bodies and a.time_to_contact_s < 2.0, a
    finally:
        if added:
            client.update_obstacles(remove=[pillar["name"]])
