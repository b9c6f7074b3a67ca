"""The motion watcher of tasguard.nicos in real NICOS (a plain Session, the shipped setups, NICOS
VirtualMotors that really move) against the real daemon's live motion monitor: a monochromator
that falls behind, or stops, while the sample arm carries on is stopped before the analyser hits
a pillar; a nominal move is never stopped; a daemon killed or hung mid-move stops the axes.

The daemon runs the default instrument with a pillar added and the two moving axes at 3 deg/s
without acceleration ramps (a VirtualMotor has none), so that the model and NICOS agree:
```text
   mono (-5, -8)   sample S on the mono arm; analyser A = S + 2.5 m along the sample arm
   mtt 90 -> 110, stt -90 -> -110 together: the sample arm keeps pointing along +x, A moves
   west, clear of the pillar. mtt stuck near 90 while stt turns: A swings south into the
   pillar at (-2.2, -6.3) (r = 0.2 m; the analyser shielding has r = 1 m).
```
NICOS moves a VirtualMotor in steps of its ``_base_loop_delay`` (0.1 s); the tests set 0.02 s, as
a real encoder reads continuously (with 0.1 s steps a 10 Hz sampler sees 0 or 2 steps per sample).
"""
import logging
import os
import signal
import time
from contextlib import contextmanager

import pytest

import conftest
import nicos_harness as h
from nicos.commands.device import maw, move
from nicos.core import status
from test_nicos_cache import cache  # noqa: F401  (the nicos-cache process fixture)

SPEED = 3.0  # deg/s of mtt and stt, here and in the daemon's instrument file
START = {"a1": 45.0, "a2": 90.0, "a3": 45.0, "a4": -90.0, "a5": 45.0, "a6": 90.0}
TARGET = {"mtt": 110.0, "stt": -110.0}
MOVE_S = 20.0 / SPEED
#: The demo setup with mtt and stt at SPEED, as the daemon's file (the guard compares them).
SPEEDS = (("(0, 180), 90, 0.5)", f"(0, 180), 90, {SPEED})"), ("(-180, 180), -90, 1.0)", f"(-180, 180), -90, {SPEED})"))
BOUND_S = 3 * MOVE_S  # every wait below ends by then, whatever happens
PILLAR = """
[[obstacles]]
name = "pillar"
cylinder = { base_m = [-2.2, -6.3, 0.0], radius_m = 0.2, height_m = 2.0 }
"""


def instrument(path):
    text = open(os.path.join(conftest.ROOT, "config", "default-instrument.toml")).read()
    for old, new in (("speed_deg_per_s = 0.5\naccel_deg_per_s2 = 0.25\n", f"speed_deg_per_s = {SPEED}\n"),
                     ("speed_deg_per_s = 1.0\naccel_deg_per_s2 = 0.5\n", f"speed_deg_per_s = {SPEED}\n")):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path.write_text(text.replace("[motion]", PILLAR + "\n[motion]"))
    return str(path)


@pytest.fixture(scope="module")
def pillar_daemon(tmp_path_factory):
    d = conftest.Daemon(args=("--instrument", instrument(tmp_path_factory.mktemp("inst") / "pillar.toml")))
    yield d
    d.stop()


