"""tasguard.nicos in real NICOS (a plain Session, the shipped setups, VirtualMotors, a GuardedTAS)
against the real daemon: which moves pass, which are refused, and that nothing moves when refused.

Sketch of the default instrument (daemon's embedded file), seen from above: the monochromator at
mtt = 90 sends the beam to the sample; the sample-analyser arm at stt = -90. stt -> -175 swings
the analyser into the monochromator shielding; mtt -> 60 with stt -> 60 together fold the arms
into each other, each alone is safe.
"""
import pytest

import nicos_harness as h
from nicos.commands.device import maw, move, rmaw
from nicos.core import LimitError, NicosError


@pytest.fixture(scope="module")
def setups(daemon, tmp_path_factory):
    return h.shipped_setups(str(tmp_path_factory.mktemp("setups")), daemon.target, rpctimeout=5.0)


@pytest.fixture
def demo(setups):
    s = h.load(setups)
    yield s
    h.unload()


EXP_SETUP = """
description = 'the demo with an experiment, for scans'
includes = ['tasguard_demo']
sysconfig = dict(experiment = 'Exp', datasinks = [])
devices = dict(
    Sample = device('nicos.devices.sample.Sample'),
    Exp = device('nicos.devices.experiment.Experiment', dataroot = {dataroot!r}, sample = 'Sample',
                 sendmail = False, serviceexp = 'service', elog = False),
)
"""


def assert_no_collision(client, pose):
    """The daemon as oracle: the pose ({device: physical deg}, no offsets) touches nothing."""
    angles = {h.AXIS_OF[n]: v for n, v in pose.items()}
    verdict = client.validate_move(angles, {"a4": angles["a4"]})
    assert verdict.safe, f"{pose}: {verdict.reason}"


def refused(excinfo):
    return str(excinfo.value)


def test_safe_moves_pass(demo):
    maw(h.dev("stt"), -60)
    assert h.positions(["stt"]) == {"stt": -60}
    maw("mtt", 85, "stt", -70)  # names, as typed at the prompt
    assert h.positions(["mtt", "stt"]) == {"mtt": 85, "stt": -70}
    rmaw(h.dev("stt"), -5)
    assert h.dev("stt").read(0) == pytest.approx(-75)


def test_unsafe_move_is_refused_with_the_guards_reason_and_nothing_moves(demo):
    before = h.positions()
    with pytest.raises(LimitError) as exc:
        maw(h.dev("stt"), -175)
    why = refused(exc)
    assert "moving to -175.000 deg is not allowed: collision guard refuses stt -> -175 deg: " in why
    assert "would touch" in why  # the daemon's reason, passed on
    assert h.positions() == before
    with pytest.raises(LimitError):
        h.dev("stt").start(-175)  # dev.start: the same check
    with pytest.raises(LimitError):
        h.dev("stt")(-175)
    assert h.positions() == before


def test_two_axes_that_collide_only_together_are_refused_as_one_command(demo):
    stt, mtt = h.dev("stt"), h.dev("mtt")
    assert stt.isAllowed(60) == (True, "") and mtt.isAllowed(60) == (True, "")  # each alone is fine
    before = h.positions()
    with pytest.raises(LimitError) as exc:
        maw(mtt, 60, h.dev("ath"), 44, stt, 60)
    why = refused(exc)
    assert "mtt -> 60 deg" in why and "ath -> 44 deg" in why and "stt -> 60 deg" in why
    assert "would touch" in why
    assert h.positions() == before
    with pytest.raises(LimitError):
        move(mtt, 60, stt, 60)  # move (no wait): the same
    assert h.positions() == before


def test_guard_device_moves_and_refuses_as_a_whole(demo):
    guard = h.dev("tasguard")
    with pytest.raises(LimitError, match="would touch"):
        maw(guard, {"mtt": 60, "stt": 60})
    ok, why = guard.isAllowed({"mtt": 60, "stt": 60})
    assert not ok and "would touch" in why
    ok, why = guard.isAllowed({"phi": 1})
    assert not ok and "phi: not an axis of tasguard" in why
    maw(guard, {"stt": -60, "mtt": 89})
    assert h.positions(["stt", "mtt"]) == {"stt": -60, "mtt": 89}


