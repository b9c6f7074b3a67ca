"""tasguard.nicos in real NICOS when something is wrong: a guard that cannot be created, is missing
or misconfigured, an alias axis, and a daemon that is down. Every case must end in refused moves
with the reason, never in an axis that drives unchecked."""
import pytest

import nicos_harness as h
from nicos.commands.device import maw
from nicos.core import NicosError, status


@pytest.fixture
def setups(daemon, tmp_path):
    d = h.shipped_setups(str(tmp_path), daemon.target)
    h.motors_setup(d)
    yield d
    h.unload()


def assert_refused(name, target, *fragments, watch=h.AXIS_DEVICES):
    before = h.positions(watch)
    with pytest.raises(NicosError) as exc:
        maw(h.dev(name), target)
    for text in fragments:
        assert text in str(exc.value), str(exc.value)
    assert h.positions(watch) == before, "refused, but something moved"
    return str(exc.value)


def test_guard_that_fails_to_create_leaves_every_axis_refusing(setups, daemon):
    # a misspelled axis: NICOS cannot create the guard, logs "failed to create" and carries on
    h.guard_setup(setups, "typo", daemon.target, axes=("mth", "mtt", "sth", "sst", "ath", "att"))
    s = h.load(setups, "typo")
    assert "tasguard" not in s.devices and "tasguard" in s.device_failures
    for name in h.AXIS_DEVICES:  # stt too: the guard knows the default names
        assert_refused(name, h.POSE[name] - 1, "collision guard could not be created", "'sst'")


def test_axis_misspelled_in_axes_but_not_in_axismap_is_refused(setups, daemon):
    names = {"mth": "m1", "mtt": "m2", "sth": "s1", "stt": "s2", "ath": "x1", "att": "x2"}
    h.motors_setup(setups, "renamed", rename=names)
    amap = {new: tn_axis for new, tn_axis in zip(names.values(), ("a1", "a2", "a3", "a4", "a5", "a6"))}
    h.guard_setup(setups, "typo2", daemon.target, axes=("m1", "m2", "s1", "s2_typo", "x1", "x2"),
                  includes=("renamed",), params=f"axismap = {amap!r}")
    h.load(setups, "typo2")
    watch = tuple(names.values())
    for name in watch:
        assert_refused(name, -1, "collision guard could not be created", "'s2_typo'", watch=watch)


def test_bad_axis_map_leaves_every_axis_refusing(setups, daemon):
    h.guard_setup(setups, "badmap", daemon.target, params="axismap = {'b_stt': 'a7'}")
    s = h.load(setups, "badmap")
    assert "tasguard" not in s.devices
    for name in h.AXIS_DEVICES:
        assert_refused(name, h.POSE[name] - 1, "collision guard could not be created", "a7")


def test_with_the_tas_every_axis_refuses_when_the_guard_is_missing(setups):
    h.tas_setup_without_guard(setups)
    s = h.load(setups, "tas_only")
    assert "tasguard" not in s.configured_devices and "tas" in s.devices
    for name in h.AXIS_DEVICES:
        assert_refused(name, h.POSE[name] - 1, "collision guard 'tasguard' is not available",
                       "it does not exist")
    assert_refused("tas", [1, 0, 0, 0], "collision guard 'tasguard' is not available")
    assert_refused("mono", 1.2, "not available")


def test_with_the_tas_a_misspelled_guard_axis_is_refused_too(setups, daemon):
    h.tas_setup_without_guard(setups, includes=("motors", "typo"))
    # misspelled consistently (axes and axismap): only the TAS still names stt
    typo = ("mth", "mtt", "sth", "sst", "ath", "att")
    h.guard_setup(setups, "typo", daemon.target, axes=typo, includes=(),
                  params=f"axismap = {dict(zip(typo, ('a1', 'a2', 'a3', 'a4', 'a5', 'a6')))!r}")
    h.load(setups, "tas_only")
    assert_refused("stt", -175, "collision guard 'tasguard' is not available", "could not be created")
    assert_refused("stt", -60, "not available")


@pytest.mark.parametrize("axes, params, why", [
    (h.AXIS_DEVICES[:5], "", "no device for a6: attach all six axes"),
    (h.AXIS_DEVICES, "axismap = dict(mth='a1', mtt='a1', sth='a3', stt='a4', ath='a5', att='a6')",
     "'mth' and 'mtt' are both mapped to a1"),
    (h.AXIS_DEVICES, "axismap = {'mth': 'a1', 'mtt': 'a2'}", "sth: no tasguard axis, map it in axismap"),
    (h.AXIS_DEVICES, "tokenfile = '/nonexistent/token'", "/nonexistent/token"),
])
def test_misconfigured_guard_refuses_every_move_with_the_reason(setups, daemon, axes, params, why):
    h.guard_setup(setups, "odd", daemon.target, axes=axes, params=params)
    s = h.load(setups, "odd")
    assert "tasguard" in s.devices
    st, text = h.dev("tasguard").status(0)
    assert st == status.ERROR and why in text
    for name in h.AXIS_DEVICES:  # also att when it is missing from axes: a default name
        assert_refused(name, h.POSE[name] - 1, "collision guard misconfigured, every move", why)


