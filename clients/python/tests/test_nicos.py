"""tasguard.integrations.nicos (no NICOS needed): the one-command check against the real daemon, its
fail-closed cases, and planned paths as maw calls. The NICOS devices (tasguard.nicos) are tested in
real NICOS: test_nicos_moves.py, test_nicos_failclosed.py, test_nicos_latency.py. No fake NICOS is
needed anywhere: everything the devices do runs in a plain NICOS Session."""
import importlib.util
import subprocess
import sys

import pytest

import tasguard
from tasguard import types as t
from tasguard.integrations import nicos as tn

POSE = {"a1": 45, "a2": 90, "a3": 45, "a4": -90, "a5": 45, "a6": 90}  # the default instrument's pose
START = {"a2": 90, "a4": -90}
GOAL = {"a2": 60, "a4": 60}


class Recording:
    """Wraps a client (or nothing) and records the validate_move calls."""

    def __init__(self, inner=None, error=None):
        self.inner, self.error, self.calls = inner, error, []

    def validate_move(self, start, target, mode="simultaneous", **kw):
        self.calls.append((dict(start), dict(target), mode, kw.get("timeout_s")))
        if self.error is not None:
            raise self.error
        return self.inner.validate_move(start, target, mode=mode, **kw)

    def close(self):
        pass


def closed_port_address():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"


# --- one drive command against the real daemon ------------------------------------------------------
def test_one_command_safe_and_refused_with_the_daemons_reason(client):
    c = tn.MoveChecker(client)
    assert c.check(POSE, {"a4": -60}, "stt -> -60 deg") == (True, "")
    ok, why = c.check(POSE, {"a4": -175}, "stt -> -175 deg")
    assert not ok
    assert why.startswith("collision guard refuses stt -> -175 deg: ")
    assert "would touch" in why  # the daemon's own reason, passed on
    ok, why = c.check(POSE, GOAL, "mtt -> 60 deg, stt -> 60 deg")  # each alone is safe, together not
    assert not ok and "would touch" in why
    assert c.check(POSE, {}, "nothing") == (True, "")  # nothing moves


def test_the_rpc_gets_what_is_left_of_the_deadline(client):
    now = [100.0]
    rec = Recording(client)
    c = tn.MoveChecker(rec, deadline_s=2.0, clock=lambda: now[0])
    assert c.check(POSE, {"a4": -60}, "x", started_at=99.5)[0]
    assert rec.calls[-1][3] == pytest.approx(1.5)  # half a second already spent by the caller
    ok, why = c.check(POSE, {"a4": -60}, "stt -> -60 deg", started_at=97.0)
    assert not ok and "no time left of the 2 s deadline" in why
    assert len(rec.calls) == 1


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), None, "abc", True])
def test_bad_values_are_refused_without_asking(bad):
    rec = Recording()
    c = tn.MoveChecker(rec)
    ok, why = c.check(POSE, {"a4": bad}, "stt")
    assert not ok and "target of a4" in why and "not a finite number" in why
    ok, why = c.check({**POSE, "a2": bad}, {"a4": -60}, "stt")
    assert not ok and "current position of a2" in why
    assert rec.calls == []


def test_missing_pose_and_unknown_axes_are_refused_without_asking():
    rec = Recording()
    c = tn.MoveChecker(rec)
    ok, why = c.check(START, {"a4": -60}, "stt -> -60 deg")
    assert not ok and "current position of a1, a3, a5, a6 unknown" in why  # never the daemon's pose
    ok, why = c.check(POSE, {"a7": 1}, "x")
    assert not ok and "a7 is not a tasguard axis" in why
    assert rec.calls == []


def test_unreachable_daemon_and_any_error_refuse():
    addr = closed_port_address()
    with tasguard.GuardClient(addr, timeout_s=1, retries=0) as cl:
        ok, why = tn.MoveChecker(cl).check(POSE, {"a4": -60}, "stt -> -60 deg")
    assert not ok and "unreachable" in why and addr in why and "refused until" in why
    ok, why = tn.MoveChecker(Recording(error=RuntimeError("boom"))).check(POSE, {"a4": -60}, "stt")
    assert not ok and "RuntimeError: boom" in why