class Lines(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.lines = []

    def emit(self, record):
        self.lines.append((record.levelno, record.getMessage()))


@contextmanager
def watched(address, tmp_path, cache=None):
    """The demo session on ``address`` (with a NICOS ``cache`` if given), motors moving at SPEED;
    yields (guard, log lines)."""
    setups = h.shipped_setups(str(tmp_path), address, rpctimeout=5.0, demo_replace=SPEEDS)
    if cache:
        h.write_setup(setups, "cached", f"includes = ['tasguard_demo']\nsysconfig = dict(cache = {cache!r})\n")
    s = h.load(setups, "cached" if cache else "tasguard_demo", instant=False)
    assert (s.cache is not None) == bool(cache)
    for name in h.AXIS_DEVICES:
        h.dev(name)._base_loop_delay = 0.02
    h.dev("mtt").speed = h.dev("stt").speed = SPEED
    guard = h.dev("tasguard")
    lines = Lines()
    guard.log.addHandler(lines)
    try:
        yield guard, lines
    finally:
        guard.log.removeHandler(lines)
        for name in h.AXIS_DEVICES:
            h.dev(name).stop()
        h.unload()


@pytest.fixture
def demo(pillar_daemon, tmp_path):
    with watched(pillar_daemon.target, tmp_path) as g:
        yield g


def busy(*names):
    return [n for n in names if h.dev(n).status(0)[0] == status.BUSY]


def wait_idle(names=("mtt", "stt"), timeout=BOUND_S):
    deadline = time.monotonic() + timeout
    while busy(*names) and time.monotonic() < deadline:
        time.sleep(0.02)
    return not busy(*names)


def pose():
    """Physical angles of the six axes now (no offsets are set in these tests)."""
    return {a: h.physical(n) for n, a in zip(h.AXIS_DEVICES, ("a1", "a2", "a3", "a4", "a5", "a6"))}


def test_the_test_geometry(pillar_daemon):
    """What the tests rely on: together the move is safe, stt alone from the start is not."""
    with pillar_daemon.client() as c:
        assert c.validate_move(START, {"a2": 110.0, "a4": -110.0}).safe
        alone = c.validate_move(START, {"a4": -110.0})
    assert not alone.safe and "pillar" in alone.contact.bodies, alone.reason


def test_nominal_move_is_watched_to_its_end_and_never_stopped(demo):
    guard, lines = demo
    move(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
    w = guard.watcher
    assert w is not None and busy("mtt", "stt")
    assert wait_idle() and w.join(BOUND_S)
    assert w.stopped is None, w.stopped
    assert h.positions(["mtt", "stt"]) == TARGET
    answers = list(w.answers)
    assert len(answers) >= 0.8 * MOVE_S * guard.watchrate  # it sampled the whole move at ~10 Hz
    assert all(a.advice == "CONTINUE" and a.clearance_m > 0 for a in answers)
    assert {"a2", "a4"} <= set(answers[len(answers) // 2].moving_axes)
    assert not [m for lvl, m in lines.lines if lvl >= logging.ERROR]
    rtt = sorted(w.round_trips_s)
    print(f"nominal: {len(answers)} samples, sample -> answer p50 {1e3 * rtt[len(rtt) // 2]:.2f} ms, "
          f"max {1e3 * rtt[-1]:.2f} ms")


def test_tas_move_is_watched_with_all_its_axes_and_not_stopped(pillar_daemon, tmp_path):
    """maw(tas, ...) changing E drives mth, mtt, sth and stt together, each at the instrument file's
    speed; the watcher gets the six-axis command, sees the four move, and lets the move end."""
    h.load(h.shipped_setups(str(tmp_path), pillar_daemon.target, rpctimeout=5.0, demo_replace=SPEEDS))
    try:
        maw(h.dev("tas"), [1, 0.05, 0, 0])  # instant (speed 0), to a Q where E = 0.5 meV is safe
        for name, speed in (("mth", 2.0), ("mtt", SPEED), ("sth", 3.0), ("stt", SPEED)):
            h.dev(name).speed = speed
            h.dev(name)._base_loop_delay = 0.02
        before = h.positions()
        maw(h.dev("tas"), [1, 0, 0, 0.5])
        w = h.dev("tasguard").watcher
        assert w.join(BOUND_S) and w.stopped is None, w.stopped
        moved = {n for n, v in h.positions().items() if abs(v - before[n]) > 1}
        assert moved == {"mth", "mtt", "sth", "stt"}
        assert h.dev("tas").read(0) == pytest.approx([1, 0, 0, 0.5], abs=1e-3)
        seen = set().union(*(a.moving_axes for a in w.answers))
        assert seen == {"a1", "a2", "a3", "a4"} and len(w.answers) >= 10
        assert all(a.advice == "CONTINUE" for a in w.answers)
    finally:
        h.unload()


def assert_stopped_before_the_pillar(guard, lines, client, causes):
    w = guard.watcher
    assert wait_idle() and w.join(BOUND_S), "the axes were not stopped"
    assert w.stopped is not None and w.stopped.cause in causes, w.stopped
    assert {str(d) for d in w.stopped_devices} >= {"mtt", "stt"}
    errors = [m for lvl, m in lines.lines if lvl >= logging.ERROR]
    assert errors and errors[0].startswith("collision monitor: STOP, stopping mtt, stt") and w.stopped.reason in \
        errors[0], errors
    end = pose()
    assert end["a4"] > TARGET["stt"] + 1, "stt reached its target: it was not stopped"
    still = client.validate_move(end, {"a4": end["a4"]})
    assert still.safe and still.min_clearance_m > 0, still.reason  # stopped clear of everything
    return w, end


@pytest.mark.parametrize("fault", ["slow", "stalls"])
def test_monochromator_falling_behind_stops_both_axes_before_the_pillar(demo, pillar_daemon, fault):
    """slow: mtt's speed was changed by hand (0.3 deg/s, the daemon models 3); stalls: mtt stops
    0.5 s into the move (a hand box) while stt carries on."""
    guard, lines = demo
    if fault == "slow":
        h.dev("mtt").speed = 0.3
    move(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
    if fault == "stalls":
        time.sleep(0.5)
        h.dev("mtt").stop()
    with pillar_daemon.client() as c:
        w, end = assert_stopped_before_the_pillar(guard, lines, c, ("contact_ahead", "off_trajectory"))
        # had stt gone on with mtt where it was, the analyser would have hit the pillar
        on = c.validate_move(end, {"a4": TARGET["stt"]})
        assert not on.safe and "pillar" in on.contact.bodies, on.reason
    assert "pillar" in w.stopped.reason, w.stopped.reason
    assert all(a.clearance_m > 0 for a in w.answers)
    assert end["a2"] < 95  # mtt really fell behind
    print(f"{fault}: {w.stopped.cause} after {w.stopped.t_s - w.answers[0].t_s:.2f} s at a2 = {end['a2']:.2f}, "
          f"a4 = {end['a4']:.2f}: {w.stopped.reason}")


def test_with_a_nicos_cache_the_stalled_monochromator_is_stopped_too(pillar_daemon, cache, tmp_path):
    """The same with a real nicos-cache: positions and status come from the cache where they are
    younger than one sample interval."""
    with watched(pillar_daemon.target, tmp_path, cache=cache) as (guard, lines):
        move(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
        time.sleep(0.5)
        h.dev("mtt").stop()
        with pillar_daemon.client() as c:
            w, end = assert_stopped_before_the_pillar(guard, lines, c, ("contact_ahead", "off_trajectory"))
            assert not c.validate_move(end, {"a4": TARGET["stt"]}).safe
    assert end["a2"] < 95 and "pillar" in w.stopped.reason, w.stopped.reason


def fault_mid_move(guard, fault):
    """Starts the nominal move, injects ``fault`` after 1 s; the watcher once the axes stopped."""
    move(h.dev("mtt"), TARGET["mtt"], h.dev("stt"), TARGET["stt"])
    time.sleep(1.0)
    assert busy("mtt", "stt") and guard.watcher.stopped is None
    fault()
    w = guard.watcher
    assert wait_idle() and w.join(BOUND_S), "the axes were not stopped"
    assert h.positions(["stt"])["stt"] > TARGET["stt"] + 1
    return w


def test_daemon_killed_mid_move_stops_the_axes(tmp_path):
    d = conftest.Daemon(args=("--instrument", instrument(tmp_path / "pillar.toml")))
    try:
        with watched(d.target, tmp_path) as (guard, lines):
            killed = []
            w = fault_mid_move(guard, lambda: (killed.append(time.monotonic()), d.proc.send_signal(signal.SIGKILL),
                                               d.proc.wait(timeout=30)))
            assert w.stopped is not None and w.stopped.cause in ("stream_broken", "no_answer"), w.stopped
            errors = [m for lvl, m in lines.lines if lvl >= logging.ERROR]
            assert errors and errors[0].startswith("collision monitor: STOP, stopping mtt, stt"), errors
            assert "stream broke" in errors[0] or "no answer" in errors[0], errors
            print(f"killed: {w.stopped.cause} {w.stopped.t_s - killed[0]:.3f} s after the kill")
    finally:
        d.stop()


def test_hung_daemon_mid_move_stops_the_axes(pillar_daemon, tmp_path):
    proxy = h.Proxy(pillar_daemon.target)
    try:
        with watched(proxy.address, tmp_path) as (guard, lines):
            # the daemon no longer hears the samples (its answers still come through)
            w = fault_mid_move(guard, lambda: setattr(proxy, "hang", True))
            # whichever comes first: the daemon's STOP for silence, or no answer within watchtimeout
            assert w.stopped is not None and w.stopped.cause in ("silence", "no_answer"), w.stopped
            if w.stopped.cause == "no_answer":
                assert f"within {guard.watchtimeout:.2f} s" in w.stopped.reason
    finally:
        proxy.close()


def test_instant_moves_need_no_watch_and_watchmoves_off_starts_none(pillar_daemon, tmp_path):
    h.load(h.shipped_setups(str(tmp_path / "on"), pillar_daemon.target, rpctimeout=5.0, demo_replace=SPEEDS))
    try:
        move(h.dev("stt"), -95)  # speed 0: at its target at once, nothing to watch
        assert h.dev("tasguard").watcher is None and h.positions(["stt"]) == {"stt": -95}
        h.dev("stt").speed = SPEED
        h.dev("stt")._base_loop_delay = 0.02
        move(h.dev("stt"), -96)  # a real move is watched to its end
        w = h.dev("tasguard").watcher
        assert w is not None and w.join(BOUND_S) and w.stopped is None and w.answers
    finally:
        h.unload()
    h.load(h.shipped_setups(str(tmp_path / "off"), pillar_daemon.target, rpctimeout=5.0, watch=False, demo_replace=SPEEDS))
    try:
        move(h.dev("stt"), -96)
        assert h.dev("tasguard").watcher is None
        assert h.positions(["stt"]) == {"stt": -96}
    finally:
        h.unload()
