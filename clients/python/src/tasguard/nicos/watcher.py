"""The motion watcher: while the axes of an approved command move, their positions go through the
daemon's live motion monitor (``MonitorMotion``), and the axes are stopped when it says STOP or
when the stream breaks.

:meth:`TasGuard.moveApproved <tasguard.nicos.TasGuard.moveApproved>` starts one watcher per
approved command, in a thread of its own, before the axes start. It sends the drive command as
validated (all six start angles, the targets, the motion mode), then a sample every
``1 / watchrate`` seconds: the physical angles of the six axes (``read(maxage)``, from the cache
where it holds a value younger than one sample interval, else from the device) and the axes whose
status is BUSY. It watches until every axis of the command is at rest at its target, however late a motor
starts (air pads, brake release): a command whose axes are all idle and away from their targets
is waiting for its motors, and the stream is opened (with the pose then as the command's start)
only when one of them moves. It ends when all are at rest at their targets, or at rest after a
stop or an error (the guard's grant of the axis ended); the last sample is not sent (an instant
move's jump to its target would read as a very fast motion). A newer approved command replaces it
(that command includes the axes still moving); the replaced watcher stops nothing.

Stopping: on a STOP answer, on a broken stream, on no answer within its answer timeout (the
guard's ``watchtimeout``, or 3 measured round trips of the link when that is longer), and on any
error of the watcher itself, it calls ``stop()`` on every axis of the command and every axis that
is BUSY, each in a thread of its own (one slow controller does not delay the others), and logs one
error line with the axes and the daemon's reason; the next wait on those axes (``maw``, a scan)
raises :class:`~tasguard.nicos.gate.CollisionStop`, a ``MoveError`` that also ends a scan. Nothing in that path asks the daemon or waits
for it. NICOS's own ``stop()`` never asks the guard either.
"""
from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any, Callable, Deque, Dict, List, Mapping, Optional, Sequence, Tuple

from nicos.core import status
from nicos.utils import createThread

from ..monitor import MonitorAnswer
from .stream import PipelinedMonitor

_AT_TARGET_DEG = 1e-3  # at its target: within this, or within the device's precision