def test_a_refused_move_leaves_no_state(demo):
    stt = h.dev("stt")
    with pytest.raises(LimitError):
        maw(stt, -175, h.dev("mtt"), 60)
    assert stt.isAllowed(60) == (True, "")  # mtt never moved; only stt is checked now
    maw(stt, 60)
    assert h.positions(["stt", "mtt"]) == {"stt": 60, "mtt": 90}
    # and an approved command does not approve the next one
    with pytest.raises(LimitError, match="would touch"):
        maw(stt, -175)


def test_tas_move_checks_all_six_angles_before_anything_starts(demo, daemon):
    tas = h.dev("tas")
    before = h.positions()
    maw(tas, [1, 0, 0, 0])
    after = h.positions()
    assert tas.read(0) == pytest.approx([1, 0, 0, 0], abs=1e-4)
    assert after["stt"] != before["stt"] and after["sth"] != before["sth"]
    # a Q the sample arm cannot reach without hitting the monochromator shielding
    with pytest.raises(LimitError) as exc:
        maw(tas, [2.5, 0, 0, 0])
    why = refused(exc)
    assert "collision guard refuses" in why and "would touch" in why
    for name in ("stt", "sth", "mtt", "mth", "att", "ath"):
        assert f"{name} -> " in why  # one drive command with all six
    assert h.positions() == after  # nothing started


def test_tas_move_is_refused_when_a_crystal_axis_is_out_of_its_limits(demo):
    # TAS.doIsAllowed checks only the two-theta axes; GuardedTAS checks mth/ath before any start
    mth = h.dev("mth")
    mth.userlimits = (44, 46)
    before = h.positions()
    with pytest.raises(LimitError, match=r"mth -> .*limits are \[44"):
        maw(h.dev("tas"), [1, 0, 0, 5])  # E = 5 meV moves the monochromator, mth out of (44, 46)
    assert h.positions() == before


def test_monochromator_move_checks_both_of_its_axes_as_one(demo):
    mono = h.dev("mono")
    maw(mono, 1.2)  # mtt 102.6, mth 51.3
    assert mono.read(0) == pytest.approx(1.2, abs=1e-4)
    before = h.positions()
    with pytest.raises(LimitError) as exc:
        maw(mono, 5.392)  # mtt -> 20 swings the analyser shielding into the south wall
    why = refused(exc)
    assert "mth -> 10" in why and "mtt -> 20" in why and "would touch" in why
    assert h.positions() == before


def test_offset_adjusted_axis_is_checked_at_its_physical_angle(demo):
    stt = h.dev("stt")
    stt.offset = -40  # as adjust(stt, ...) would: the user value is physical - offset
    assert stt.read(0) == pytest.approx(-50) and h.physical("stt") == pytest.approx(-90)
    # user -50 -> -100 is physical -90 -> -140: the arm hits the shielding
    with pytest.raises(LimitError, match="would touch"):
        maw(stt, -100)
    assert h.physical("stt") == pytest.approx(-90)
    maw(stt, -20)  # physical -60: safe
    assert h.physical("stt") == pytest.approx(-60)
    stt.offset = 0
    maw(stt, -100)  # physical -100, with no offset: safe
    assert h.physical("stt") == pytest.approx(-100)
    # a TAS move too: Q = 2.2 drives stt to -112.4 (user); with offset -40 that is physical -152.4
    maw(stt, -90)
    stt.offset = -40
    with pytest.raises(LimitError, match="would touch"):
        maw(h.dev("tas"), [2.2, 0, 0, 0])
    assert h.physical("stt") == pytest.approx(-90)
    stt.offset = 0
    maw(h.dev("tas"), [2.2, 0, 0, 0])
    assert h.physical("stt") == pytest.approx(-112.4, abs=0.1)


