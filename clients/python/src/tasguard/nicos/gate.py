"""The gate: the collision check sits where NICOS really starts a motor, in ``doStart``.

NICOS starts every motor through its device's ``doStart(target)``: ``maw``/``move``, scans,
``dev.start``, ``dev.doStart`` and ``_start_unchecked`` typed at the prompt, the positioning thread
of a ``nicos.devices.generic.Axis`` starting the motor below it, a ``TAS`` starting its axes.
:func:`patch` replaces ``doStart`` of one device instance (not its class) by a wrapper that asks
the guard first; nothing starts while the guard says no, and the check and the start happen under
ONE lock per session (:data:`LOCK`), so two threads cannot both pass a check that each passes only
with the other axis idle.

Coverage follows the session: every ``Moveable`` that exists when a guard is created, and every
device NICOS creates afterwards (``session.createDevice``, which ``AddSetup``, ``CreateDevice``,
attached devices and re-creation all go through), is patched at once; the guard resolves its
axes by name at every check, so a re-created or re-aliased device is the one it checks.

No silent removal: once a guard was configured in this session, :data:`REG` remembers the names
of its axes and of the motors below them. While the guard device does not exist (removed with
``RemoveDevice``/``RemoveSetup``, or it failed to create), every start of those devices is refused
with the reason; a start first tries to create the guard again. Only a restart of NICOS (or
:func:`forget`, for tests) ends this.

Re-zeroing: ``doSetPosition`` of a guarded device is wrapped too; a set position that changes the
axis' physical reading refuses its moves until ``tasguard.confirmzero('stt')``.

A watcher STOP marks the axes: the next wait on them (``maw``, a scan's wait) raises
:class:`CollisionStop`, a ``MoveError``; scans are aborted by it (``Scan.handleError`` is wrapped
once, for this error only: NICOS itself would continue a scan after a ``MoveError``).
"""
from __future__ import annotations

import threading
from typing import Any, Optional, Set

from nicos import session
from nicos.core import DeviceAlias, LimitError, Moveable, MoveError
from nicos.core.scan import Scan

#: One lock per session: held from the check of a start until the device's doStart returned.
LOCK = threading.RLock()


class CollisionStop(MoveError):
    """The collision monitor stopped the move (raised by the wait on a stopped axis)."""


class Registry:
    """What the session knows about its collision guard, kept after the guard is gone."""

    def __init__(self) -> None:
        self.guard: Optional[Any] = None  # the live TasGuard
        self.guard_name: Optional[str] = None  # configured in this session
        self.names: Set[str] = set()  # devices that refuse while the guard is missing
        self.why_missing = ""

    def arm(self, name: str, names) -> None:
        self.guard_name = name
        self.names |= {str(n) for n in names}

    def guarded_name(self, dev: Any) -> bool:
        """Is ``dev`` (or an alias pointing to it) a device of the guard's axes?"""
        if str(dev) in self.names:
            return True
        for name in self.names:
            other = session.devices.get(name)
            if isinstance(other, DeviceAlias) and getattr(other, "_obj", None) is dev:
                return True
        return False


REG = Registry()


def forget() -> None:
    """Forget the session's guard (what a restart of NICOS does). For tests."""
    global REG
    REG.guard = None
    REG.guard_name = None
    REG.names = set()
    REG.why_missing = ""


def _missing(dev: Any) -> Optional[str]:
    """Why ``dev`` may not start without its guard, or None when it is not a guarded device."""
    if not REG.guard_name or not REG.guarded_name(dev):
        return None
    try:  # the guard may be creatable again (it failed earlier, or was removed)
        guard = session.getDevice(REG.guard_name)
    except Exception as err:
        return (f"collision guard {REG.guard_name!r} is missing, so {dev} may not move: {err}"
                f"{'; ' + REG.why_missing if REG.why_missing else ''}")
    if REG.guard is guard:
        return ""
    return f"collision guard {REG.guard_name!r} is not a working tasguard.nicos.TasGuard"


def _gated_start(dev: Any, orig: Any):
    def doStart(target):
        guard = REG.guard
        if guard is None:
            why = _missing(dev)
            if why is None:
                return orig(target)
            guard = REG.guard
            if guard is None or why:
                raise LimitError(dev, f"moving to {target!r} is not allowed: {why}")
        return guard.gate(dev, orig, target)
    return doStart


def _gated_set_position(dev: Any, orig: Any):
    def doSetPosition(pos):
        guard = REG.guard
        if guard is None:
            if _missing(dev):
                raise LimitError(dev, f"setting the position is not allowed: {_missing(dev)}")
            guard = REG.guard
        if guard is None:
            return orig(pos)
        return guard.set_position(dev, orig, pos)
    return doSetPosition


def _watched_stop(dev: Any, orig: Any):
    def doStop():
        try:
            return orig()
        finally:  # never blocks, never asks the daemon
            guard = REG.guard
            if guard is not None:
                guard.stopped(dev)
    return doStop


def _checked_completion(dev: Any, orig: Any):
    def isCompleted():
        guard = REG.guard
        if guard is not None:
            why = guard.take_halt(dev)
            if why:
                raise CollisionStop(dev, why)
        done = orig()
        if done and guard is not None:
            guard.completed(dev)
        return done
    return isCompleted


_WRAPPERS = (("doStart", _gated_start), ("doSetPosition", _gated_set_position), ("doStop", _watched_stop),
             ("isCompleted", _checked_completion))


def patch(dev: Any) -> None:
    """Puts the gate into ``dev``'s own methods (once; aliases and non-moveables are left)."""
    if isinstance(dev, DeviceAlias) or not isinstance(dev, Moveable) or dev is REG.guard:
        return
    if getattr(dev, "_tasguard_gated", False) or type(dev).__name__ == "TasGuard":
        return
    for name, wrap in _WRAPPERS:
        orig = getattr(dev, name, None)
        if orig is not None:
            object.__setattr__(dev, name, wrap(dev, orig))  # Device.__setattr__ refuses method names
    object.__setattr__(dev, "_tasguard_gated", True)


def patch_all() -> None:
    for dev in list(session.devices.values()):
        patch(dev)


def install() -> None:
    """Once per session: every device created from now on is patched before anyone can start it."""
    if session.__dict__.get("_tasguard_create") is not None:
        return
    orig = session.createDevice

    def createDevice(devname, *args, **kwargs):
        dev = orig(devname, *args, **kwargs)
        patch(dev)
        guard = REG.guard
        if guard is not None:
            guard.device_created(dev)
        return dev

    session.createDevice = createDevice
    session.__dict__["_tasguard_create"] = orig
    _install_scan_abort()


def _install_scan_abort() -> None:
    if getattr(Scan.handleError, "_tasguard", False):
        return
    orig = Scan.handleError

    def handleError(self, what, err):
        if isinstance(err, CollisionStop):
            raise err  # a collision STOP ends the scan (NICOS would continue after a MoveError)
        return orig(self, what, err)

    handleError._tasguard = True
    Scan.handleError = handleError
