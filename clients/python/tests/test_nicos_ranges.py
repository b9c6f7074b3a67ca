"""Dynamic limits in real NICOS against the real daemon's GetAxisRanges: while the instrument is
at rest, each guarded motor's own limits are its free range, so a start that does not ask the
guard (a bypass: here the motor with the guard taken out of its controllers) is refused by the
motor's own limit check; an approved move of two axes beyond them is not blocked; the user's
limits come back on the way out and are never widened.

Default instrument at its start pose: stt may travel alone down to about -134.4 (the analyser
shielding meets the monochromator shielding), mtt down to about 25.5 (the analyser shielding
meets the south wall); mtt -> 20 together with stt -> -60 is safe.
"""
import time

import pytest

import nicos_harness as h
from nicos.commands.basic import RemoveDevice
from nicos.commands.device import maw
from nicos.core import LimitError
from test_nicos_gate import assert_no_collision, physical


@pytest.fixture
def axes(daemon, tmp_path):
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False)
    s = h.load(setups, "axes")
    yield s
    h.unload()


def narrowed(name, timeout=10.0):
    """The motor's user limits once the guard has narrowed them (they differ from its abslimits)."""
    dev = h.dev(name)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if tuple(dev.userlimits) != tuple(dev.abslimits):
            return tuple(dev.userlimits)
        time.sleep(0.05)
    raise AssertionError(f"{name}: limits not narrowed within {timeout} s: {dev.userlimits}")


def test_a_start_that_bypasses_the_guard_is_refused_by_the_motors_own_limits(axes, client):
    lo, hi = narrowed("stt_mot")
    r = client.get_axis_ranges({h.AXIS_OF[n]: v for n, v in physical().items()})["a4"]
    assert (lo, hi) == pytest.approx((r.lower.deg, r.upper.deg))
    assert -140 < lo < -130 and 100 < hi < 120
    for name in ("stt_mot", "stt"):  # the guard is not asked any more (a NICOS bug, a careless script)
        h.dev(name)._controllers = set()
    with pytest.raises(LimitError, match=r"limits are \["):
        maw("stt_mot", -175)
    with pytest.raises(LimitError, match=r"limits are \["):
        maw(h.dev("stt"), -175)  # the Axis reads its limits from the motor
    assert physical()["stt"] == -90
    assert_no_collision(client)


def test_an_approved_move_of_two_axes_is_not_blocked_and_limits_follow_the_pose(axes, client):
    lo, _ = narrowed("mtt_mot")
    assert lo > 20
    maw(h.dev("mtt"), 20, h.dev("stt"), -60)  # mtt beyond its at-rest range, approved together
    assert physical()["mtt"] == 20 and physical()["stt"] == -60
    r = client.get_axis_ranges({h.AXIS_OF[n]: v for n, v in physical().items()})
    assert narrowed("stt_mot") == pytest.approx((r["a4"].lower.deg, r["a4"].upper.deg))  # around the new pose
    assert_no_collision(client)


def test_the_users_limits_are_never_widened_and_come_back(axes):
    h.dev("stt_mot").userlimits = (-150, -100)  # the user's own, narrower on one side
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and h.dev("stt_mot").userlimits[0] == -150:
        time.sleep(0.05)
    lo, hi = tuple(h.dev("stt_mot").userlimits)
    assert -140 < lo < -130 and hi == -100  # narrowed below, the user's above
    RemoveDevice("tasguard")  # on the way out: the user's limits back
    assert tuple(h.dev("stt_mot").userlimits) == (-150, -100)


def test_dynamic_limits_off(daemon, tmp_path):
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False)
    text = open(f"{setups}/tasguard.py").read()
    assert "dynamiclimits = True," in text
    h.write_setup(setups, "tasguard", text.replace("dynamiclimits = True,", "dynamiclimits = False,"))
    h.load(setups, "axes")
    try:
        time.sleep(1.0)
        assert tuple(h.dev("stt_mot").userlimits) == tuple(h.dev("stt_mot").abslimits)
    finally:
        h.unload()
