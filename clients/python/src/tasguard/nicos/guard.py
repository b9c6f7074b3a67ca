"""TasGuard: the collision guard of the six TAS axes (a NICOS device).

The check is in the start of every guarded motor (:mod:`tasguard.nicos.gate`: each device's
``doStart``, the Axis and the motor below it, under one lock per session), decided by
:mod:`tasguard.nicos.check`: the command being started, the positions now and the remaining
motion of every moving axis, as ONE drive command to the daemon. NICOS's own question before a
start (``isAllowed`` -> ``isAdevTargetAllowed``) gets the same answer, early, without side effects.

The axes are found by name at every check (``axes``, through aliases as they point now, and the
motor below an Axis), so a device created, re-created or re-aliased at any time is the one that
is checked; a configured axis that does not exist refuses every move.

Fail closed: a configuration the guard cannot use (unmapped or missing axis, two devices for one
axis, an alias to nothing, an unknown offset convention, an unreadable token file, a mismatch with
the daemon's instrument: :mod:`tasguard.nicos.config`) refuses every move of its axes, with the
reason; a guard that cannot be created or was removed leaves its axes refusing
(:data:`tasguard.nicos.gate.REG`); the daemon down, hung or slow past ``rpctimeout``: refused
within ``rpctimeout``. Stopping never asks the guard.
"""
from __future__ import annotations

import statistics
import threading
import time
from contextlib import contextmanager
from typing import Any, Dict, Iterable, List, Optional, Tuple

from nicos import session
from nicos.core import SIMULATION, Attach, ConfigurationError, Moveable, Override, Param, dictof, floatrange, \
    none_or, oneof, status, usermethod
from nicos.core.mixins import IsController

from ..client import AXES, GuardClient
from ..integrations.nicos import TAS_MOTORS, MoveChecker, checked_map
from . import axes as ax
from . import config as cfg
from . import gate
from .check import Checks
from .commands import UNSUPPORTED
from .limits import DynamicLimits
from .watcher import MotionWatcher

#: The motion mode NICOS drives: ``maw``/``move``/scans start all axes of a command together.
NICOS_MODE = "simultaneous"


