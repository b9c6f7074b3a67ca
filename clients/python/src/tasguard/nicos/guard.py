"""TasGuard: the collision-guard controller of the six TAS axes (a NICOS device).

NICOS asks every controller of a device before it starts it (``Moveable.isAllowed`` ->
``isAdevTargetAllowed``). The guard is the controller of its six attached axes. For each
question it finds the whole command being executed (:mod:`tasguard.nicos.commands`), expands it
into axis targets (a TAS or monochromator move into its axes, :mod:`tasguard.nicos.axes`), adds
the axes that are already moving, converts everything to physical angles, and sends ONE drive
command to the daemon. The verdict holds for the rest of that command only (the next device of
the same ``maw``, the axes a TAS move starts), never for a later one.

Fail closed:
- a configuration the guard cannot use (unmapped or missing axis, two devices for one axis, an
  alias to nothing, an unknown offset convention, an unreadable token file) leaves the device
  existing and refusing every move of its axes, with the reason;
- when the device cannot be created at all (e.g. an axis misspelled in ``axes``), it stays
  registered as controller of every configured axis that exists, so NICOS tries to create it
  again on each move of them and the move fails with the creation error;
- the daemon down, hung or slow past ``rpctimeout``: refused within ``rpctimeout``.
Stopping never asks the guard.

While an approved command's axes move, a :class:`~tasguard.nicos.watcher.MotionWatcher` streams
their positions to the daemon's live motion monitor and stops them on its STOP or when the stream
breaks (``watchmoves``, ``watchrate``, ``watchtimeout``).
"""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager
from typing import Any, Dict, Iterable, List, Optional, Tuple

from nicos import session
from nicos.core import SIMULATION, Attach, ConfigurationError, DeviceAlias, Moveable, Override, Param, dictof, \
    floatrange, none_or, oneof, status
from nicos.core.mixins import IsController

from ..client import AXES, GuardClient
from ..integrations.nicos import MODES, TAS_MOTORS, MoveChecker, checked_map, describe
from . import axes as ax
from .commands import UNSUPPORTED, current_command
from .watcher import MotionWatcher

_SAME_DEG = 1e-6  # a device target within this of the command's is the command's


