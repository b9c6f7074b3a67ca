"""NICOS helpers that need no NICOS: the one-command check, and planned paths as maw calls.

The NICOS devices themselves (the guard controller and the guarded TAS) are in
:mod:`tasguard.nicos`, which imports ``nicos.core`` and is only imported by NICOS setups. This
module is what they share with tools that run outside NICOS:

- :class:`MoveChecker` asks the daemon about ONE drive command (all axes that move, from one start
  pose, together) with one deadline and no retries, and turns every failure into a refusal.
- :func:`path_targets`, :func:`maw_calls` and :func:`run_path` turn a planned path into ``maw``
  calls, one per segment.

Angles here are the daemon's motor angles: the physical (dial) angles of the instrument file.
Converting NICOS user values (``read()`` = physical − offset) is :mod:`tasguard.nicos`'s job.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from .. import vocab
from ..client import AXES
from ..errors import GuardError, Unavailable
from ..types import Plan

Decision = Tuple[bool, str]

#: NICOS device names of the TAS axes (the motor names of the embedded default instrument).
TAS_MOTORS: Dict[str, str] = {"mth": "a1", "mtt": "a2", "sth": "a3", "stt": "a4", "ath": "a5", "att": "a6"}
#: The motion modes, the proto's MotionMode words.
MODES: Tuple[str, ...] = tuple(vocab.MODES)
#: Order of the axes within one maw call, the same as the daemon's NICOS export (scattering axes first).
EXPORT_ORDER = ("a4", "a2", "a6", "a3", "a1", "a5")


def finite(value: Any) -> Optional[float]:
    """``float(value)`` if it is a finite number (not a bool), else None."""
    if isinstance(value, bool):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def fmt_deg(value: Any) -> str:
    v = finite(value)
    return f"{v:.6g} deg" if v is not None else repr(value)


def describe(moves: Mapping[str, Any]) -> str:
    """{"stt": -175.0, "mtt": 60} -> "stt -> -175 deg, mtt -> 60 deg"."""
    return ", ".join(f"{name} -> {fmt_deg(v)}" for name, v in moves.items()) or "nothing"


def checked_map(axis_map: Mapping[str, str]) -> Dict[str, str]:
    """Device name -> axis a1..a6, each axis at most once (raises ValueError naming the entry)."""
    out: Dict[str, str] = {}
    for name, axis in axis_map.items():
        if axis not in AXES:
            raise ValueError(f"axismap[{name!r}] = {axis!r}: use one of {', '.join(AXES)}")
        if axis in out.values():
            other = next(n for n, a in out.items() if a == axis)
            raise ValueError(f"axismap: {other!r} and {name!r} are both mapped to {axis}")
        out[str(name)] = axis
    return out


class MoveChecker:
    """One drive command -> one ``ValidateMove``; every failure is a refusal with the reason.

    ``client`` is a :class:`tasguard.GuardClient` (build it with ``retries=0``: a veto must not
    retry behind the caller's back). ``deadline_s`` bounds the whole check: the RPC gets what is
    left of it when it is sent.
    """

    def __init__(self, client: Any, mode: str = "simultaneous", deadline_s: float = 2.0,
                 clock: Callable[[], float] = time.monotonic):
        if mode not in MODES:
            raise ValueError(f"motionmode {mode!r}: use one of {', '.join(MODES)}")
        self.client = client
        self.mode = mode
        self.deadline_s = float(deadline_s)
        self._clock = clock

    def check(self, start: Mapping[str, Any], target: Mapping[str, Any], what: str,
              started_at: Optional[float] = None) -> Decision:
        """May the axes in ``target`` (axis -> physical deg) drive together from ``start``?

        ``start`` must hold all six axes. ``what`` names the move for the message, in the user's
        terms ("stt -> -175 deg, mtt -> 60 deg"). ``started_at`` (the clock's time when the caller
        began the check) makes the deadline cover the caller's own work too.
        """
        refuse = f"collision guard refuses {what}"
        missing = [a for a in AXES if a not in start]
        if missing:
            return False, f"{refuse}: current position of {', '.join(missing)} unknown"
        for label, angles in (("current position", start), ("target", target)):
            for axis, value in angles.items():
                if axis not in AXES:
                    return False, f"{refuse}: {axis} is not a tasguard axis"
                if finite(value) is None:
                    return False, f"{refuse}: {label} of {axis} is {value!r}, not a finite number"
        if not target:
            return True, ""
        begun = self._clock() if started_at is None else started_at
        left = self.deadline_s - (self._clock() - begun)
        if left <= 0:
            return False, f"{refuse}: no time left of the {self.deadline_s:g} s deadline"
        try:
            verdict = self.client.validate_move({a: float(v) for a, v in start.items()},
                                                {a: float(v) for a, v in target.items()},
                                                mode=self.mode, timeout_s=left)
        except Unavailable as err:
            return False, f"{refuse}: {err}; moves stay refused until the tasguard daemon answers"
        except GuardError as err:
            return False, f"{refuse}: the check failed: {err}"
        except Exception as err:  # fail closed, whatever went wrong
            return False, f"{refuse}: the check failed: {type(err).__name__}: {err}"
        if verdict.safe:
            return True, ""
        return False, f"{refuse}: {verdict.reason or verdict.outcome}"


# --- planned paths as maw calls ------------------------------------------------------------------
Waypoints = Union[Plan, Sequence[Mapping[str, float]]]


def path_targets(plan: Waypoints, axis_map: Optional[Mapping[str, str]] = None,
                 tolerance: float = 1e-6) -> List[Dict[str, float]]:
    """One {device: position} dict per segment of the path. Only axes that change by more than
    ``tolerance`` degrees are listed, in EXPORT_ORDER. The first waypoint is the start and is not
    driven to. ``axis_map``: device -> axis (default: TAS_MOTORS). Positions are the daemon's
    (physical) angles; with NICOS offsets set, drive through the guard device, which converts."""
    if isinstance(plan, Plan):
        if not plan.found:
            raise ValueError(f"no path to drive: {plan.outcome}: {plan.reason}")
        waypoints: Sequence[Mapping[str, float]] = plan.waypoints
    else:
        waypoints = plan
    devices = {axis: name for name, axis in checked_map(axis_map or TAS_MOTORS).items()}
    steps: List[Dict[str, float]] = []
    prev: Dict[str, float] = {}
    for i, w in enumerate(waypoints):
        w = {(k[:-4] if k.endswith("_deg") else k): float(v) for k, v in w.items()}
        step = {}
        for axis in EXPORT_ORDER:
            if i and axis in w and (axis not in prev or abs(w[axis] - prev[axis]) > tolerance):
                if axis not in devices:
                    raise ValueError(f"waypoint {i} moves {axis}, which has no NICOS device in axis_map")
                step[devices[axis]] = w[axis]
        prev.update(w)
        if step:
            steps.append(step)
    return steps


def maw_calls(plan: Waypoints, axis_map: Optional[Mapping[str, str]] = None,
              tolerance: float = 1e-6) -> List[Tuple[Any, ...]]:
    """The path as maw argument tuples: [("stt", -60.0, "mtt", 60.0), ...], one per segment."""
    return [tuple(x for kv in step.items() for x in kv) for step in path_targets(plan, axis_map, tolerance)]


def run_path(plan: Waypoints, maw_func: Callable[..., Any], axis_map: Optional[Mapping[str, str]] = None,
             guard: Any = None, tolerance: float = 1e-6) -> int:
    """Drives the path segment by segment and returns the number of maw calls.

    Without ``guard``, each segment is ``maw_func("stt", -60.0, "mtt", 60.0, ...)`` with the
    path's angles as they are (right when no axis has a NICOS offset). With ``guard`` (the
    :class:`tasguard.nicos.TasGuard` device), each segment is ``maw_func(guard, {"stt": ..., "mtt":
    ...})``: the guard converts the path's physical angles to each axis' user value
    (``guard.user_targets``) and checks the segment as one move. A refused segment raises (NICOS:
    LimitError) and the path stops there.
    """
    if guard is not None:
        steps = path_targets(plan, {a: a for a in AXES}, tolerance)
        for step in steps:
            maw_func(guard, guard.user_targets(step))
        return len(steps)
    steps = path_targets(plan, axis_map, tolerance)
    for step in steps:
        maw_func(*(x for kv in step.items() for x in kv))
    return len(steps)


__all__ = ["TAS_MOTORS", "EXPORT_ORDER", "MODES", "MoveChecker", "describe", "checked_map", "path_targets",
           "maw_calls", "run_path"]
