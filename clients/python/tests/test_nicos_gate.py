"""The gate in real NICOS: the check sits in every guarded motor's start, with no gap between
check and start. An instrument built as real ones are (``nicos.devices.generic.Axis`` over
``VirtualMotor``, the shipped guard and TAS setups, an ``Experiment`` for scans), the real
daemon on the default instrument; each test drives a move that would collide and asserts, with
the daemon as oracle, that the motors' real positions never collide.

Geometry of the default instrument used here: stt -> -175 swings the analyser into the
monochromator shielding; mtt -> 120 and stt -> 60 are each safe alone and collide together; with
stt at -130, mtt -> 20 alone drives the monochromator into the south wall.
"""
import re
import threading
import time

import pytest

import nicos_harness as h
from nicos import session
from nicos.commands.basic import AddSetup, CreateDevice, RemoveDevice, RemoveSetup
from nicos.commands.device import maw, move
from nicos.core import LimitError, MoveError, NicosError

MOTORS = [f"{n}_mot" for n in h.AXIS_DEVICES]


@pytest.fixture(scope="module")
def setups(daemon, tmp_path_factory):
    return h.axis_setup(str(tmp_path_factory.mktemp("setups")), daemon.target, watch=False)


@pytest.fixture
def axes(setups):
    s = h.load(setups, "axes")
    yield s
    h.unload()


def physical():
    """{axis device: motor position} (no offsets in these tests): what really is."""
    return {n: round(h.dev(f"{n}_mot" if f"{n}_mot" in session.devices else n).curvalue, 6) for n in h.AXIS_DEVICES}


def assert_no_collision(client, pose=None):
    pose = pose or physical()
    angles = {h.AXIS_OF[n]: v for n, v in pose.items()}
    verdict = client.validate_move(angles, {"a4": angles["a4"]})
    assert verdict.safe, f"the motors collide at {pose}: {verdict.reason}"


def test_the_geometry(client):
    start = {h.AXIS_OF[n]: v for n, v in h.POSE.items()}
    assert client.validate_move(start, {"a2": 120}).safe and client.validate_move(start, {"a4": 60}).safe
    assert not client.validate_move(start, {"a2": 120, "a4": 60}).safe
    assert not client.validate_move(start, {"a4": -175}).safe
    assert client.validate_move(start, {"a4": -130}).safe
    assert not client.validate_move(dict(start, a4=-130), {"a2": 20}).safe


def test_scan_with_a_device_its_limits_refuse_starts_nothing_that_collides(axes, client):
    from nicos.commands.scan import cscan, scan

    stt, mtt = h.dev("stt"), h.dev("mtt")
    maw(stt, -130)
    stt.userlimits = (-180, -100)
    scan([stt, mtt], [-60, 20], [0, 0], 1)  # stt refused by its limits; mtt alone would hit the wall
    assert physical()["mtt"] == 90 and physical()["stt"] == -130
    cscan([stt, mtt], [-60, 20], [0, 0], 1)
    assert physical()["mtt"] == 90
    assert_no_collision(client)


def test_scan_whose_later_device_is_refused_does_not_start_the_first_alone(axes, client):
    from nicos.commands.scan import scan

    stt, mtt = h.dev("stt"), h.dev("mtt")
    maw(stt, -130)
    stt.userlimits = (-180, -100)
    scan([mtt, stt], [20, -60], [0, 0], 1)  # the same, mtt first: its check knows stt will be refused
    assert physical()["mtt"] == 90
    assert_no_collision(client)


def test_scan_whose_device_fails_to_start_does_not_start_the_next_alone(setups, client, tmp_path):
    """stt's start raises a MoveError after the guard approved the pair (a disabled motor; NICOS
    goes on after it in a scan): mtt is checked again, alone, and refused."""
    from nicos.commands.scan import scan
    from nicos.core import status

    h.write_setup(setups, "plain_exp", f"""
includes = ['tasguard_demo']
sysconfig = dict(experiment = 'Exp', datasinks = [])
devices = dict(
    Sample = device('nicos.devices.sample.Sample'),
    Exp = device('nicos.devices.experiment.Experiment', dataroot = {str(tmp_path)!r}, sample = 'Sample',
                 sendmail = False, serviceexp = 'service', elog = False),
)
""")
    h.load(setups, "plain_exp")
    try:
        stt, mtt = h.dev("stt"), h.dev("mtt")
        maw(stt, -130)
        stt._setROParam("curstatus", (status.DISABLED, "switched off"))
        scan([stt, mtt], [-60, 20], [0, 0], 1)
        assert (stt.curvalue, mtt.curvalue) == (-130, 90)
        assert_no_collision(client, {n: h.dev(n).curvalue for n in h.AXIS_DEVICES})
    finally:
        h.unload()