class TasGuard(IsController, Moveable):
    """tasguard collision guard: controller of the six attached TAS axes.

    Value: {device name: position} of the axes. ``maw(tasguard, {'stt': -60, 'mtt': 60})``
    checks the move as one and starts the axes together. ``stop(tasguard)`` stops them all.
    """

    parameters = {
        "address": Param("tasguard daemon address, host:port", type=str, default="127.0.0.1:50051"),
        "tokenfile": Param("file with the daemon's bearer token, or None", type=none_or(str), default=None),
        "cafile": Param("PEM root certificate for TLS, or None for plaintext", type=none_or(str), default=None),
        "motionmode": Param("how the axes drive, as the daemon models it", type=oneof(*MODES),
                            default="simultaneous"),
        "rpctimeout": Param("deadline of one check, from the question to the answer (no retries)",
                            type=floatrange(0.05, 600), default=2.0, unit="s"),
        "axismap": Param("device name -> tasguard axis a1..a6 (empty: mth mtt sth stt ath att, or a1..a6)",
                         type=dictof(str, oneof(*AXES)), default={}),
        "watchmoves": Param("watch every approved move with the daemon's live motion monitor and stop its axes "
                            "on STOP, on a broken stream or on a late answer", type=bool, default=True),
        "watchrate": Param("samples per second streamed to the monitor while the axes move (the daemon stops "
                           "a stream that is silent for its silence_timeout_s, 0.25 s by default)",
                           type=floatrange(1, 100), default=10.0, unit="Hz"),
        "watchtimeout": Param("a monitor answer later than this after its sample stops the axes",
                              type=floatrange(0.05, 10), default=0.3, unit="s"),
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
    _creation_failed = False
    _aliased = False
    _lost_alias = False
    _watcher = None

    # --- creation ---------------------------------------------------------------------------
    def init(self):
        self._local = threading.local()
        self._axes: Dict[str, Any] = {}  # axis -> attached device (maybe an alias)
        self._real: Dict[str, Any] = {}  # axis -> device that really moves
        self._signs: Dict[str, int] = {}
        self._watcher: Optional[MotionWatcher] = None
        self._watch_lock = threading.Lock()
        self._preresolved = self._configured_axes()
        try:
            Moveable.init(self)
        except BaseException as err:
            self._creation_failed = True
            names = ", ".join(dict.fromkeys(str(d) for d in self._preresolved)) or "none of them exists"
            raise ConfigurationError(self, f"collision guard could not be created, so every move of its axes "
                                           f"({names}) fails until it is: {err}") from err

    def _configured_axes(self) -> List[Any]:
        """Every existing device the configuration names as an axis: ``axes``, the keys of
        ``axismap``, or without one the default names mth..att (so that a name misspelled in one
        place is still known from the other), and what their aliases point to."""
        amap = self._config.get("axismap")
        names = list(self._config.get("axes") or ())
        names += list(amap) if isinstance(amap, dict) and amap else list(TAS_MOTORS)
        found = []
        for name in dict.fromkeys(names):
            try:
                dev = session.getDevice(name, Moveable, source=self)
            except Exception:
                continue
            found.append(dev)
            try:
                found.append(ax.resolve(dev))
            except ax.AxisError:
                pass
        return found

    def shutdown(self):
        Moveable.shutdown(self)
        if self._creation_failed:  # stay the axes' controller: their moves fail until the guard exists
            for dev in self._preresolved:
                dev._controllers.add(self._name)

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
            try:
                real = ax.resolve(dev)
                real._controllers.add(self._name)  # NICOS asks the device that moves, not the alias
            except ax.AxisError as err:
                errors.append(str(err))
                self._lost_alias = True  # some device may be this axis: watch them all (below)
                continue
            if axis is None:
                errors.append(f"{name}: no tasguard axis, map it in axismap (device name -> a1..a6)")
            elif axis in self._axes:
                errors.append(f"{self._axes[axis]} and {name} are both {axis}")
            else:
                self._axes[axis], self._real[axis] = dev, real
                try:
                    self._signs[axis] = ax.offset_sign(real, self.offsetsigns)
                except ax.AxisError as err:
                    errors.append(str(err))
        extra = sorted(set(amap) - {str(d) for d in self._attached_axes})
        if extra:
            errors.append(f"axismap names {', '.join(extra)}, not attached as axes")
        missing = [a for a in AXES if a not in self._axes]
        if missing and not errors:
            errors.append(f"no device for {', '.join(missing)}: attach all six axes (the daemon checks the whole "
                          f"pose)")
        if UNSUPPORTED:
            errors.append(f"this NICOS is not supported ({UNSUPPORTED})")
        if not errors:
            try:
                self._checker = MoveChecker(self._client(), self.motionmode, self.rpctimeout)
            except Exception as err:
                errors.append(str(err))
        names = ", ".join(str(d) for d in self._attached_axes)
        self._error = f"collision guard misconfigured, every move of {names} is refused: {'; '.join(errors)}" \
            if errors else ""
        for dev in self._preresolved:  # broken: all it knows refuse; working: only its axes ask it
            if self._error:
                dev._controllers.add(self._name)
            elif self.axis_of(dev) is None and not any(dev is d for d in self._attached_axes):
                dev._controllers.discard(self._name)
        if self._error:
            self.log.error(self._error)
        self._aliased = any(isinstance(d, DeviceAlias) for d in self._attached_axes)
        self._watch_alias_targets()

    def _client(self) -> GuardClient:
        token = None
        if self.tokenfile:
            with open(self.tokenfile) as f:
                token = f.read().strip()
            if not token:
                raise ValueError(f"token file {self.tokenfile} is empty")
        return GuardClient(self.address, token=token, tls=self.cafile, timeout_s=self.rpctimeout, retries=0)

    def doShutdown(self):
        if self._watcher is not None:
            self._watcher.cancel()
        if self._checker is not None:
            self._checker.client.close()

    # --- devices and coordinates ----------------------------------------------------------------
    def _follow_aliases(self) -> None:
        """An alias pointed elsewhere since the last check: guard the device it points to now."""
        for axis, dev in self._axes.items():
            real = ax.resolve(dev)
            if real is not self._real[axis]:
                old = self._real[axis]
                if not any(old is a for a in self._attached_axes):
                    old._controllers.discard(self._name)
                real._controllers.add(self._name)
                self._real[axis] = real
                self._signs[axis] = ax.offset_sign(real, self.offsetsigns)
                self.log.warning("alias %s now points to %s (was %s): the guard checks %s as %s", dev, real, old,
                                 real, axis)

    def _watch_alias_targets(self) -> None:
        """With an alias among the axes, the guard is a controller of every moveable device, so
        that it is asked when an alias has been pointed at a device since the last check. For a
        device that is not (or not any more) an axis it answers yes. A guard with an alias that
        points to no device does not know which device that axis is, and refuses them all."""
        if not self._aliased or (self._error and not self._lost_alias):
            return
        for dev in list(session.devices.values()):
            if not isinstance(dev, DeviceAlias) and isinstance(dev, Moveable) and dev is not self:
                dev._controllers.add(self._name)

    def axis_of(self, dev: Any) -> Optional[str]:
        """The axis a1..a6 that ``dev`` (a device, alias or name) moves, or None."""
        if isinstance(dev, str):
            dev = session.devices.get(dev, dev)
            if isinstance(dev, str):
                return next((a for a, d in self._axes.items() if str(d) == dev), None)
        try:
            real = ax.resolve(dev)
        except ax.AxisError:
            return None
        return next((a for a, r in self._real.items() if r is real), None)

    def physical(self, axis: str, user: float) -> float:
        return float(user) + ax.offset_of(self._real[axis], self._signs[axis])

    def user_targets(self, physical: Dict[str, float]) -> Dict[str, float]:
        """{axis: physical deg} -> {device name: user value}, for ``maw(guard, ...)``."""
        out = {}
        for axis, value in physical.items():
            name = str(self._axes[axis])
            out[name] = float(value) - ax.offset_of(self._real[axis], self._signs[axis])
        return out

    def _pose(self) -> Tuple[Dict[str, float], Dict[str, Tuple[str, float]]]:
        """Physical positions of all six axes (``read()``: from the cache where there is one), and
        the axes that are moving, with their targets."""
        start, moving = {}, {}
        for axis, real in self._real.items():
            start[axis] = self.physical(axis, real.read())
            if real.status()[0] == status.BUSY and real.target is not None:
                moving[axis] = (str(self._axes[axis]), float(real.target))
        return start, moving

    # --- the command being checked --------------------------------------------------------------
    @contextmanager
    def command(self, entries: Iterable[Tuple[Any, Any]]):
        """Checks of the axes inside this block see ``entries`` (device, position) as part of the
        command (for callers that check or start outside a NICOS move command)."""
        stack = self._local.__dict__.setdefault("explicit", [])
        stack.append((object(), list(entries)))
        try:
            yield
        finally:
            stack.pop()

    def _command(self) -> Tuple[Optional[object], Dict[str, Tuple[str, float]]]:
        """(identity, {axis: (device name, user target)}) of the command being executed."""
        frame, entries = current_command()
        explicit = getattr(self._local, "explicit", None)
        if explicit:
            frame = frame or explicit[0][0]
            for _, more in explicit:
                entries = entries + more
        goals: Dict[str, Tuple[str, float]] = {}
        for dev, pos in entries:
            if getattr(dev, "fixed", ""):
                continue  # NICOS will not start it
            for target_dev, value in self._expand(dev, pos).items():
                axis = self.axis_of(target_dev)
                if axis is None:
                    continue  # not one of ours (a focus axis, a temperature, ...)
                value = float(value)
                if axis in goals and abs(goals[axis][1] - value) > _SAME_DEG:
                    raise ax.AxisError(f"{axis} gets two targets in one command ({goals[axis][0]} -> "
                                       f"{goals[axis][1]:g}, {target_dev} -> {value:g})")
                goals[axis] = (str(self._axes[axis]), value)
        return frame, goals

    def _expand(self, dev: Any, pos: Any) -> Dict[Any, float]:
        if dev is self:
            unknown = [n for n in pos if self.axis_of(n) is None]
            if unknown:
                raise ax.AxisError(f"{', '.join(map(str, unknown))}: not an axis of {self}")
            return {self._axes[self.axis_of(n)]: v for n, v in pos.items()}
        return ax.expand(dev, pos)

    def _decide(self, frame, goals: Dict[str, Tuple[str, float]], begun: float) -> Tuple[bool, str]:
        key = tuple(sorted((a, round(v, 9)) for a, (_, v) in goals.items()))
        last = getattr(self._local, "last", None)
        if frame is not None and last is not None and last[0] is frame and last[1] == key:
            return last[2]  # the same command, already answered
        start, moving = self._pose()
        target = {a: self.physical(a, v) for a, (_, v) in moving.items() if a not in goals}
        target.update({a: self.physical(a, v) for a, (_, v) in goals.items()})
        what = describe({name: v for name, v in goals.values()})
        still = {name: v for a, (name, v) in moving.items() if a not in goals}
        if still:
            what += f" (while {describe(still)} still moving)"
        decision = self._checker.check(start, target, what, started_at=begun)
        if decision[0]:
            try:
                self.moveApproved(start, target)
            except Exception as err:  # a move that should be watched and cannot be is refused
                decision = False, f"collision guard refuses {what}: cannot watch the move: {type(err).__name__}: {err}"
        self._local.last = (frame, key, decision) if frame is not None else None
        return decision

    def moveApproved(self, start: Dict[str, float], target: Dict[str, float]) -> None:
        """Called once per approved command, just before NICOS starts its axes: ``start`` has all
        six axes, ``target`` the moving ones (axis -> physical deg). With ``watchmoves`` it starts
        the :class:`~tasguard.nicos.watcher.MotionWatcher` of the command (replacing the previous
        one, whose axes this command includes). Must not block; raising refuses the command."""
        if not self.watchmoves or not target or session.mode == SIMULATION:
            return
        with self._watch_lock:
            if self._watcher is not None:
                self._watcher.cancel()
            self._watcher = MotionWatcher(self, self._checker.client, start, target, self.motionmode,
                                          self.watchrate, self.watchtimeout)

    @property
    def watcher(self) -> Optional[MotionWatcher]:
        """The watcher of the last approved command (None before the first)."""
        return self._watcher

    # --- what NICOS calls -----------------------------------------------------------------------
    def isAdevTargetAllowed(self, adev, adevtarget):
        """NICOS's question before ``adev`` starts: the whole command it belongs to is checked."""
        return self._check(adev, adevtarget)

    def check_command(self) -> Tuple[bool, str]:
        """The command being executed (see :meth:`command`), checked as one drive command."""
        return self._check(None, None)

    def _check(self, adev, adevtarget) -> Tuple[bool, str]:
        begun = time.monotonic()
        if self._error:
            return False, self._error
        try:
            self._follow_aliases()
            self._watch_alias_targets()
            axis = None
            if adev is not None:
                axis = self.axis_of(adev)
                if axis is None and self._aliased:
                    return True, ""  # watched in case an alias points here (see _watch_alias_targets)
                if axis is None:
                    return False, f"collision guard {self}: {adev} is not one of its axes " \
                                  f"({', '.join(str(d) for d in self._axes.values())})"
            frame, goals = self._command()
            if axis is not None:
                mine = goals.get(axis)
                if mine is None or abs(mine[1] - float(adevtarget)) > _SAME_DEG:
                    goals[axis] = (str(self._axes[axis]), float(adevtarget))
            return self._decide(frame, goals, begun)
        except Exception as err:  # fail closed, whatever went wrong
            what = f"{adev} -> {adevtarget!r}" if adev is not None else "the move"
            return False, f"collision guard refuses {what}: {type(err).__name__}: {err}"

    def doIsAllowed(self, targets):
        if self._error:
            return False, self._error
        unknown = [n for n in targets if self.axis_of(n) is None]
        if unknown:
            return False, f"{', '.join(map(str, unknown))}: not an axis of {self} (axes: " \
                          f"{', '.join(str(d) for d in self._axes.values())})"
        with self.command([(self, targets)]):  # each axis' own checks too (limits), before any starts
            for name, pos in targets.items():
                ok, why = self._axes[self.axis_of(name)].isAllowed(pos)
                if not ok:
                    return False, f"{name}: {why}"
        return True, ""

    def doStart(self, targets):
        started = []
        with self.command([(self, targets)]):
            try:
                for name, pos in targets.items():
                    dev = self._axes[self.axis_of(name)]
                    dev.start(pos)
                    started.append(dev)
            except Exception:
                for dev in started:  # never leave half of a checked move running
                    dev.stop()
                raise

    def doStop(self):
        for dev in self._axes.values():
            try:
                dev.stop()
            except Exception as err:
                self.log.warning("could not stop %s: %s", dev, err)

    def doRead(self, maxage=0):
        return {str(dev): dev.read(maxage) for dev in self._axes.values()}

    def doStatus(self, maxage=0):
        if self._error:
            return status.ERROR, self._error
        busy = [str(d) for d in self._axes.values() if d.status(maxage)[0] == status.BUSY]
        return (status.BUSY, f"moving: {', '.join(busy)}") if busy else (status.OK, "guarding")