def test_bad_configuration_raises():
    with pytest.raises(ValueError, match="motionmode"):
        tn.MoveChecker(None, mode="diagonal")
    with pytest.raises(ValueError, match="a7"):
        tn.checked_map({"x": "a7"})
    with pytest.raises(ValueError, match="'x' and 'y' are both mapped to a2"):
        tn.checked_map({"x": "a2", "y": "a2"})
    assert tn.describe({"stt": -175.0, "mtt": 60}) == "stt -> -175 deg, mtt -> 60 deg"


# --- planned paths as maw calls -----------------------------------------------------------------------
def test_maw_calls_match_the_daemons_nicos_export(client):
    plan = client.plan_path(START, GOAL, export="nicos")
    assert plan.found and not plan.direct and len(plan.waypoints) > 2
    calls = tn.maw_calls(plan)
    assert len(calls) >= 2
    lines = ["maw(" + ", ".join(f"{a}, {b:.4f}" for a, b in zip(c[::2], c[1::2])) + ")" for c in calls]
    assert lines == plan.export_text.strip().splitlines()
    # only changing axes, and the last call reaches the goal
    for prev, c in zip(plan.waypoints, calls):
        assert all(abs(prev[tn.TAS_MOTORS[n]] - v) > 1e-6 for n, v in zip(c[::2], c[1::2]))
    end = dict(plan.waypoints[0])
    for c in calls:
        end.update({tn.TAS_MOTORS[n]: v for n, v in zip(c[::2], c[1::2])})
    assert end["a2"] == pytest.approx(60) and end["a4"] == pytest.approx(60)


def test_run_path_calls_maw_in_order(client):
    plan = client.plan_path(START, GOAL)
    seen = []
    assert tn.run_path(plan, lambda *args: seen.append(args)) == len(seen)
    assert seen == tn.maw_calls(plan)
    seen.clear()

    class Guard:  # what run_path needs of tasguard.nicos.TasGuard: physical angles -> user values
        def user_targets(self, physical):
            return {f"dev_{axis}": value - 1.0 for axis, value in physical.items()}
    guard = Guard()
    tn.run_path(plan, lambda *args: seen.append(args), guard=guard)
    axes = {a: a for a in tasguard.AXES}
    assert seen == [(guard, guard.user_targets(step)) for step in tn.path_targets(plan, axes)]


def test_path_helpers_tolerance_map_and_refusals():
    wps = [{"a2_deg": 90, "a4_deg": -90}, {"a2_deg": 90 + 1e-9, "a4_deg": -60}, {"a2_deg": 60, "a4_deg": -60}]
    assert tn.maw_calls(wps) == [("stt", -60.0), ("mtt", 60.0)]
    assert tn.maw_calls(wps, axis_map={"s2t": "a4", "m2t": "a2"}) == [("s2t", -60.0), ("m2t", 60.0)]
    assert tn.maw_calls(wps, tolerance=1e-12)[0] == ("stt", -60.0, "mtt", 90 + 1e-9)
    with pytest.raises(ValueError, match="moves a2"):
        tn.maw_calls(wps, axis_map={"stt": "a4"})
    no_path = t.Plan("no_path", "blocked by the dewar", (), False, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="no_path: blocked by the dewar"):
        tn.run_path(no_path, lambda *a: pytest.fail("must not drive"))
    assert tn.maw_calls([{"a4": 1.0}]) == []


# --- import hygiene -----------------------------------------------------------------------------------
def test_the_client_never_imports_nicos():
    code = ("import sys, tasguard, tasguard.integrations.nicos as n\n"
            "from tasguard.integrations.nicos import *\n"
            "assert 'nicos' not in sys.modules, 'nicos imported'\n"
            "try:\n    import tasguard.nicos\nexcept ImportError as e:\n    print('IMPORTERROR', e)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    if importlib.util.find_spec("nicos") is None:
        assert "IMPORTERROR" in r.stdout  # tasguard.nicos is the NICOS module, imported by setups only