class TasGuard(Checks, IsController, Moveable):
    """tasguard collision guard of the six attached TAS axes.

    Value: {device name: position} of the axes. ``maw(tasguard, {'stt': -60, 'mtt': 60})``
    checks the move as one and starts the axes together. ``stop(tasguard)`` stops them all.
    """

    parameters = {
        "address": Param("tasguard daemon address, host:port", type=str, default="127.0.0.1:50051"),
        "tokenfile": Param("file with the daemon's bearer token, or None", type=none_or(str), default=None),
        "cafile": Param("PEM root certificate for TLS, or None for plaintext", type=none_or(str), default=None),
        "motionmode": Param("how NICOS drives the axes of one command: together (the only mode NICOS has)",
                            type=oneof(NICOS_MODE), default=NICOS_MODE),
        "rpctimeout": Param("deadline of one check, from the question to the answer (no retries)",
                            type=floatrange(0.05, 600), default=2.0, unit="s"),
        "axismap": Param("device name -> tasguard axis a1..a6 (empty: mth mtt sth stt ath att, or a1..a6)",
                         type=dictof(str, oneof(*AXES)), default={}),
        "instrument": Param("name of the daemon's instrument this setup is for ('' : not checked)", type=str,
                            default=""),
        "fingerprint": Param("fingerprint of the daemon's instrument ('' : not checked; the guard's error "
                             "message names the daemon's)", type=str, default=""),
        "speedtolerance": Param("largest relative difference of a NICOS speed from the daemon's",
                                type=floatrange(0, 10), default=0.05),
        "dynamiclimits": Param("while the instrument is at rest, narrow each guarded motor's user limits to its "
                               "free range (GetAxisRanges; the user's limits restored for approved moves and on "
                               "shutdown, never widened)", type=bool, default=True, settable=True),
        "watchmoves": Param("watch every approved move with the daemon's live motion monitor and stop its axes "
                            "on STOP, on a broken stream or on a late answer", type=bool, default=True),
        "watchrate": Param("samples per second streamed to the monitor while the axes move (the daemon stops "
                           "a stream that is silent for its silence_timeout_s, 0.25 s by default)",
                           type=floatrange(1, 100), default=10.0, unit="Hz"),
        "watchtimeout": Param("a monitor answer later than this (or than 3 measured round trips, whichever is "
                              "longer) after its sample stops the axes", type=floatrange(0.05, 10), default=0.3,
                              unit="s"),
        "offsetsigns": Param("device name -> +1 (value = hardware - offset, NICOS's convention) or -1, for "
                             "classes with their own doAdjust", type=dictof(str, oneof(1, -1)), default={}),
    }
    parameter_overrides = {
        "unit": Override(mandatory=False, default="deg"),
        "fmtstr": Override(default="%s"),
    }
    attached_devices = {
        "axes": Attach("the six TAS axes the guard checks", Moveable, multiple=True),
    }
    valuetype = dictof(str, float)
    hardware_access = False

    _error = "collision guard not initialised, every move is refused"
    _checker: Optional[MoveChecker] = None
    _watcher = None
    _chains: Dict[str, List[Any]] = {}
    _config_checked = False
    _config_error = ""
    _lost_alias = False
    _creation_failed: List[Any] = []
    _limits: Optional[DynamicLimits] = None

    # --- creation ---------------------------------------------------------------------------
    def init(self):
        self._init_checks()
        self._chains = {}
        self._signs: Dict[str, List[int]] = {}
        self._names: Dict[str, str] = {}
        self._rezeroed: Dict[str, str] = {}
        self._watcher: Optional[MotionWatcher] = None
        self._watch_lock = threading.Lock()
        names = self._configured_names()
        gate.install()
        gate.REG.arm(self._name, names)
        gate.REG.why_missing = ""
        gate.patch_all()
        try:
            Moveable.init(self)
        except BaseException as err:
            gate.REG.why_missing = f"it could not be created: {err}"
            # stay the axes' controller: NICOS tries to create the guard again on each of their moves
            self._creation_failed = [session.devices[n] for n in names if n in session.devices]
            raise ConfigurationError(self, f"collision guard could not be created, so every move of its axes "
                                           f"({', '.join(sorted(names)) or 'none'}) fails until it is: {err}") from err
        gate.REG.guard = self
        gate.patch_all()

    def shutdown(self):
        Moveable.shutdown(self)
        for dev in self._creation_failed:
            dev._controllers.add(self._name)

    def _configured_names(self) -> List[str]:
        """Every name the configuration gives an axis (``axes``, ``axismap``, else mth..att), what
        their aliases point to and the motors below them."""
        amap = self._config.get("axismap")
        names = list(self._config.get("axes") or ())
        names += list(amap) if isinstance(amap, dict) and amap else list(TAS_MOTORS)
        out = list(names)
        for name in names:
            dev = session.devices.get(name)
            try:
                out += [str(d) for d in ax.chain(ax.resolve(dev))] if dev is not None else []
            except ax.AxisError:
                pass
        return list(dict.fromkeys(out))

    def doInit(self, mode):
        errors: List[str] = []
        amap: Dict[str, str] = {}
        try:
            amap = checked_map(self.axismap)
        except ValueError as err:
            errors.append(str(err))
        for dev in self._attached_axes:
            name = str(dev)
            axis = amap.get(name) if amap else TAS_MOTORS.get(name, name if name in AXES else None)
            if axis is None:
                errors.append(f"{name}: no tasguard axis, map it in axismap (device name -> a1..a6)")
            elif axis in self._names:
                errors.append(f"{self._names[axis]} and {name} are both {axis}")
            else:
                self._names[axis] = name
        extra = sorted(set(amap) - {str(d) for d in self._attached_axes})
        if extra:
            errors.append(f"axismap names {', '.join(extra)}, not attached as axes")
        missing = [a for a in AXES if a not in self._names]
        if missing and not errors:
            errors.append(f"no device for {', '.join(missing)}: attach all six axes (the daemon checks the whole "
                          f"pose)")
        if UNSUPPORTED:
            errors.append(f"this NICOS is not supported ({UNSUPPORTED})")
        if not errors:
            try:
                self._checker = MoveChecker(self._client(), NICOS_MODE, self.rpctimeout)
            except Exception as err:
                errors.append(str(err))
        self._error = ""
        if errors:
            names = ", ".join(str(d) for d in self._attached_axes)
            self._error = f"collision guard misconfigured, every move of {names} is refused: {'; '.join(errors)}"
            self.log.error(self._error)
            return
        problem = self._refresh()
        if problem:
            self.log.error(problem)
        elif mode != SIMULATION:
            self._config_problem()
        if mode != SIMULATION:
            self._limits = DynamicLimits(self)

    def _client(self) -> GuardClient:
        token = None
        if self.tokenfile:
            with open(self.tokenfile) as f:
                token = f.read().strip()
            if not token:
                raise ValueError(f"token file {self.tokenfile} is empty")
        return GuardClient(self.address, token=token, tls=self.cafile, timeout_s=self.rpctimeout, retries=0)

    def doShutdown(self):
        if self._limits is not None:  # the user's limits back, on the way out
            self._limits.close()
        for chain in self._chains.values():  # NICOS forgets the guard only in the devices it attaches
            for dev in chain:
                dev._controllers.discard(self._name)
        if gate.REG.guard is self:
            gate.REG.guard = None
            gate.REG.why_missing = "it was removed (RemoveDevice, RemoveSetup or NewSetup)"
        if self._watcher is not None:
            self._watcher.cancel()
        if self._checker is not None:
            self._checker.client.close()

    def device_created(self, dev: Any) -> None:
        """A device was created: if it is (or is below) one of the axes, check it from now on."""
        gate.patch(dev)
        self._refresh()

    # --- devices and coordinates ----------------------------------------------------------------
    def _refresh(self) -> str:
        """Resolves the axes by name as they are now; '' or why every move is refused."""
        chains: Dict[str, List[Any]] = {}
        errors = []
        self._lost_alias = False
        for axis, name in self._names.items():
            dev = session.devices.get(name)
            if dev is None:
                errors.append(f"{name} ({axis}) does not exist")
                continue
            try:
                chains[axis] = ax.chain(ax.resolve(dev))
            except ax.AxisError as err:
                errors.append(str(err))
                self._lost_alias = True
        if errors:
            return f"collision guard misconfigured, every move of its axes is refused: {'; '.join(errors)}"
        changed = set(chains) != set(self._chains) or any(
            len(c) != len(self._chains[a]) or any(x is not y for x, y in zip(c, self._chains[a]))
            for a, c in chains.items())
        if changed:
            signs = {}
            for axis, chain in chains.items():
                try:
                    signs[axis] = [ax.offset_sign(d, self.offsetsigns) for d in chain]
                except ax.AxisError as err:
                    return f"collision guard {self}: every move of its axes is refused: {err}"
            for axis, chain in chains.items():
                old = self._chains.get(axis)
                if old is None or len(old) != len(chain) or any(x is not y for x, y in zip(old, chain)):
                    self._rest.pop(axis, None)  # another device is this axis now: its reading is its own
                for d in chain:
                    gate.patch(d)
                    if self._name not in d._controllers:  # NICOS asks the guard in isAllowed, early; a new
                        d._controllers = d._controllers | {self._name}  # set: NICOS may be iterating it
                gate.REG.names |= {str(d) for d in chain}
            if self._chains:
                self.log.warning("the guard's devices changed: %s", ", ".join(
                    f"{a}: {' > '.join(map(str, c))}" for a, c in sorted(chains.items())))
            self._chains, self._signs = chains, signs
            self._config_checked = False
        return ""

    def _config_problem(self) -> str:
        """'' when NICOS's configuration agrees with the daemon's instrument, else why not."""
        if self._config_checked:
            return self._config_error
        try:
            t0 = time.monotonic()
            sc = cfg.scene(self._checker.client, self.rpctimeout)
            self._rtts = (self._rtts + [time.monotonic() - t0])[-20:]  # the link's first measured round trip
        except Exception as err:
            return f"collision guard {self}: cannot compare the configuration with the daemon's instrument, so " \
                   f"every move is refused: {type(err).__name__}: {err}; moves stay refused until the tasguard " \
                   f"daemon answers"
        offsets = {a: self.to_physical(a, 0, 0.0) for a in self._chains}
        problems = cfg.mismatches(sc, self._chains, offsets, self._tas_senses(), self.instrument, self.fingerprint,
                                  self.speedtolerance)
        self._config_error = f"collision guard {self}: NICOS and the daemon's instrument disagree, every move is " \
                             f"refused: {'; '.join(problems)}" if problems else ""
        self._config_checked = True
        if problems:
            self.log.error(self._config_error)
        else:
            self.log.info("daemon's instrument %r (fingerprint %s) agrees with NICOS", sc.instrument,
                          cfg.fingerprint(sc))
        return self._config_error

    def _tas_senses(self) -> Dict[str, int]:
        from nicos.devices.tas.spectro import TAS
        for dev in list(session.devices.values()):
            if isinstance(dev, TAS):
                try:
                    mine = {a: ax.resolve(d) for a, d in ax.tas_axes(dev).items()}
                except ax.AxisError:
                    continue
                if all(self._chains.get(a, [None])[0] is d for a, d in mine.items()):
                    s = dev.scatteringsense
                    return {"a2": int(s[0]), "a4": int(s[1]), "a6": int(s[2])}
        return {}

    def locate(self, dev: Any) -> Optional[Tuple[str, int]]:
        """(axis, level) of ``dev`` (a device, alias or name): level 0 is the device that moves, 1
        the motor below it; None when it is not one of the axes."""
        if isinstance(dev, str):
            dev = session.devices.get(dev)
        try:
            real = ax.resolve(dev)
        except ax.AxisError:
            return None
        for axis, chain in self._chains.items():
            for level, d in enumerate(chain):
                if d is real:
                    return axis, level
        return None

    def axis_of(self, dev: Any) -> Optional[str]:
        """The axis a1..a6 that ``dev`` (a device, alias or name) moves, or None."""
        found = self.locate(dev)
        return found[0] if found else None

    def to_physical(self, axis: str, level: int, user: float) -> float:
        """A value of the device at ``level`` of the axis' chain, in physical degrees."""
        chain, signs = self._chains[axis], self._signs[axis]
        return float(user) + sum(ax.offset_of(d, s) for d, s in zip(chain[level:], signs[level:]))

    def physical(self, axis: str, user: float) -> float:
        return self.to_physical(axis, 0, user)

    def user_targets(self, physical: Dict[str, float]) -> Dict[str, float]:
        """{axis: physical deg} -> {device name: user value}, for ``maw(guard, ...)``."""
        return {self._names[a]: float(v) - (self.to_physical(a, 0, 0.0)) for a, v in physical.items()}

    @property
    def _real(self) -> Dict[str, Any]:
        return {a: c[0] for a, c in self._chains.items()}

    def link_rtt(self) -> float:
        """Median of the last checks' round trips (s), 0 before the first."""
        return statistics.median(self._rtts) if self._rtts else 0.0

    def doWriteDynamiclimits(self, value):
        if not value and self._limits is not None:
            self._limits.restore_all()

    # --- re-zeroing -----------------------------------------------------------------------------
    def set_position(self, dev: Any, orig: Any, pos: Any) -> Any:
        found = self.locate(dev)
        if found is None or not self._chains:
            return orig(pos)
        axis = found[0]
        top = self._chains[axis][0]
        before = self.to_physical(axis, 0, top.read(0))
        result = orig(pos)
        after = self.to_physical(axis, 0, top.read(0))
        self._rest.pop(axis, None)  # reported here, not again as a jump
        if abs(after - before) > self.tolerance(axis):
            self._rezeroed[axis] = (f"{top} ({axis}) was re-zeroed ({dev}.setPosition: it read {before:g} deg "
                                    f"physical, now {after:g}): the guard would check the wrong pose; confirm the "
                                    f"reading is the real angle with {self}.confirmzero({str(top)!r})")
            self.log.warning(self._rezeroed[axis])
        return result

    @usermethod
    def confirmzero(self, device):
        """Confirms that a re-zeroed axis reads its real angle: its moves are allowed again."""
        found = self.locate(device)
        if found is None:
            raise ConfigurationError(self, f"{device} is not one of the guard's axes")
        self._rest.pop(found[0], None)
        if self._rezeroed.pop(found[0], None):
            self.log.info("%s: new zero confirmed, moves allowed again", device)

    # --- the watcher -----------------------------------------------------------------------------
    def moveApproved(self, start: Dict[str, float], target: Dict[str, float]) -> None:
        """Starts the :class:`~tasguard.nicos.watcher.MotionWatcher` of an approved command
        (replacing the previous one, whose axes this command includes). Must not block."""
        with self._watch_lock:
            if self._watcher is not None:
                self._watcher.cancel()
            timeout = max(self.watchtimeout, 3.0 * self.link_rtt())
            self._watcher = MotionWatcher(self, self._checker.client, start, target, NICOS_MODE, self.watchrate,
                                          timeout)

    @property
    def watcher(self) -> Optional[MotionWatcher]:
        """The watcher of the last approved command (None before the first)."""
        return self._watcher

    # --- the guard as a device -----------------------------------------------------------------
    @contextmanager
    def command(self, entries: Iterable[Tuple[Any, Any]]):
        """Checks inside this block see ``entries`` (device, position) as part of the command."""
        stack = self._local.__dict__.setdefault("explicit", [])
        stack.append((object(), list(entries)))
        try:
            yield
        finally:
            stack.pop()

    def _expand(self, dev: Any, pos: Any) -> Dict[Any, float]:
        if dev is self:
            unknown = [n for n in pos if self.axis_of(n) is None]
            if unknown:
                raise ax.AxisError(f"{', '.join(map(str, unknown))}: not an axis of {self}")
            return {self._chains[self.axis_of(n)][0]: v for n, v in pos.items()}
        return ax.expand(dev, pos)

    def check_command(self) -> Tuple[bool, str]:
        """The command being executed (see :meth:`command`), checked as one drive command (no
        side effects)."""
        why = self._unusable()
        if why:
            return False, why
        try:
            frame, goals = self._goals()
            start, moving = self._pose()
            return self._ask(start, goals, moving, time.monotonic(), frame)
        except Exception as err:
            return False, f"collision guard refuses the move: {type(err).__name__}: {err}"

    def doIsAllowed(self, targets):
        why = self._unusable()
        if why:
            return False, why
        unknown = [n for n in targets if self.axis_of(n) is None]
        if unknown:
            return False, f"{', '.join(map(str, unknown))}: not an axis of {self} (axes: " \
                          f"{', '.join(self._names.values())})"
        with self.command([(self, targets)]):
            ok, why = self.check_command()
            if not ok:
                return False, why
            for name, pos in targets.items():  # each axis' own checks too (limits), before any starts
                ok, why = self._chains[self.axis_of(name)][0].isAllowed(pos)
                if not ok:
                    return False, f"{name}: {why}"
        return True, ""

    def doStart(self, targets):
        started = []
        with self.command([(self, targets)]):
            try:
                for name, pos in targets.items():
                    dev = session.getDevice(name)
                    dev.start(pos)
                    started.append(dev)
            except Exception:
                for dev in started:  # never leave half of a checked move running
                    dev.stop()
                raise

    def doStop(self):
        for chain in self._chains.values():
            try:
                chain[0].stop()
            except Exception as err:
                self.log.warning("could not stop %s: %s", chain[0], err)

    def doRead(self, maxage=0):
        return {self._names[a]: c[0].read(maxage) for a, c in self._chains.items()}

    def doStatus(self, maxage=0):
        why = self._error or self._refresh() or self._config_error or "; ".join(self._rezeroed.values())
        if why:
            return status.ERROR, why
        busy = [str(c[0]) for c in self._chains.values() if c[0].status(maxage)[0] == status.BUSY]
        return (status.BUSY, f"moving: {', '.join(busy)}") if busy else (status.OK, "guarding")