def test_the_motor_below_the_axis_is_guarded(axes, client):
    stt, mot = h.dev("stt"), h.dev("stt_mot")
    before = physical()
    for attempt in (lambda: maw("stt_mot", -175), lambda: mot.start(-175), lambda: stt._attached_motor.start(-175),
                    lambda: stt.doStart(-175), lambda: stt._start_unchecked(-175), lambda: mot.doStart(-175)):
        with pytest.raises(LimitError, match="collision guard refuses"):
            attempt()
        time.sleep(0.05)  # an Axis' positioning thread would have started the motor by now
        assert physical() == before
    maw("stt_mot", -100)  # safe: the motor below moves when the guard allows
    assert physical()["stt"] == -100
    maw(stt, -60)
    assert physical()["stt"] == -60 and stt.read(0) == pytest.approx(-60)
    assert_no_collision(client)


@pytest.mark.parametrize("setup,motors", [("axes", ("mtt_mot", "stt_mot")), ("tasguard_demo", ("mtt", "stt"))])
def test_two_threads_cannot_both_pass(daemon, client, tmp_path, setup, motors):
    """Each check takes 0.3 s (a slow link), so the two threads' checks overlap. Axes over
    motors, and plain motors."""
    proxy = h.Proxy(daemon.target, delay_s=0.3)
    setups = h.axis_setup(str(tmp_path), proxy.address, watch=False)
    if setup == "tasguard_demo":
        text = open(f"{setups}/tasguard.py").read().replace("watchmoves = True,", "watchmoves = False,")
        h.write_setup(setups, "tasguard", text)
    for trial in range(3):
        h.load(setups, setup, instant=False)
        try:
            for name in motors:
                h.dev(name).speed = 40.0
            errors = []

            def drive(name, target):
                try:
                    maw(name, target)
                except NicosError as err:
                    errors.append((name, str(err)))

            threads = [threading.Thread(target=drive, args=a) for a in (("mtt", 120), ("stt", 60))]
            for t in threads:
                t.start()
            for t in threads:
                t.join(30)
            end = physical()
            assert len(errors) == 1 and "collision guard refuses" in errors[0][1], errors
            assert (end["mtt"], end["stt"]) in ((120, -90), (90, 60)), end
            assert_no_collision(client, end)
        finally:
            h.unload()
    proxy.close()


def test_a_device_created_later_and_an_alias_to_it_are_guarded(setups, daemon, client):
    h.write_setup(setups, "aliased", """
description = 'stt is an alias of the Axis stt_a'
includes = ['axes_renamed']
devices = dict(
    stt = device('nicos.devices.generic.DeviceAlias', alias = 'stt_a', devclass = 'nicos.core.device.Moveable'),
)
""")
    text = open(f"{setups}/axes.py").read().replace("    stt = device('nicos.devices.generic.Axis'",
                                                     "    stt_a = device('nicos.devices.generic.Axis'")
    h.write_setup(setups, "axes_renamed", text)
    h.write_setup(setups, "second", """
description = 'a second sample arm, added at run time'
devices = dict(
    stt_b_mot = device('nicos.devices.generic.VirtualMotor', unit = 'deg', abslimits = (-180, 180), curvalue = -90,
                       speed = 0, precision = 0.001),
    stt_b = device('nicos.devices.generic.Axis', motor = 'stt_b_mot', precision = 0.001, loopdelay = 0.005),
)
""")
    h.load(setups, "aliased")
    try:
        AddSetup("second")  # created after the guard
        h.dev("stt").alias = "stt_b"
        with pytest.raises(LimitError, match="collision guard refuses"):
            maw(h.dev("stt"), -175)
        with pytest.raises(LimitError, match="collision guard refuses"):
            maw("stt_b_mot", -175)
        assert h.dev("stt_b_mot").curvalue == -90
        maw(h.dev("stt"), -60)
        assert h.dev("stt_b_mot").curvalue == -60
        maw(h.dev("stt_a"), -175)  # no longer an axis (the alias points elsewhere): not the guard's
        assert h.dev("stt_mot").curvalue == -175
    finally:
        h.unload()


def test_an_axis_whose_controller_comes_on_line_later_is_guarded(setups, client):
    """stt's motor fails to create at start-up (so do stt and the guard, which attach it); the
    controller comes back and CreateDevice('stt') creates it: guarded before it can start."""
    text = open(f"{setups}/axes.py").read()
    h.write_setup(setups, "flaky", text.replace("    stt_mot = device('nicos.devices.generic.VirtualMotor'",
                                                "    stt_mot = device('nicos_harness.FlakyMotor'"))
    h.FlakyMotor.offline = True
    try:
        s = h.load(setups, "flaky")
        assert "stt" not in s.devices and "tasguard" not in s.devices
        with pytest.raises(NicosError, match="collision guard"):
            maw(h.dev("mtt"), 89)  # the other axes refuse while the guard is missing
        h.FlakyMotor.offline = False
        CreateDevice("stt")
        for attempt in (lambda: maw(h.dev("stt"), -175), lambda: maw("stt_mot", -175)):
            with pytest.raises(LimitError, match="collision guard refuses"):
                attempt()
        assert physical()["stt"] == -90
        maw(h.dev("stt"), -100)
        assert physical()["stt"] == -100
        assert_no_collision(client)
    finally:
        h.FlakyMotor.offline = False
        h.unload()


