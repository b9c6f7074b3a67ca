"""What an answer of the daemon is good for, and for how long.

- :class:`Approval`: the daemon approved one drive command (a start pose, and the targets of every
  axis that moves: those of the NICOS command that will start, and the remaining motion of the
  axes already moving). It lets the other starts of the SAME command (the next device of a
  ``maw``, the axes a TAS move starts) start without a new question, only while the command goes
  as approved: the device set still to start is the approved one (a device that was skipped,
  e.g. refused by its own limits in a scan, voids it), each target is the approved one, every
  axis that has not started is where it was, and nothing else started meanwhile.
- :class:`Grant`: an axis started under an approval is "moving to its target" for every later
  check until it is at rest at that target (however late its motor starts), stopped, or in error.
  The motor below an Axis may start to the granted target (the Axis' positioning thread does, also
  again on a retry) without a new question.
- :class:`Memo`: the same question (start, targets, mode) asked again by the same command within
  ``ttl_s`` gets the same answer (``isAllowed`` asks just before ``doStart`` does); a later
  command asks the daemon again (the obstacles may have changed).
"""
from __future__ import annotations

import threading
import time
from typing import Any, Dict, Optional, Set, Tuple

SAME_DEG = 1e-6  # a target within this of the approved one is the approved one


class Approval:
    def __init__(self, frame: Any, goals: Dict[str, float], start: Dict[str, float], moving: Dict[str, float]):
        self.frame = frame
        self.thread = threading.get_ident()
        self.goals = dict(goals)
        self.start = dict(start)
        self.moving = dict(moving)  # axes moving at the check (not in goals), their targets
        self.started: Set[str] = set()
        self.watch: Optional[Tuple[Dict[str, float], Dict[str, float]]] = None  # (start, targets) to watch
        self.watching = False
        self.void = False  # a start of it failed: it covers nothing more

    def covers(self, frame: Any, goals: Dict[str, float], axis: str, start: Dict[str, float],
               moving: Dict[str, float], tolerance: Dict[str, float]) -> bool:
        """May ``axis`` start under this approval, the command's remaining ``goals`` being as given
        and the axes at ``start`` with ``moving`` in motion?"""
        if self.void or frame is None or frame is not self.frame or self.thread != threading.get_ident():
            return False
        if axis in self.started or axis not in goals:
            return False
        for a, t in goals.items():  # nothing new, every target as approved
            if a not in self.goals or abs(self.goals[a] - t) > SAME_DEG:
                return False
        for a in self.goals:  # nothing approved was skipped
            if a not in self.started and a not in goals:
                return False
        for a, now in start.items():
            if a in self.started:
                continue  # it moves (or arrived) as approved
            if a in moving:
                if a not in self.moving or abs(self.moving[a] - moving[a]) > SAME_DEG:
                    return False  # started by something else meanwhile
                continue
            if a in self.moving:
                continue  # it was moving at the check and has arrived
            if abs(now - self.start.get(a, float("nan"))) > tolerance.get(a, 1e-3):
                return False
        return True


class Grant:
    """An axis' approved target, until it is at rest there (or stopped, or in error)."""

    def __init__(self, target: float, approval: Optional[Approval] = None):
        self.target = float(target)
        self.approval = approval
        self.stopped = False
        self.seen_busy = False  # it has moved: at rest again, the move is over wherever it is
        self.t = time.monotonic()


class Memo:
    def __init__(self, ttl_s: float = 1.0, size: int = 16):
        self.ttl_s = ttl_s
        self.size = size
        self._d: Dict[Any, Tuple[float, Tuple[bool, str]]] = {}
        self._lock = threading.Lock()

    @staticmethod
    def key(start: Dict[str, float], target: Dict[str, float], mode: str) -> Any:
        return (tuple(sorted((a, round(v, 9)) for a, v in start.items())),
                tuple(sorted((a, round(v, 9)) for a, v in target.items())), mode)

    def get(self, key: Any) -> Optional[Tuple[bool, str]]:
        with self._lock:
            hit = self._d.get(key)
            if hit is None or time.monotonic() - hit[0] > self.ttl_s:
                return None
            return hit[1]

    def put(self, key: Any, decision: Tuple[bool, str]) -> None:
        with self._lock:
            if len(self._d) >= self.size:
                self._d.clear()
            self._d[key] = (time.monotonic(), decision)
