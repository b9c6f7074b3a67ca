"""Real NICOS for the tests: one plain ``nicos.core.sessions.Session`` per test process, setups
written from the shipped ones, and TCP stand-ins for a slow or hung daemon.

Needs NICOS (PyPI ``nicos`` 3.12.2, with ``<site-packages>/opt/nicos`` on PYTHONPATH; .ci/test-all
installs it in a venv of its own). Without it the real-NICOS tests skip, unless
TASGUARD_REQUIRE_NICOS=1 (as in CI), where they fail.
"""
import os
import queue
import re
import shutil
import socket
import threading
import time

import pytest

if os.environ.get("TASGUARD_REQUIRE_NICOS") == "1":
    import nicos.core  # noqa: F401  (fail loudly when CI has no NICOS)
else:
    pytest.importorskip("nicos.core", reason="NICOS not installed (see .ci/test-all)")

from nicos import session  # noqa: E402
from nicos.core.sessions import Session  # noqa: E402

import tasguard.nicos as tgn  # noqa: E402
from tasguard.nicos import gate  # noqa: E402

AXIS_DEVICES = ("mth", "mtt", "sth", "stt", "ath", "att")
AXIS_OF = dict(zip(AXIS_DEVICES, ("a1", "a2", "a3", "a4", "a5", "a6")))
#: The embedded default instrument's pose, as the demo setup starts.
POSE = {"mth": 45.0, "mtt": 90.0, "sth": 45.0, "stt": -90.0, "ath": 45.0, "att": 90.0}

_started = False


def start_session():
    """The process' NICOS session (a plain Session in master mode), created once."""
    global _started
    if not _started:
        session.__class__ = Session
        session.__init__("tasguard-test")
        session.setMode("master")
        _started = True
    return session


def shipped_setups(tmp_dir, address, rpctimeout=2.0, extra_guard="", demo_replace=None, watch=True):
    """Copies the shipped setups into ``tmp_dir`` with the daemon ``address`` and ``rpctimeout``.
    ``extra_guard``: more lines for the guard's device() call; ``demo_replace``: (old, new)
    replacements in the demo setup; ``watch=False``: the guard's motion watcher off."""
    os.makedirs(tmp_dir, exist_ok=True)
    text = open(os.path.join(tgn.SETUPS, "tasguard.py")).read()
    text, n = re.subn(r"address = '[^']*',", f"address = {address!r},", text)
    assert n == 1
    text, n = re.subn(r"watchmoves = True,", f"watchmoves = {bool(watch)!r},", text)
    assert n == 1
    text, n = re.subn(r"rpctimeout = [0-9.]+,", f"rpctimeout = {rpctimeout!r},{extra_guard}", text)
    assert n == 1
    with open(os.path.join(tmp_dir, "tasguard.py"), "w") as f:
        f.write(text)
    shutil.copy(os.path.join(tgn.SETUPS, "tasguard_tas.py"), os.path.join(tmp_dir, "tasguard_tas.py"))
    demo = open(os.path.join(tgn.SETUPS, "tasguard_demo.py")).read()
    for old, new in demo_replace or ():
        assert old in demo, old
        demo = demo.replace(old, new)
    with open(os.path.join(tmp_dir, "tasguard_demo.py"), "w") as f:
        f.write(demo)
    return tmp_dir


def motors_setup(tmp_dir, name="motors", rename=None):
    """The demo's six virtual motors without the guard (``rename``: {old: new} device names)."""
    demo = open(os.path.join(tgn.SETUPS, "tasguard_demo.py")).read()
    demo = demo.replace("includes = ['tasguard_tas']", "")
    for old, new in (rename or {}).items():
        demo, n = re.subn(rf"^    {old} = motor\(", f"    {new} = motor(", demo, flags=re.M)
        assert n == 1, old
    write_setup(tmp_dir, name, demo)


def guard_setup(tmp_dir, name, address, axes=AXIS_DEVICES, includes=("motors",), rpctimeout=2.0, params="",
                extra=""):
    """A setup with just the guard (``params``: more of its parameters, ``extra``: more devices)."""
    write_setup(tmp_dir, name, f"""
description = 'test: {name}'
includes = {list(includes)!r}
devices = dict(
    tasguard = device('tasguard.nicos.TasGuard', axes = {list(axes)!r}, address = {address!r},
                      rpctimeout = {rpctimeout!r}, {params}),
    {extra}
)
""")


def tas_setup_without_guard(tmp_dir, name="tas_only", includes=("motors",)):
    """The shipped TAS setup without the guard setup: the GuardedTAS is left alone."""
    text = open(os.path.join(tgn.SETUPS, "tasguard_tas.py")).read()
    text, n = re.subn(r"^includes = \['tasguard'\]$", f"includes = {list(includes)!r}", text, flags=re.M)
    assert n == 1
    write_setup(tmp_dir, name, text)