class MotionWatcher:
    """Watches one approved command (see the module). ``guard`` is the :class:`TasGuard`;
    ``start``/``target``: physical angles (axis -> deg) of the command as validated."""

    def __init__(self, guard: Any, client: Any, start: Mapping[str, float], target: Mapping[str, float],
                 mode: str, rate_hz: float, answer_timeout_s: float, clock: Callable[[], float] = time.monotonic):
        self._guard = guard
        self._client = client
        self._start = dict(start)
        self._target = dict(target)
        self._mode = mode
        self._period = 1.0 / float(rate_hz)
        self._answer_timeout_s = float(answer_timeout_s)
        self._clock = clock
        self._t0 = clock()
        self._cancelled = threading.Event()
        #: The answers so far (the last 100,000), for inspection.
        self.answers: Deque[MonitorAnswer] = deque(maxlen=100_000)
        #: Seconds from sending a sample to having its answer, per answered sample.
        self.round_trips_s: Deque[float] = deque(maxlen=100_000)
        #: Why the axes were stopped (the STOP answer, or the failure), None while they were not.
        self.stopped: Optional[MonitorAnswer] = None
        #: The devices it called stop() on.
        self.stopped_devices: List[Any] = []
        self.done = threading.Event()
        self._thread = createThread(f"tasguard watcher {describe_axes(self._target)}", self._run)

    def cancel(self) -> None:
        """Ends the watch without stopping anything (a newer command is watched instead)."""
        self._cancelled.set()

    def join(self, timeout: Optional[float] = None) -> bool:
        return self.done.wait(timeout)

    # --- the watch ----------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._watch()
        except Exception as err:  # fail closed: a watcher that cannot watch stops the move
            busy = self._busy_safely()
            self._halt(MonitorAnswer(t_s=self._clock(), advice="STOP", cause="watcher_failed",
                                     reason=f"the collision monitor failed ({type(err).__name__}: {err}): stop"),
                       busy)
        finally:
            self.done.set()

    def _watch(self) -> None:
        start = self._wait_for_motion()
        if start is None:
            return
        command = {"start": start, "target": self._target, "mode": self._mode}
        t0 = self._clock()
        with PipelinedMonitor(self._client, command, t0, self._answer_timeout_s, self._clock) as m:
            due = t0
            while not self._cancelled.is_set():
                now = self._clock()
                angles, busy = self.sample()
                if not busy and self._over(angles):
                    self._guard.log.debug("collision monitor: %s done, %d samples", describe_axes(self._target),
                                          len(self.answers))
                    return
                m.send(now, angles, busy)
                due = max(due + self._period, self._clock())
                while True:  # the answers until the next sample is due
                    for answer, rtt in m.answers(wait_s=max(0.0, due - self._clock())):
                        if self._cancelled.is_set():
                            return  # replaced meanwhile: the newer watcher answers for these axes
                        self.answers.append(answer)
                        if rtt:
                            self.round_trips_s.append(rtt)
                        if answer.stop:
                            self._halt(answer, busy)
                            return
                    if self._clock() >= due or self._cancelled.is_set():
                        break

    def _wait_for_motion(self) -> Optional[Dict[str, float]]:
        """Polls until an axis moves (BUSY, or away from the validated start); returns the pose then,
        or None when the command is over without moving (at its targets, stopped, refused)."""
        while not self._cancelled.is_set():
            angles, busy = self.sample()
            moved = any(abs(angles[a] - self._start.get(a, angles[a])) > self._tolerance(a) for a in self._target)
            if not busy and self._over(angles):
                return None
            if busy or moved:
                return dict(self._start) if not moved else angles
            self._cancelled.wait(self._period)
        return None

    def _over(self, angles: Mapping[str, float]) -> bool:
        """Nothing of the command is left to watch: at rest at the targets, or no axis has a grant
        any more (stopped, in error, replaced)."""
        if self._at_targets(angles):
            return True
        grants = getattr(self._guard, "_grants", None)
        return grants is not None and not any(a in grants for a in self._target)

    def _tolerance(self, axis: str) -> float:
        return max(_AT_TARGET_DEG, float(getattr(self._guard._real[axis], "precision", 0) or 0))

    def sample(self) -> Tuple[Dict[str, float], List[str]]:
        """(physical angles of the six axes, the axes whose status is BUSY)."""
        angles: Dict[str, float] = {}
        busy: List[str] = []
        for axis, real in list(self._guard._real.items()):
            angles[axis] = self._guard.physical(axis, real.read(self._period))
            if real.status(self._period)[0] == status.BUSY:
                busy.append(axis)
        return angles, busy

    def _at_targets(self, angles: Mapping[str, float]) -> bool:
        for axis, goal in self._target.items():
            if abs(angles[axis] - goal) > self._tolerance(axis):
                return False
        return True

    def _busy_safely(self) -> List[str]:
        out = []
        for axis, real in list(self._guard._real.items()):
            try:
                if real.status()[0] == status.BUSY:
                    out.append(axis)
            except Exception:
                out.append(axis)  # cannot tell: stop it
        return out

    # --- stopping -----------------------------------------------------------------------------
    def _halt(self, answer: MonitorAnswer, busy: Sequence[str]) -> None:
        """stop() on every axis of the command, and every busy one, in parallel; one log line."""
        axes = sorted(set(self._target) | set(busy) | set(answer.stop_axes))
        devices = [self._guard._real[a] for a in axes if a in self._guard._real]
        self.stopped, self.stopped_devices = answer, devices
        halted = getattr(self._guard, "halted", None)
        if halted is not None:
            halted(axes, f"collision monitor STOP: {answer.reason}")
        for dev in devices:
            createThread(f"tasguard stop {dev}", _stop, (dev, self._guard.log))
        self._guard.log.error("collision monitor: STOP, stopping %s: %s", ", ".join(map(str, devices)) or "nothing",
                              answer.reason)


def _stop(dev: Any, log: Any) -> None:
    try:
        dev.stop()
    except Exception as err:
        log.error("collision monitor: could not stop %s: %s", dev, err)


def describe_axes(target: Mapping[str, float]) -> str:
    return ", ".join(f"{a} -> {v:.6g}" for a, v in sorted(target.items())) or "nothing"
