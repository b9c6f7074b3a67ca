"""The watcher and the gate together, in real NICOS against the real daemon: a STOP raises (maw
and scans stop), a motor that starts late is watched and counted as moving, a slow link does not
stop every move. The pillar instrument of test_nicos_watch (mtt and stt at 3 deg/s): mtt stuck
near 90 while stt turns to -110 swings the analyser into the pillar.
"""
import threading
import time

import pytest

import nicos_harness as h
from nicos.commands.device import maw, move
from nicos.core import MoveError, status
from tasguard.nicos.gate import CollisionStop
from test_nicos_watch import SPEED, SPEEDS, TARGET, busy, pillar_daemon, pose, wait_idle  # noqa: F401

LATE_S = 6.0  # longer than the 5 s after which the old watcher gave up


def late_setup(setups):
    """The demo with mtt and stt as LateMotors: idle for LATE_S after start(), then moving."""
    demo = open(f"{setups}/tasguard_demo.py").read()
    for name in ("mtt", "stt"):
        demo = demo.replace(f"    {name} = motor(", f"    {name} = late(")
    demo = demo.replace("\n\ndevices = dict(", """

def late(description, limits, curvalue, speed):
    return device('nicos_harness.LateMotor', description = description, unit = 'deg', abslimits = limits,
                  curvalue = curvalue, speed = speed, precision = 0.001)


devices = dict(""")
    h.write_setup(setups, "late", demo)


@pytest.fixture
def session_on(pillar_daemon, tmp_path):  # noqa: F811
    def load(name="tasguard_demo", address=None, extra=None):
        setups = h.shipped_setups(str(tmp_path), address or pillar_daemon.target, rpctimeout=5.0,
                                  demo_replace=SPEEDS)
        late_setup(setups)
        if extra:
            extra(setups)
        s = h.load(setups, name, instant=False)
        for n in h.AXIS_DEVICES:
            h.dev(n)._base_loop_delay = 0.02
        return h.dev("tasguard")
    yield load
    for n in h.AXIS_DEVICES:
        try:
            h.dev(n).stop()
        except Exception:
            pass
    h.unload()


def stall_mtt_after(seconds):
    def stall():
        deadline = time.monotonic() + 30
        while h.dev("mtt").status(0)[0] != status.BUSY and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(seconds)
        h.dev("mtt").stop()
    t = threading.Thread(target=stall, daemon=True)
    t.start()
    return t


def assert_clear_of_the_pillar(pillar_daemon):  # noqa: F811
    end = pose()
    with pillar_daemon.client() as c:
        here = c.validate_move(end, {"a4": end["a4"]})
        assert here.safe, here.reason
        on = c.validate_move(end, {"a4": TARGET["stt"]})
    assert not on.safe and "pillar" in on.contact.bodies, on.reason  # it was stopped in time
    return end


def test_a_stop_raises_in_maw(session_on, pillar_daemon):  # noqa: F811
    guard = session_on()
    stall_mtt_after(0.5)
    with pytest.raises(MoveError, match="collision monitor STOP") as exc:
        maw(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
    assert isinstance(exc.value, CollisionStop)
    assert wait_idle()
    assert guard.watcher.stopped is not None
    assert_clear_of_the_pillar(pillar_daemon)


def test_a_stop_ends_the_scan(session_on, pillar_daemon, tmp_path):  # noqa: F811
    from nicos.commands.scan import scan
    from test_nicos_moves import EXP_SETUP

    guard = session_on("exp", extra=lambda d: h.write_setup(d, "exp", EXP_SETUP.format(dataroot=str(tmp_path))))
    stall_mtt_after(0.5)
    with pytest.raises(MoveError, match="collision monitor STOP"):
        scan([h.dev("mtt"), h.dev("stt")], [TARGET["mtt"], TARGET["stt"]], [1, -1], 3)
    assert wait_idle()
    assert guard.watcher.stopped is not None
    end = pose()
    assert end["a2"] < 100 and end["a4"] > -111  # no later point was started
    with pillar_daemon.client() as c:
        assert c.validate_move(end, {"a4": end["a4"]}).safe


def test_a_late_motor_is_watched_and_counted_as_moving(session_on, pillar_daemon):  # noqa: F811
    guard = session_on("late")
    move(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
    assert busy("mtt", "stt") == []  # both idle: their motion has not begun
    # a move of stt elsewhere meanwhile is checked with the late axes' motion to their targets
    assert set(guard._pose()[1]) == {"a2", "a4"}
    stall_mtt_after(0.5)  # once moving, mtt stalls while stt carries on
    deadline = time.monotonic() + LATE_S + 20
    while guard.watcher.stopped is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert guard.watcher.stopped is not None, "the late move was not watched"
    assert wait_idle()
    assert_clear_of_the_pillar(pillar_daemon)


def test_a_slow_link_does_not_stop_a_nominal_move(session_on, pillar_daemon):  # noqa: F811
    proxy = h.Proxy(pillar_daemon.target, delay_s=0.35)  # slower than watchtimeout (0.3 s)
    try:
        guard = session_on(address=proxy.address)
        maw(h.dev("mtt"), 92, h.dev("stt"), -92)  # approved with the measured round trip
        w = guard.watcher
        assert w.join(30)
        assert w.stopped is None, w.stopped
        assert h.dev("stt").read(0) == pytest.approx(-92, abs=0.01)
        assert guard.link_rtt() > 0.3
    finally:
        proxy.close()