def write_setup(tmp_dir, name, text):
    with open(os.path.join(tmp_dir, f"{name}.py"), "w") as f:
        f.write(text)


def load(setup_dir, name="tasguard_demo", instant=True):
    """Unloads whatever is loaded and loads ``name`` from ``setup_dir``. ``instant``: the virtual
    motors move at once (speed 0)."""
    s = start_session()
    if s.loaded_setups:
        s.unloadSetup()
    gate.forget()  # a new NICOS, as far as the guard knows
    s.setSetupPath(setup_dir)
    s.loadSetup(name)
    if instant:
        from nicos.devices.generic import VirtualMotor
        for dev in list(s.devices.values()):
            if type(dev) is VirtualMotor:
                dev.speed = 0
    return s


def dev(name):
    return session.getDevice(name)


def positions(names=AXIS_DEVICES):
    return {n: round(session.getDevice(n).read(0), 6) for n in names}


def physical(name):
    """The virtual motor's hardware position (VirtualMotor.curvalue), whatever its offset."""
    return session.getDevice(name).curvalue


def unload():
    if _started and session.loaded_setups:
        session.unloadSetup()


# --- stand-ins for a daemon that does not answer in time ---------------------------------------
class Proxy:
    """TCP proxy to a daemon: ``delay_s`` holds every chunk from the client that long; ``hang``
    swallows everything from the client (the daemon never hears the question)."""

    def __init__(self, upstream, delay_s=0.0):
        self.upstream = upstream
        self.delay_s = delay_s
        self.hang = False
        self.swallowed = 0  # chunks from the client dropped while hanging
        self._sock = socket.socket()
        self._sock.bind(("127.0.0.1", 0))
        self._sock.listen(16)
        self.address = f"127.0.0.1:{self._sock.getsockname()[1]}"
        self._closed = False
        self._conns = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while not self._closed:
            try:
                client, _ = self._sock.accept()
            except OSError:
                return
            host, port = self.upstream.rsplit(":", 1)
            server = socket.create_connection((host, int(port)))
            for s in (client, server):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._conns += [client, server]
            threading.Thread(target=self._pump, args=(client, server, True), daemon=True).start()
            threading.Thread(target=self._pump, args=(server, client, False), daemon=True).start()

    def _pump(self, src, dst, delayed):
        """Forwards src -> dst; from the client, each chunk ``delay_s`` after it arrived."""
        outbox = queue.Queue()

        def send():
            while True:
                due, data = outbox.get()
                if data is None:
                    break
                time.sleep(max(0.0, due - time.monotonic()))
                try:
                    dst.sendall(data)
                except OSError:
                    break
        sender = threading.Thread(target=send, daemon=True)
        sender.start()
        try:
            while True:
                data = src.recv(65536)
                if not data:
                    break
                if delayed and self.hang:
                    self.swallowed += 1
                    continue
                outbox.put((time.monotonic() + (self.delay_s if delayed else 0.0), data))
        except OSError:
            pass
        finally:
            outbox.put((0.0, None))
            sender.join(timeout=5)
            for sock in (src, dst):
                try:
                    sock.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass

    def close(self):
        self._closed = True
        self._sock.close()
        for s in self._conns:  # shutdown first: close() alone leaves a socket open under a blocked recv()
            for step in (lambda: s.shutdown(socket.SHUT_RDWR), s.close):
                try:
                    step()
                except OSError:
                    pass


class HungListener:
    """Accepts TCP connections and never answers: a daemon that hangs."""

    def __init__(self):
        self._sock = socket.socket()
        self._sock.bind(("127.0.0.1", 0))
        self._sock.listen(16)
        self.address = f"127.0.0.1:{self._sock.getsockname()[1]}"
        self._held = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                conn, _ = self._sock.accept()
            except OSError:
                return
            self._held.append(conn)  # never read, never written

    def close(self):
        self._sock.close()
        for c in self._held:
            try:
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            c.close()


def closed_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"


def copy_tree(src, dst):
    shutil.copytree(src, dst, dirs_exist_ok=True)


# --- a motor class with the other offset convention (value = hardware + offset) -----------------
def _reversed_offset_motor():
    from nicos.devices.generic import VirtualMotor

    class ReversedOffsetMotor(VirtualMotor):
        """A real NICOS VirtualMotor, but its value is hardware + offset, as some facility motor
        classes have it (so it overrides doAdjust). Instant moves only (speed 0)."""

        def doRead(self, maxage=0):
            return self.curvalue + self.offset

        def doStart(self, target):
            VirtualMotor.doStart(self, float(target) - 2 * self.offset)  # hardware = target - offset

        def doAdjust(self, oldvalue, newvalue):
            self.offset -= oldvalue - newvalue

    return ReversedOffsetMotor


