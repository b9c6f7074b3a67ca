"""The guard's decisions: the command being started, the pose and motion now, one question.

:meth:`Checks.gate` is called by every guarded device's ``doStart`` (:mod:`tasguard.nicos.gate`)
with the session's lock held, and its answer holds until that ``doStart`` returned:

1. the motor below an Axis starting to the target its Axis was granted: yes (no question);
2. the command being executed (:func:`~tasguard.nicos.commands.current_command`), reduced to what
   will still start: entries already started or skipped drop out; a later entry of a scan that
   its own checks (limits, other controllers) refuse drops out too; each is expanded into its
   axes (a TAS into six) in physical degrees; plus this start;
3. an :class:`~tasguard.nicos.approve.Approval` of the same command covering exactly that: yes;
4. else ONE ``ValidateMove``: from the positions now, the command's axes to their targets and
   every axis already moving (or granted and not yet arrived) to its target.

``isAdevTargetAllowed`` (NICOS asks it in ``isAllowed``, before any start) asks the same question
for the whole command and remembers nothing but the answer, for the same question within the same
command (:class:`~tasguard.nicos.approve.Memo`: ``isAllowed`` asks just before ``doStart`` does).
"""
from __future__ import annotations

import threading
import time
from typing import Any, Dict, Optional, Tuple

from nicos.core import SIMULATION, status

from ..integrations.nicos import describe
from . import axes as ax
from .approve import SAME_DEG, Approval, Grant, Memo
from .commands import current_command

#: A reading that changes by more than this (or 10 precisions) while NICOS did not move the axis
#: is a jump (deg).
JUMP_DEG = 0.05


