"""Dynamic limits: each guarded motor's user limits narrowed to its free range while at rest.

The guard checks every start NICOS makes; a hand box, a second client or a NICOS bug that starts
a motor some other way is not asked. So, while the instrument is at rest, the guard writes each
axis' free range (``GetAxisRanges``: the largest interval around its value that it can travel
alone, the others held, without a contact or a limit; conservative) into the user limits of the
lowest device of the axis (the motor below an Axis; for a plain motor, itself), so that the
motor's own limit check refuses the rest. With EPICS motor records, the same numbers belong in
the record's dial limits (DHLM/DLLM), which the controller itself enforces.

- Never widening: the limits written are the user's limits intersected with the free range; the
  user's limits are remembered and written back on the way out (before an approved move starts,
  when the guard is shut down or ``dynamiclimits`` is switched off). A change of the limits by
  the user while narrowed becomes the new user's limits.
- An approved move is not blocked by them: the guard restores the user's limits of the axes of a
  command it has approved before they start (``release``), and narrows again only once every axis
  is at rest, no grant is outstanding and no approval is younger than ``HOLD_S``.
- At rest the ranges are recomputed when the pose changed, else every ``REFRESH_S``.
- The daemon unreachable or without ``GetAxisRanges``: the limits stay as they are (the guard
  still checks every start) and the reason is logged once.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Dict, Optional, Tuple

from nicos.core import status

REFRESH_S = 2.0  # at rest, recompute at least this often (obstacles may have changed)
HOLD_S = 1.0  # no narrowing within this after an approval
PERIOD_S = 0.2


class DynamicLimits:
    def __init__(self, guard: Any):
        self.guard = guard
        self.saved: Dict[str, Tuple[float, float]] = {}  # device name -> the user's limits
        self.applied: Dict[str, Tuple[float, float]] = {}  # device name -> what was written
        self.last_approval = 0.0
        self._last: Optional[Tuple[Any, float]] = None  # (pose key, when)
        self._why = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"tasguard limits {guard}", daemon=True)
        self._thread.start()

    # --- the devices ------------------------------------------------------------------------
    def _device(self, axis: str) -> Any:
        return self.guard._chains[axis][-1]

    def _user_limits(self, dev: Any) -> Tuple[float, float]:
        name = str(dev)
        now = tuple(float(x) for x in dev.userlimits)
        if name in self.applied and self._same(now, self.applied[name]):
            return self.saved[name]
        self.saved[name] = now  # not narrowed by us (or changed by the user since): the user's
        self.applied.pop(name, None)
        return now

    @staticmethod
    def _same(a, b) -> bool:
        return abs(a[0] - b[0]) <= 1e-9 and abs(a[1] - b[1]) <= 1e-9

    def release(self, axes) -> None:
        """Before an approved command starts: the user's limits back on its axes."""
        from .gate import LOCK
        self.last_approval = time.monotonic()
        with LOCK:
            self._release(axes)
        self.last_approval = time.monotonic()

    def _release(self, axes) -> None:
        for axis in axes:
            chain = self.guard._chains.get(axis)
            if chain is None:
                continue
            dev = chain[-1]
            name = str(dev)
            if name in self.applied:
                if self._same(tuple(float(x) for x in dev.userlimits), self.applied[name]):
                    dev.userlimits = self.saved[name]
                self.applied.pop(name, None)

    def restore_all(self) -> None:
        self.release(list(self.guard._chains))

    def close(self) -> None:
        self._stop.set()
        try:
            self.restore_all()
        except Exception as err:
            self.guard.log.warning("could not restore the user's limits: %s", err)

    # --- narrowing --------------------------------------------------------------------------
    def _at_rest(self) -> bool:
        g = self.guard
        if time.monotonic() - self.last_approval < HOLD_S:
            return False
        g._pose()  # ends the grants of axes at rest at their targets
        if g._grants:
            return False
        return not any(d.status()[0] == status.BUSY for c in g._chains.values() for d in c)

    def _run(self) -> None:
        from .gate import LOCK
        while not self._stop.wait(PERIOD_S):
            if not LOCK.acquire(blocking=False):
                continue
            try:
                if self.guard.dynamiclimits and not self.guard._unusable() and self._at_rest():
                    self.narrow()
            except Exception as err:
                self._note(f"{type(err).__name__}: {err}")
            finally:
                LOCK.release()

    def _note(self, why: str) -> None:
        if why != self._why:
            self._why = why
            self.guard.log.warning("dynamic limits not updated: %s", why)

    def narrow(self, force: bool = False) -> None:
        """Writes the free ranges at the current pose into the limits (with the session's lock held)."""
        g = self.guard
        pose = {a: g.to_physical(a, 0, c[0].read(0)) for a, c in g._chains.items()}
        key = tuple(sorted((a, round(v, 6)) for a, v in pose.items()))
        if not force and self._last is not None and self._last[0] == key and \
                time.monotonic() - self._last[1] < REFRESH_S and self._intact():
            return
        ask = getattr(g._checker.client, "get_axis_ranges", None)
        if ask is None:
            self._note("this tasguard client has no get_axis_ranges (GetAxisRanges)")
            return
        ranges = ask(pose, timeout_s=g.rpctimeout)
        for axis in g._chains:
            r = ranges[axis]
            dev = self._device(axis)
            off = g.to_physical(axis, len(g._chains[axis]) - 1, 0.0)
            user = self._user_limits(dev)
            lo, hi = max(user[0], r.lower.deg - off), min(user[1], r.upper.deg - off)
            if lo > hi:  # no travel at all: the value itself
                lo = hi = max(user[0], min(user[1], pose[axis] - off))
            new = (lo, hi)
            if not self._same(tuple(float(x) for x in dev.userlimits), new):
                dev.userlimits = new
            self.applied[str(dev)] = tuple(float(x) for x in dev.userlimits)
        self._last = (key, time.monotonic())
        self._why = ""

    def _intact(self) -> bool:
        for axis in self.guard._chains:
            dev = self._device(axis)
            mine = self.applied.get(str(dev))
            if mine is None or not self._same(tuple(float(x) for x in dev.userlimits), mine):
                return False
        return True
