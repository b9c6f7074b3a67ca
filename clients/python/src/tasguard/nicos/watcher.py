"""The motion watcher: while the axes of an approved command move, their positions go through the
daemon's live motion monitor (``MonitorMotion``), and the axes are stopped when it says STOP or
when the stream breaks.

:meth:`TasGuard.moveApproved <tasguard.nicos.TasGuard.moveApproved>` starts one watcher per
approved command, in a thread of its own, before the axes start. It sends the drive command as
validated (all six start angles, the targets, the motion mode), then a sample every
``1 / watchrate`` seconds: the physical angles of the six axes (``read(maxage)``, from the cache
where it holds a value younger than one sample interval, else from the device) and the axes whose
status is BUSY. It ends, at the first sample where none of them is BUSY, once the move began (or
the axes are at their targets, or they have not started within ``START_GRACE_S`` of the check: a
command that NICOS refused later starts nothing); that sample is not sent (the motion is over, and
an instant move's jump to its target would read as a very fast motion). A newer approved command
replaces it (that command includes the axes still moving); the replaced watcher stops nothing.

Stopping: on a STOP answer, on a broken stream, on no answer within ``watchtimeout``, and on any
error of the watcher itself, it calls ``stop()`` on every axis of the command and every axis that
is BUSY, each in a thread of its own (one slow controller does not delay the others), and logs one
error line with the axes and the daemon's reason. Nothing in that path asks the daemon or waits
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

#: A command whose axes have not started this long after its check is taken as not started.
START_GRACE_S = 5.0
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
        #: Seconds from reading a sample to having its answer, per sample (as ``answers``).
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
        command = {"start": self._start, "target": self._target, "mode": self._mode}
        with self._client.monitor(command=command, start_t_s=self._t0,
                                  answer_timeout_s=self._answer_timeout_s) as m:
            began = False
            due = self._t0
            while not self._cancelled.is_set():
                now = self._clock()
                angles, busy = self.sample()
                if not busy and (began or self._at_targets(angles) or now - self._t0 > START_GRACE_S):
                    # over (nothing left to stop): an instant move's jump to its target is not sent
                    self._guard.log.debug("collision monitor: %s done, %d samples", describe_axes(self._target),
                                          len(self.answers))
                    return
                answer = m.sample(now, angles, moving=busy)
                if self._cancelled.is_set():
                    return  # replaced meanwhile: the newer watcher answers for these axes
                self.answers.append(answer)
                self.round_trips_s.append(self._clock() - now)
                if answer.stop:
                    self._halt(answer, busy)
                    return
                began = began or bool(busy)
                due = max(due + self._period, self._clock())
                self._cancelled.wait(due - self._clock())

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
            tolerance = max(_AT_TARGET_DEG, float(getattr(self._guard._real[axis], "precision", 0) or 0))
            if abs(angles[axis] - goal) > tolerance:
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