ReversedOffsetMotor = _reversed_offset_motor()


# --- a device that moves two axes with one move() in its doStart (as instrument code does) -------
def _pair_mover():
    from nicos.commands.device import move
    from nicos.core import Attach, Moveable, Override, tupleof

    class PairMover(Moveable):
        """Moves its two attached axes together with NICOS's move() from its doStart."""
        attached_devices = {"first": Attach("first axis", Moveable), "second": Attach("second axis", Moveable)}
        parameter_overrides = {"unit": Override(mandatory=False, default="deg")}
        valuetype = tupleof(float, float)
        hardware_access = False

        def doRead(self, maxage=0):
            return (self._attached_first.read(maxage), self._attached_second.read(maxage))

        def doStart(self, target):
            move(self._attached_first, target[0], self._attached_second, target[1])

    return PairMover


PairMover = _pair_mover()


# --- an instrument built as real ones are: Axis over a motor, for every TAS axis -----------------
def axis_setup(tmp_dir, address, name="axes", guard_params="", extra="", includes=("tasguard_tas",),
               motor_class="nicos.devices.generic.VirtualMotor", watch=True):
    """The six axes as ``nicos.devices.generic.Axis`` over ``<name>_mot`` motors (the demo's limits,
    speeds and pose), the shipped guard and TAS setups, an Experiment for scans. Writes
    ``tasguard.py`` with ``address`` and ``guard_params`` too."""
    shipped_setups(tmp_dir, address, rpctimeout=5.0, extra_guard=guard_params, watch=watch)
    demo = open(os.path.join(tgn.SETUPS, "tasguard_demo.py")).read()
    motors = re.findall(r"^    (\w+) = motor\('([^']*)', (\([^)]*\)), ([-0-9.]+), ([0-9.]+)\),$", demo, flags=re.M)
    assert len(motors) == 6, motors
    lines = []
    for dev, desc, limits, cur, speed in motors:
        lines.append(f"    {dev}_mot = device({motor_class!r}, description = 'motor of {dev}', unit = 'deg', "
                     f"abslimits = {limits}, curvalue = {cur}, speed = {speed}, precision = 0.001),")
        lines.append(f"    {dev} = device('nicos.devices.generic.Axis', description = {desc!r}, motor = '{dev}_mot', "
                     f"precision = 0.001, loopdelay = 0.005, maxtries = 3),")
    write_setup(tmp_dir, name, f"""
description = 'TAS axes as Axis over motors, with an experiment'
includes = {list(includes)!r}
sysconfig = dict(experiment = 'Exp', datasinks = [])
devices = dict(
{chr(10).join(lines)}
    Sample = device('nicos.devices.sample.Sample'),
    Exp = device('nicos.devices.experiment.Experiment', dataroot = {os.path.join(tmp_dir, 'data')!r},
                 sample = 'Sample', sendmail = False, serviceexp = 'service', elog = False),
{extra}
)
""")
    return tmp_dir


def _late_motor():
    from nicos.devices.generic import VirtualMotor
    from nicos.utils import createThread

    class LateMotor(VirtualMotor):
        """A real NICOS VirtualMotor whose motion begins ``delay`` seconds after ``start()`` and
        which reports idle until then (air pads, a brake release); ``stop()`` cancels a start that
        has not begun, as a controller does."""
        _delay = 6.0
        _pending = None

        def doStart(self, target):
            token = object()
            self._pending = token

            def later():
                time.sleep(self._delay)
                if self._pending is token:
                    self._pending = None
                    VirtualMotor.doStart(self, target)
            createThread(f"late start {self}", later)

        def doStop(self):
            self._pending = None
            VirtualMotor.doStop(self)

    return LateMotor


LateMotor = _late_motor()


def _flaky_motor():
    from nicos.core import CommunicationError
    from nicos.devices.generic import VirtualMotor

    class FlakyMotor(VirtualMotor):
        """A real NICOS VirtualMotor whose controller is off line while ``FlakyMotor.offline`` is
        true: its creation fails, as a motor's does when its controller cannot be reached."""
        offline = False

        def doInit(self, mode):
            if FlakyMotor.offline:
                raise CommunicationError(self, "controller not reachable")
            VirtualMotor.doInit(self, mode)

    return FlakyMotor


FlakyMotor = _flaky_motor()