def test_a_re_created_axis_is_guarded_and_read(axes, client):
    old = h.dev("stt")
    RemoveDevice("stt")
    CreateDevice("stt")
    new = h.dev("stt")
    assert new is not old
    with pytest.raises(LimitError, match="collision guard refuses"):
        maw(new, -175)
    assert physical()["stt"] == -90
    maw(new, -130)  # the guard reads the new object: from -130, mtt -> 20 collides
    with pytest.raises(LimitError, match="collision guard refuses|tas and tasguard disagree about the axes"):
        maw(h.dev("mtt"), 20)  # (the TAS still holds the old stt: it refuses until it is re-created too)
    RemoveDevice("tas")
    CreateDevice("tas")
    with pytest.raises(LimitError, match="collision guard refuses"):
        maw(h.dev("mtt"), 20)
    RemoveDevice("stt_mot")  # the motor below, re-created: the Axis still drives the old object
    CreateDevice("stt_mot")
    with pytest.raises(LimitError, match="stt_mot was created again, but a4 is still driven through the old"):
        maw("stt_mot", -175)
    RemoveDevice("stt")
    CreateDevice("stt")
    with pytest.raises(LimitError, match="collision guard refuses"):
        maw("stt_mot", -175)
    with pytest.raises(LimitError, match="collision guard refuses"):
        maw("stt", -175)
    assert_no_collision(client)


def test_removing_the_guard_leaves_its_axes_refusing(setups, client):
    h.load(setups, "axes")
    try:
        RemoveDevice("tasguard")
        for attempt in (lambda: maw(h.dev("stt"), -175), lambda: maw("stt_mot", -175)):
            with pytest.raises(LimitError, match="collision guard 'tasguard' is not available|collision guard refuses"):
                attempt()
        assert physical()["stt"] == -90
        CreateDevice("tasguard")
        maw(h.dev("stt"), -100)
    finally:
        h.unload()
    h.write_setup(setups, "bare", open(f"{setups}/axes.py").read().replace("includes = ['tasguard_tas']", ""))
    h.load(setups, "bare")
    try:
        AddSetup("tasguard")
        maw(h.dev("stt"), -100)
        RemoveSetup("tasguard")  # NICOS unloads everything and loads the rest again
        before = physical()
        for attempt in (lambda: maw(h.dev("stt"), -175), lambda: maw("stt_mot", -175), lambda: maw("stt", -101)):
            with pytest.raises(LimitError, match="collision guard 'tasguard' is missing"):
                attempt()
        assert physical() == before
        assert_no_collision(client)
    finally:
        h.unload()


def test_re_zeroing_refuses_until_confirmed(axes, client):
    stt = h.dev("stt_mot")
    stt.setPosition(-50)  # reads -50, really at -90
    for attempt in (lambda: maw(h.dev("stt"), -60), lambda: maw("stt_mot", -60)):
        with pytest.raises(LimitError, match="re-zeroed"):
            attempt()
    assert h.dev("stt_mot").read(0) == pytest.approx(-50)
    maw(h.dev("mtt"), 89)  # another axis still moves
    h.dev("tasguard").confirmzero("stt")
    maw(h.dev("stt"), -60)
    assert h.dev("stt").read(0) == pytest.approx(-60)


def test_a_reading_that_jumps_without_motion_refuses_until_confirmed(axes, client):
    maw(h.dev("stt"), -100)
    h.dev("stt_mot")._setROParam("curvalue", -60.0)  # the controller re-zeroed outside NICOS: reads -60
    with pytest.raises(LimitError, match="was at rest at -100 and NICOS did not move it"):
        maw(h.dev("stt"), -70)
    h.dev("tasguard").confirmzero("stt")
    maw(h.dev("stt"), -70)
    assert physical()["stt"] == -70


def test_is_allowed_has_no_side_effects(axes):
    guard = h.dev("tasguard")
    for _ in range(20):
        assert h.dev("stt").isAllowed(-60) == (True, "")
        assert not h.dev("stt").isAllowed(-175)[0]
    assert guard._grants == {} and guard.watcher is None
    assert physical() == h.POSE