def test_alias_axis_is_guarded_and_followed_when_repointed(setups):
    h.motors_setup(setups, "motors_alias", rename={"stt": "stt_m"})
    h.write_setup(setups, "alias", """
description = 'stt is an alias'
includes = ['motors_alias', 'tasguard_tas']
devices = dict(
    stt = device('nicos.devices.generic.DeviceAlias', alias = 'stt_m', devclass = 'nicos.core.device.Moveable'),
    stt_b = device('nicos.devices.generic.VirtualMotor', unit = 'deg', abslimits = (-180, 180),
                   curvalue = -90, speed = 0, precision = 0.001),
)
""")
    h.load(setups, "alias")
    assert_refused("stt", -175, "collision guard refuses stt -> -175 deg", "would touch")
    maw(h.dev("stt"), -60)
    assert h.physical("stt_m") == pytest.approx(-60)
    h.dev("stt").alias = "stt_b"  # re-pointed at run time
    assert_refused("stt", -175, "would touch")
    assert h.physical("stt_b") == pytest.approx(-90)
    maw(h.dev("stt"), -70)
    assert h.physical("stt_b") == pytest.approx(-70) and h.physical("stt_m") == pytest.approx(-60)
    maw(h.dev("stt_m"), -50)  # no longer an axis: not the guard's business
    maw(h.dev("tas"), [1, 0, 0, 0])  # the TAS drives the new target
    assert h.physical("stt_b") == pytest.approx(h.dev("stt").read(0)) and h.physical("stt_m") == pytest.approx(-50)


def test_daemon_down_refuses_within_the_deadline(setups):
    import time

    down = h.closed_port()
    d = h.shipped_setups(setups, down, rpctimeout=1.0)
    h.load(d)
    for name in ("stt", "mtt", "tas"):
        t0 = time.monotonic()
        target = [1, 0, 0, 0] if name == "tas" else h.POSE[name] - 1
        assert_refused(name, target, "unreachable", down, "moves stay refused until the tasguard daemon answers")
        assert time.monotonic() - t0 < 0.5  # a refused connection is final: no retries, no backoff
    h.dev("stt").stop()
    h.dev("tasguard").stop()


def test_moves_are_checked_again_when_the_daemon_comes_back(setups, tmp_path):
    import subprocess
    import time

    import conftest
    import tasguard

    port = conftest.free_port()
    addr = f"127.0.0.1:{port}"
    h.load(h.shipped_setups(setups, addr, rpctimeout=1.0))
    end = time.monotonic() + 4  # down for a while (gRPC backs off between connection attempts)
    while time.monotonic() < end:
        assert_refused("stt", -60, "unreachable")
        time.sleep(0.2)
    proc = subprocess.Popen([conftest.BIN, "serve", "--listen", addr, "--data-dir", str(tmp_path / "data")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with tasguard.GuardClient(addr, timeout_s=2) as c:
            c.wait_serving(timeout_s=60)
        t0 = time.monotonic()
        while True:
            try:
                maw(h.dev("stt"), -60)
                break
            except NicosError as err:
                assert "unreachable" in str(err)
                assert time.monotonic() - t0 < 1.0 + 2.0, "still refused long after the daemon came back"
                time.sleep(0.05)
        assert h.physical("stt") == pytest.approx(-60)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_offset_with_the_other_sign_convention_must_be_declared(setups, daemon):
    h.motors_setup(setups, "motors_rev", rename={"stt": "stt_plain"})
    rev = """
    stt = device('nicos_harness.ReversedOffsetMotor', unit = 'deg', abslimits = (-180, 180), curvalue = -90,
                 speed = 0, precision = 0.001, offset = 40),"""
    h.guard_setup(setups, "rev", daemon.target, includes=("motors_rev",), extra=rev)
    h.load(setups, "rev")
    assert h.dev("stt").read(0) == pytest.approx(-50)  # hardware -90 + offset 40
    assert_refused("stt", -60, "stt (ReversedOffsetMotor) has its own offset convention", "offsetsigns")
    h.guard_setup(setups, "rev", daemon.target, includes=("motors_rev",), extra=rev,
                  params="offsetsigns = {'stt': -1}")
    h.load(setups, "rev")
    assert_refused("stt", -100, "would touch")  # hardware -90 -> -140
    maw(h.dev("stt"), -20)  # hardware -60
    assert h.physical("stt") == pytest.approx(-60)


def test_alias_to_nothing_refuses(setups, daemon):
    h.motors_setup(setups, "motors_noalias", rename={"stt": "stt_m"})
    h.guard_setup(setups, "noalias", daemon.target, includes=("motors_noalias",), extra="""
    stt = device('nicos.devices.generic.DeviceAlias', alias = '', devclass = 'nicos.core.device.Moveable'),""")
    h.load(setups, "noalias")
    for name in ("mtt", "sth", "stt_m"):  # stt_m: any device might be the lost axis
        assert_refused(name, h.POSE.get(name, -90) - 1, "collision guard misconfigured", "alias stt points to no device",
                       watch=("mth", "mtt", "sth", "stt_m", "ath", "att"))


def test_tas_and_guard_that_disagree_about_an_axis_refuse(setups, daemon):
    # the TAS drives stt_b as a4 (phi), the guard checks stt as a4: a TAS move would be checked wrongly
    text = open(f"{setups}/tasguard_tas.py").read().replace("phi = STT,", "phi = 'stt_b',")
    h.write_setup(setups, "tasguard_tas", text)
    h.write_setup(setups, "disagree", """
description = 'TAS and guard disagree'
includes = ['tasguard_demo']
devices = dict(
    stt_b = device('nicos.devices.generic.VirtualMotor', unit = 'deg', abslimits = (-180, 180),
                   curvalue = -90, speed = 0, precision = 0.001),
)
""")
    h.load(setups, "disagree")
    assert_refused("tas", [1, 0, 0, 0], "tas and tasguard disagree about the axes", "a4 is stt_b here but stt")
    assert_refused("stt_b", -60, "disagree", watch=h.AXIS_DEVICES + ("stt_b",))