def test_planned_path_driven_through_the_guard(demo, client):
    import tasguard.integrations.nicos as tin

    stt = h.dev("stt")
    stt.offset = 10  # the path is physical; the guard converts it to user values
    start = {a: h.physical(n) for n, a in tin.TAS_MOTORS.items()}
    plan = client.plan_path(start, {**start, "a2": 60, "a4": 60})
    assert plan.found and not plan.direct
    n = tin.run_path(plan, maw, guard=h.dev("tasguard"))
    assert n >= 2
    assert h.physical("stt") == pytest.approx(60, abs=1e-6) and h.physical("mtt") == pytest.approx(60, abs=1e-6)
    with pytest.raises(NicosError):
        maw(stt, -175 - 10)  # still guarded afterwards


def test_scan_of_two_axes_checks_each_start_against_what_really_moves(setups, tmp_path, client):
    """Each point: a device is started only when what then really moves is safe (mtt and stt
    together fold the arms into each other from point 2 on; NICOS goes on after a refused start,
    and stt alone may then go where it is safe alone). The daemon is the oracle of every pose."""
    from nicos.commands.scan import scan
    from nicos.devices.generic import VirtualMotor

    h.write_setup(setups, "exp", EXP_SETUP.format(dataroot=str(tmp_path)))
    seen = []
    orig = VirtualMotor.doStart  # what really starts, below the guard's gate (patched before the load)

    def record(self, pos):
        orig(self, pos)
        seen.append(h.positions())

    VirtualMotor.doStart = record
    try:
        h.load(setups, "exp")
        mtt, stt = h.dev("mtt"), h.dev("stt")
        scan([mtt, stt], [90, -90], [-10, 50], 4)
    finally:
        VirtualMotor.doStart = orig
        h.unload()
    assert seen
    for pose in seen:
        assert_no_collision(client, pose)


def test_one_rpc_per_command(demo):
    guard = h.dev("tasguard")
    real = guard._checker.client
    calls = []

    class Counting:  # the real client, its checks counted
        def validate_move(self, *a, **kw):
            calls.append(a)
            return real.validate_move(*a, **kw)

        def monitor(self, *a, **kw):  # the motion watcher's stream, not a check
            return real.monitor(*a, **kw)

    guard._checker.client = Counting()
    try:
        maw(h.dev("tas"), [1, 0, 0, 0])
        assert len(calls) == 1 and len(calls[0][1]) == 6  # all six targets at once
        with pytest.raises(LimitError):
            maw(h.dev("mtt"), 60, h.dev("ath"), 44, h.dev("stt"), 60)
        assert len(calls) == 2
        maw(h.dev("stt"), -60)
        assert len(calls) == 3 and calls[-1][1] == {"a4": -60.0}
    finally:
        guard._checker.client = real


def test_devices_that_move_several_axes_are_checked_as_one_command(setups):
    h.write_setup(setups, "compound", """
description = 'the demo with devices that move two axes each'
includes = ['tasguard_demo']
devices = dict(
    arms = device('nicos.devices.generic.MultiSwitcher', moveables = ['mtt', 'stt'], precision = [0.01, 0.01],
                  mapping = {'home': [90, -90], 'near': [89, -80], 'fold': [60, 60]}, unit = ''),
    pair = device('nicos_harness.PairMover', first = 'mtt', second = 'stt'),
)
""")
    h.load(setups, "compound")
    try:
        before = h.positions()
        # a MultiSwitcher starts its moveables one after the other: mtt would be driving already
        with pytest.raises(LimitError, match="mtt -> 60 deg, stt -> 60 deg.*would touch"):
            maw(h.dev("arms"), "fold")
        assert h.positions() == before
        maw(h.dev("arms"), "near")
        assert h.positions(["mtt", "stt"]) == {"mtt": 89, "stt": -80}
        maw(h.dev("arms"), "home")
        with pytest.raises(LimitError, match="would touch"):
            maw(h.dev("pair"), (60, 60))  # its doStart calls move(mtt, 60, stt, 60)
        assert h.positions() == before
        maw(h.dev("pair"), (89, -80))
        assert h.positions(["mtt", "stt"]) == {"mtt": 89, "stt": -80}
    finally:
        h.unload()