@pytest.mark.parametrize("change,why", [
    (("motionmode = 'simultaneous'", "motionmode = 'linear'"), "collision guard could not be created"),
    (("instrument = 'generic-tas'", "instrument = 'other-tas'"), "serves instrument 'generic-tas', this setup is for"),
    (("fingerprint = ''", "fingerprint = '0123456789abcdef'"), "has fingerprint"),
    (("axes = [MTH, MTT, STH, STT, ATH, ATT]", "axes = [MTH, MTT, STH, STT, ATH, ATT], "
      "axismap = {'mth': 'a1', 'mtt': 'a2', 'sth': 'a4', 'stt': 'a3', 'ath': 'a5', 'att': 'a6'}"),
     "the daemon models"),
])
def test_a_misconfigured_guard_refuses_with_the_reason(tmp_path, daemon, client, change, why):
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False)
    text = open(f"{setups}/tasguard.py").read()
    if change[0] == "motionmode = 'simultaneous'":
        text = text.replace("fingerprint = '',", "fingerprint = '', motionmode = 'simultaneous',")
    assert change[0] in text
    h.write_setup(setups, "tasguard", text.replace(change[0], change[1]))
    h.load(setups, "axes")
    try:
        before = physical()
        for attempt in (lambda: maw(h.dev("stt"), -175), lambda: maw(h.dev("stt"), -60), lambda: maw("mtt_mot", 89)):
            with pytest.raises(NicosError, match=why):
                attempt()
        assert physical() == before
        assert_no_collision(client)
    finally:
        h.unload()


@pytest.mark.parametrize("motor,param,why", [
    ("stt_mot", "unit = 'rad'", "is in 'rad'"),
    ("stt_mot", "speed = 5.0", "moves at 5 deg/s, the daemon models 1 deg/s"),
    ("mtt_mot", "abslimits = (-10, 180)", "abslimits are [-10, 180] deg physical, wider than the daemon's [0, 180]"),
])
def test_nicos_unlike_the_daemons_instrument_refuses(tmp_path, daemon, client, motor, param, why):
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False)
    text = open(f"{setups}/axes.py").read()
    line = next(x for x in text.splitlines() if x.startswith(f"    {motor} = device("))
    key = param.split(" = ")[0]
    new = re.sub(rf"{key} = (\([^)]*\)|[^,]*),", f"{param},", line, count=1)
    assert new != line, (motor, key)
    text = text.replace(line, new)
    h.write_setup(setups, "axes", text)
    h.load(setups, "axes")
    try:
        for target in (-175, -60):  # colliding and safe: both refused
            with pytest.raises(LimitError, match=re.escape(why)):
                maw(h.dev("stt"), target)
        assert physical()["stt"] == -90
        assert_no_collision(client)
    finally:
        h.unload()


def test_tas_senses_unlike_the_daemons_refuse(tmp_path, daemon):
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False)
    text = open(f"{setups}/tasguard_tas.py").read().replace("scatteringsense = (1, -1, 1),",
                                                            "scatteringsense = (1, 1, 1),")
    h.write_setup(setups, "tasguard_tas", text)
    h.load(setups, "axes")
    try:
        for target in (-175, -60):
            with pytest.raises(LimitError, match="the TAS drives a4 with scattering sense \\+1, the daemon's sense is -1"):
                maw(h.dev("stt"), target)
        with pytest.raises(NicosError):
            maw(h.dev("tas"), [1, 0, 0, 0])
        assert physical() == h.POSE
    finally:
        h.unload()


def test_drop_in_guard_for_an_instrument_with_its_own_tas(tmp_path, daemon, client):
    """The instrument's own plain nicos.devices.tas.TAS, mono, ana and cell; the shipped guard
    setup added: a TAS move that would collide starts nothing, one that is safe drives."""
    setups = h.axis_setup(str(tmp_path), daemon.target, watch=False, includes=())
    own = open(f"{setups}/tasguard_tas.py").read().replace("includes = ['tasguard']", "includes = ['axes']")
    own = own.replace("device('tasguard.nicos.GuardedTAS',", "device('nicos.devices.tas.TAS',").replace(
        "        guard = 'tasguard',\n", "")
    h.write_setup(setups, "instrument", own)
    h.load(setups, "instrument")
    try:
        assert type(h.dev("tas")).__name__ == "TAS"
        maw(h.dev("stt"), -60)  # unguarded for now: the instrument as it was
        AddSetup("tasguard")
        before = physical()
        with pytest.raises(NicosError, match="collision guard refuses"):
            maw(h.dev("tas"), [2.5, 0, 0, 0])
        assert physical() == before
        with pytest.raises(NicosError, match="collision guard refuses"):
            maw(h.dev("stt"), -175)
        maw(h.dev("tas"), [1, 0, 0, 0])
        assert physical() != before
        assert_no_collision(client)
    finally:
        h.unload()