class Checks:
    """Mixed into :class:`~tasguard.nicos.guard.TasGuard`."""

    def _init_checks(self) -> None:
        self._local = threading.local()
        self._grants: Dict[str, Grant] = {}
        self._halts: Dict[str, str] = {}
        self._memo = Memo(ttl_s=1.0)
        self._rtts = []
        self._rest: Dict[str, float] = {}  # axis -> physical position when last seen at rest

    # --- the command ------------------------------------------------------------------------
    def _goals(self, extra=()) -> Tuple[Optional[object], Dict[str, Tuple[str, float, float]]]:
        """(command identity, {axis: (device name, physical target, user target)}) of what will still start."""
        frame, entries = current_command()
        explicit = getattr(self._local, "explicit", None)
        if explicit:
            frame = frame or explicit[0][0]
            for _, more in explicit:
                entries = entries + [(d, p, False) for d, p in more]
        entries = entries + list(extra)
        goals: Dict[str, Tuple[str, float, float]] = {}
        for dev, pos, may_fail in entries:
            if getattr(dev, "fixed", ""):
                continue  # NICOS will not start it
            if may_fail and not self._will_start(dev, pos):
                continue
            for target_dev, value in self._expand(dev, pos).items():
                found = self.locate(target_dev)
                if found is None:
                    continue  # not one of ours (a focus axis, a temperature, ...)
                axis, level = found
                phys = self.to_physical(axis, level, float(value))
                if axis in goals and abs(goals[axis][1] - phys) > SAME_DEG:
                    raise ax.AxisError(f"{axis} gets two targets in one command ({goals[axis][0]} -> "
                                       f"{goals[axis][2]:g}, {target_dev} -> {float(value):g})")
                goals[axis] = (self._names[axis] if level == 0 else str(target_dev), phys, float(value))
        return frame, goals

    def _will_start(self, dev: Any, pos: Any) -> bool:
        """Will a later entry of a scan pass its own checks? (This guard's answer left out.)"""
        self._local.predicting = True
        try:
            return bool(dev.isAllowed(pos)[0])
        except Exception:
            return False
        finally:
            self._local.predicting = False

    # --- the instrument now -----------------------------------------------------------------
    def _pose(self) -> Tuple[Dict[str, float], Dict[str, float]]:
        """Physical positions of the six axes, and {axis: physical target} of those moving: BUSY,
        or granted a target they have not reached (a motor that starts late)."""
        start, moving = {}, {}
        for axis, chain in self._chains.items():
            top = chain[0]
            start[axis] = self.to_physical(axis, 0, top.read())
            states = [d.status()[0] for d in chain]
            busy = status.BUSY in states
            grant = self._grants.get(axis)
            if grant is not None and busy:
                grant.seen_busy = True
            if grant is not None and not busy and (grant.stopped or grant.seen_busy or status.ERROR in states or
                                                   abs(start[axis] - grant.target) <= self.tolerance(axis)):
                self._grants.pop(axis, None)  # arrived, ended, stopped or failed: it will not start by itself
                grant = None
            if busy:
                tgt = getattr(top, "target", None)
                moving[axis] = self.to_physical(axis, 0, tgt) if tgt is not None else \
                    (grant.target if grant else start[axis])
            elif grant is not None:
                moving[axis] = grant.target
            self._watch_rest(axis, start[axis], busy or grant is not None)
        return start, moving

    def _watch_rest(self, axis: str, now: float, moving: bool) -> None:
        """An axis that NICOS did not move but whose reading jumped (re-zeroed outside NICOS, a
        controller reset, moved by hand) refuses its moves until ``confirmzero``."""
        rest = self._rest.get(axis)
        if moving:
            self._rest.pop(axis, None)
            return
        self._rest[axis] = now
        if rest is not None and abs(now - rest) > max(JUMP_DEG, 10 * self.tolerance(axis)) and \
                axis not in self._rezeroed:
            top = self._chains[axis][0]
            self._rezeroed[axis] = (f"{top} ({axis}) reads {now:g} deg physical, but was at rest at {rest:g} and "
                                    f"NICOS did not move it (re-zeroed, reset or moved outside NICOS?): the guard "
                                    f"would check the wrong pose; confirm the reading is the real angle with "
                                    f"{self}.confirmzero({str(top)!r})")
            self.log.warning(self._rezeroed[axis])

    def tolerance(self, axis: str) -> float:
        return max(1e-3, float(getattr(self._chains[axis][0], "precision", 0) or 0))

    # --- one question -------------------------------------------------------------------------
    def _ask(self, start, goals, moving, begun, frame=None) -> Tuple[bool, str]:
        target = {a: t for a, t in moving.items() if a not in goals}
        target.update({a: t for a, (_, t, _) in goals.items()})
        what = describe({name: u for name, _, u in goals.values()})
        still = {self._names.get(a, a): t for a, t in moving.items() if a not in goals}
        if still:
            what += f" while {describe(still)} still moving"
        key = (id(frame), self._memo.key(start, target, self._checker.mode)) if frame is not None else None
        decision = self._memo.get(key) if key is not None else None
        if decision is None:
            t0 = time.monotonic()
            decision = self._checker.check(start, target, what, started_at=begun)
            self._rtts = (self._rtts + [time.monotonic() - t0])[-20:]
            if key is not None:
                self._memo.put(key, (frame, decision))
        elif decision[0] is not frame:
            return self._ask(start, goals, moving, begun)  # another command that reused the id
        else:
            decision = decision[1]
        return decision

    def _unusable(self) -> str:
        return self._error or self._refresh() or self._config_problem()

    def _refuses_all(self, dev: Any) -> bool:
        """While the guard is unusable: does ``dev`` refuse? The guard's devices do; every device
        does while an axis' alias points nowhere (any of them may be that axis)."""
        from .gate import REG
        return self._lost_alias or REG.guarded_name(dev) or self.locate(dev) is not None

    # --- NICOS's question (no side effects) ---------------------------------------------------
    def isAdevTargetAllowed(self, adev, adevtarget):
        if getattr(self._local, "predicting", False):
            return True, ""
        begun = time.monotonic()
        try:
            why = self._unusable()
            if why:
                return False, why
            found = self.locate(adev)
            if found is None:
                return True, ""  # not (any more) one of ours
            axis, level = found
            if axis in self._rezeroed:
                return False, self._rezeroed[axis]
            grant = self._grants.get(axis)
            if level > 0 and grant is not None and not grant.stopped and \
                    abs(grant.target - self.to_physical(axis, level, float(adevtarget))) <= SAME_DEG:
                return True, ""  # the Axis above it was granted this target
            frame, goals = self._goals([(adev, adevtarget, False)])
            start, moving = self._pose()
            if self._covered(frame, goals, axis, start, moving):
                return True, ""  # the start this asks about is part of an approved command
            decision = self._ask(start, goals, moving, begun, frame)
            if decision[0] and frame is not None:  # a command that is starting (not a bare isAllowed)
                self._lift(goals)
            return decision
        except Exception as err:  # fail closed, whatever went wrong
            return False, f"collision guard refuses {adev} -> {adevtarget!r}: {type(err).__name__}: {err}"

    # --- the start ------------------------------------------------------------------------------
    def gate(self, dev: Any, orig: Any, target: Any) -> Any:
        """Called instead of ``dev.doStart(target)``: starts it if the guard allows, else raises."""
        from nicos.core import LimitError, MoveError

        from .gate import LOCK

        if not LOCK.acquire(timeout=self.rpctimeout + 1.0):
            raise MoveError(dev, f"collision guard {self} is busy with another start for over "
                                 f"{self.rpctimeout + 1.0:g} s: not started")
        try:
            try:
                ok, why, axis = self._gate(dev, target)
            except Exception as err:  # fail closed
                ok, why, axis = False, f"collision guard refuses {dev} -> {target!r}: {type(err).__name__}: {err}", \
                    None
            if not ok:
                raise LimitError(dev, f"moving to {dev.format(target, unit=True)} is not allowed: {why}")
            try:
                result = orig(target)
            except BaseException:
                if axis is not None:
                    grant = self._grants.pop(axis, None)
                    if grant is not None and grant.approval is not None:
                        grant.approval.void = True  # it did not start: the rest of its command asks again
                raise
            if axis is not None:
                self._settle(axis)
                self._watch_if_moving(self._grants.get(axis))
            return result
        finally:
            LOCK.release()

    def _gate(self, dev: Any, target: Any) -> Tuple[bool, str, Optional[str]]:
        begun = time.monotonic()
        why = self._unusable()
        if why:
            return (False, why, None) if self._refuses_all(dev) else (True, "", None)
        found = self.locate(dev)
        if found is None:
            stale = self._stale(dev)
            return (False, stale, None) if stale else (True, "", None)
        axis, level = found
        if axis in self._rezeroed:
            return False, self._rezeroed[axis], None
        phys = self.to_physical(axis, level, float(target))
        grant = self._grants.get(axis)
        if level > 0 and grant is not None and not grant.stopped and abs(grant.target - phys) <= SAME_DEG:
            return True, "", None  # the Axis above it was granted this target
        frame, goals = self._goals([(dev, target, False)])
        start, moving = self._pose()
        approval = self._covered(frame, goals, axis, start, moving)
        if approval is not None:
            self._lift(goals)
            approval.started.add(axis)
            self._grant(axis, goals[axis][1], approval)
            return True, "", axis
        ok, why = self._ask(start, goals, moving, begun, frame)
        if not ok:
            return False, why, None
        self._lift(goals)
        approval = Approval(frame, {a: t for a, (_, t, _) in goals.items()}, start,
                            {a: t for a, t in moving.items() if a not in goals})
        approval.started.add(axis)
        self._local.approval = approval if frame is not None else None
        self._grant(axis, goals[axis][1], approval)
        target_all = dict(approval.moving)
        target_all.update(approval.goals)
        approval.watch = (start, target_all)
        return True, "", axis

    def _lift(self, goals) -> None:
        """An approved command is not blocked by the dynamic limits: the user's limits back on its
        axes (see :mod:`tasguard.nicos.limits`)."""
        limits = getattr(self, "_limits", None)
        if limits is not None:
            limits.release(list(goals))

    def _stale(self, dev: Any) -> str:
        """Why ``dev`` may not start when it has the name of one of the axes' devices but is another
        object (re-created while the device above it still drives the old one)."""
        for axis, chain in self._chains.items():
            for d in chain:
                if str(d) == str(dev) and d is not dev:
                    above = chain[0] if d is not chain[0] else d
                    return (f"{dev} was created again, but {axis} is still driven through the old {d} (by {above}): "
                            f"re-create {above} too (RemoveDevice({str(above)!r}); CreateDevice({str(above)!r}))")
        return ""

    def _covered(self, frame, goals, axis, start, moving) -> Optional[Approval]:
        approval: Optional[Approval] = getattr(self._local, "approval", None)
        if approval is None:
            return None
        tol = {a: self.tolerance(a) for a in start}
        ok = approval.covers(frame, {a: t for a, (_, t, _) in goals.items()}, axis, start, moving, tol)
        return approval if ok else None

    def _grant(self, axis: str, target: float, approval: Approval) -> None:
        self._grants[axis] = Grant(target, approval)
        self._rest.pop(axis, None)  # NICOS moves it now
        self._halts.pop(axis, None)

    def _settle(self, axis: str) -> None:
        """A start that is over at once (an instant motor): its grant ends, its rest begins."""
        grant, chain = self._grants.get(axis), self._chains.get(axis)
        if grant is None or chain is None:
            return
        if any(d.status()[0] == status.BUSY for d in chain):
            grant.seen_busy = True
            return
        now = self.to_physical(axis, 0, chain[0].read(0))
        if grant.seen_busy or abs(now - grant.target) <= self.tolerance(axis):
            self._grants.pop(axis, None)
            self._rest[axis] = now

    def completed(self, dev: Any) -> None:
        """A wait on ``dev`` saw its move completed: the axis is at rest now (unless its motor has
        not started yet: a late start keeps its grant)."""
        found = self.locate(dev)
        if found is not None:
            self._settle(found[0])

    def _watch_if_moving(self, grant: Optional[Grant]) -> None:
        """After a start: the approved command gets its watcher once one of its started (or
        already moving) axes is not at rest at its target; a move that is over at once (an
        instant motor) needs none."""
        approval = grant.approval if grant is not None else None
        if approval is None or approval.watch is None or approval.watching:
            return
        if not self.watchmoves or self._mode == SIMULATION:
            return
        for axis in set(approval.started) | set(approval.moving):
            chain = self._chains.get(axis)
            goal = approval.watch[1].get(axis)
            if chain is None or goal is None:
                continue
            if any(d.status()[0] == status.BUSY for d in chain) or \
                    abs(self.to_physical(axis, 0, chain[0].read()) - goal) > self.tolerance(axis):
                approval.watching = True
                self.moveApproved(*approval.watch)
                return

    # --- what the gate reports -----------------------------------------------------------------
    def stopped(self, dev: Any) -> None:
        """A guarded device was stopped: its grant ends when it is at rest."""
        found = self.locate(dev)
        if found is not None:
            grant = self._grants.get(found[0])
            if grant is not None:
                grant.stopped = True

    def halted(self, axes, why: str) -> None:
        """The watcher stopped these axes: the next wait on them raises (CollisionStop)."""
        for axis in axes:
            self._halts[axis] = why
            grant = self._grants.get(axis)
            if grant is not None:
                grant.stopped = True

    def take_halt(self, dev: Any) -> str:
        found = self.locate(dev)
        if found is None:
            return ""
        return self._halts.pop(found[0], "")
