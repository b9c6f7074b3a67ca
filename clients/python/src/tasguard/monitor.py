"""The live motion monitor (MonitorMotion): stream samples of a running move, get CONTINUE/STOP.

    with guard.monitor(command={"start": {...}, "target": {"a4": -60}}) as m:
        while moving:
            answer = m.sample(time.monotonic(), {"a2": .., "a4": ..}, moving=["a4"])
            if answer.stop:
                stop_the_motors(answer.stop_axes)

or as an iterator over answers: ``for answer in guard.monitor(samples=iterable): ...``. With
:class:`tasguard.AsyncGuardClient`, the same as :class:`AsyncMonitor`: ``async with c.monitor()
as m: answer = await m.sample(...)``, ``async for answer in c.monitor(samples=...)``.

Fail-safe on the client side too: a broken stream, or no answer within ``answer_timeout_s``,
comes back as a STOP answer (``cause`` ``"stream_broken"`` or ``"no_answer"``), never as silence.
"""
from __future__ import annotations

import asyncio
import queue
import threading
from dataclasses import dataclass, field
from typing import Any, AsyncIterator, Dict, Iterable, Iterator, Mapping, Optional, Sequence, Tuple

import grpc

from . import vocab
from .errors import InvalidArgument
from .v1 import guard_pb2 as pb

_AXES = ("a1", "a2", "a3", "a4", "a5", "a6")


@dataclass(frozen=True)
class MonitorAnswer:
    t_s: float
    advice: str  # "CONTINUE" | "STOP"
    reason: str
    cause: str = ""  # "" for CONTINUE; see the proto's StopCause, plus "stream_broken", "no_answer"
    stop_axes: Tuple[str, ...] = ()
    warnings: Tuple[str, ...] = ()
    clearance_m: float = 0.0
    time_to_contact_s: Optional[float] = None  # None: no contact within the horizon
    contact_bodies: Tuple[str, ...] = ()
    stopping_margin_s: float = 0.0
    braking_time_s: float = 0.0
    deviation_deg: Optional[Dict[str, float]] = None
    velocities_deg_per_s: Dict[str, float] = field(default_factory=dict)
    moving_axes: Tuple[str, ...] = ()
    server_time_s: float = 0.0

    @property
    def stop(self) -> bool:
        return self.advice == "STOP"


def _angles(msg: pb.Angles) -> Dict[str, float]:
    return {a: getattr(msg, f"{a}_deg") for a in _AXES if msg.HasField(f"{a}_deg")}


def answer_from_pb(r: pb.MonitorMotionResponse) -> MonitorAnswer:
    # Fail closed: only an explicit CONTINUE continues; an unset or unknown advice stops.
    go = r.advice == pb.ADVICE_CONTINUE
    cause = vocab.STOP_CAUSES.get(r.cause, "unknown")
    reason = r.reason
    if not go and r.advice != pb.ADVICE_STOP:
        cause = cause or "unknown"
        reason = f"the daemon sent no valid advice ({r.advice}): stopping. {reason}".rstrip()
    return MonitorAnswer(
        t_s=r.t_s, advice="CONTINUE" if go else "STOP", reason=reason, cause=cause,
        stop_axes=tuple(r.stop_axes), warnings=tuple(r.warnings),
        clearance_m=r.clearance_m,
        time_to_contact_s=r.time_to_contact_s if r.HasField("time_to_contact_s") else None,
        contact_bodies=tuple(r.contact_bodies), stopping_margin_s=r.stopping_margin_s,
        braking_time_s=r.braking_time_s,
        deviation_deg=_angles(r.deviation_deg) if r.HasField("deviation_deg") else None,
        velocities_deg_per_s=_angles(r.velocities_deg_per_s), moving_axes=tuple(r.moving_axes),
        server_time_s=r.server_time_s)


def _axes_pb(d: Optional[Mapping[str, Any]], where: str) -> Optional[pb.Angles]:
    if d is None:
        return None
    msg = pb.Angles()
    for key, value in d.items():
        axis = key[:-4] if key.endswith("_deg") else key
        if axis not in _AXES:
            raise InvalidArgument(f"{where}.{key}: unknown axis (use a1..a6)", field=f"{where}.{key}")
        if value is not None:
            setattr(msg, f"{axis}_deg", float(value))
    return msg


def sample_pb(t_s: float, angles: Mapping[str, float], velocities: Optional[Mapping[str, float]] = None,
              moving: Sequence[str] = ()) -> pb.MonitorMotionRequest:
    """One sample (motor degrees, deg/s); numbers are checked by the daemon, naming the field."""
    return pb.MonitorMotionRequest(sample=pb.MotionSample(
        t_s=float(t_s), angles=_axes_pb(angles, "angles"),
        velocities_deg_per_s=_axes_pb(velocities, "velocities"), moving_axes=list(moving)))


def _broken(t_s: float, cause: str, reason: str, axes: Sequence[str]) -> MonitorAnswer:
    return MonitorAnswer(t_s=t_s, advice="STOP", cause=cause, reason=reason, stop_axes=tuple(axes))


class _Stream:
    """What the sync and the asyncio monitor share: the moving axes, and a broken stream or a
    missing answer latched as a final STOP answer."""

    def __init__(self, target: str, answer_timeout_s: float, samples: Optional[Iterable[Any]]):
        self._target = target
        self._timeout = answer_timeout_s
        self._samples = samples
        self._moving: Tuple[str, ...] = ()
        self._stopped: Optional[MonitorAnswer] = None

    def _begin(self, moving: Sequence[str]) -> Tuple[Optional[MonitorAnswer], Tuple[str, ...]]:
        """(the latched STOP, if the stream is over), and the axes to stop if it breaks now."""
        if self._stopped is not None and self._stopped.cause in ("stream_broken", "no_answer"):
            return self._stopped, ()
        axes = tuple(moving) or self._moving
        self._moving = tuple(moving)
        return None, axes

    def _no_answer(self, t_s: float, axes: Sequence[str]) -> MonitorAnswer:
        return self._latch(_broken(t_s, "no_answer", f"no answer from the guard at {self._target} "
                                   f"within {self._timeout:.2f} s: stop", axes))

    def _broke(self, t_s: float, detail: str, axes: Sequence[str]) -> MonitorAnswer:
        return self._latch(_broken(t_s, "stream_broken", f"the monitor stream broke ({detail}): stop", axes))

    def _answer(self, item: MonitorAnswer, t_s: float) -> Optional[MonitorAnswer]:
        """The answer to the sample sent at ``t_s`` (or a STOP), else None: an older one, read on."""
        if item.stop or item.t_s >= t_s:
            if item.stop:
                self._stopped = self._stopped or item
            return item
        return None

    def _latch(self, a: MonitorAnswer) -> MonitorAnswer:
        self._stopped = a
        self.close()
        return a

    def _dicts(self) -> Iterator[Tuple[float, Dict[str, float], Any, Any]]:
        if self._samples is None:
            raise TypeError("iterate a monitor opened with samples=...")
        for s in self._samples:
            yield s["t_s"], {a: s[a] for a in _AXES if a in s}, s.get("v"), s.get("moving", ())

    def close(self) -> None:
        raise NotImplementedError


class Monitor(_Stream):
    """One MonitorMotion stream (one move). Not thread-safe: one caller sends samples."""

    _END = object()

    def __init__(self, stub, metadata, target: str, start: Optional[pb.MonitorStart] = None,
                 samples: Optional[Iterable[Any]] = None, answer_timeout_s: float = 0.3):
        super().__init__(target, answer_timeout_s, samples)
        self._requests: "queue.Queue[Any]" = queue.Queue()
        self._answers: "queue.Queue[Any]" = queue.Queue()
        self.error: Optional[grpc.RpcError] = None
        if start is not None:
            self._requests.put(pb.MonitorMotionRequest(start=start))
        self._call = stub.MonitorMotion(iter(self._requests.get, self._END), metadata=metadata)
        self._reader = threading.Thread(target=self._read, name="tasguard-monitor", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        try:
            for r in self._call:
                self._answers.put(answer_from_pb(r))
        except grpc.RpcError as err:
            self.error = err
            self._answers.put(err)
        self._answers.put(self._END)

    def sample(self, t_s: float, angles: Mapping[str, float], velocities: Optional[Mapping[str, float]] = None,
               moving: Sequence[str] = ()) -> MonitorAnswer:
        """Sends one sample and waits for its answer (at most ``answer_timeout_s``)."""
        latched, axes = self._begin(moving)
        if latched is not None:
            return latched
        self._requests.put(sample_pb(t_s, angles, velocities, moving))
        while True:
            try:
                item = self._answers.get(timeout=self._timeout)
            except queue.Empty:
                return self._no_answer(t_s, axes)
            if item is self._END or isinstance(item, grpc.RpcError):
                return self._broke(t_s, item.details() if isinstance(item, grpc.RpcError) else "closed by the daemon",
                                   axes)
            answer = self._answer(item, t_s)
            if answer is not None:
                return answer

    def __iter__(self) -> Iterator[MonitorAnswer]:
        """With ``samples=``: one answer per sample (dicts ``{"t_s", "a1".., "v": {..}, "moving": [..]}``)."""
        for t_s, angles, v, moving in self._dicts():
            yield self.sample(t_s, angles, v, moving)

    def close(self) -> None:
        self._requests.put(self._END)
        self._call.cancel()

    def __enter__(self) -> "Monitor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncMonitor(_Stream):
    """:class:`Monitor` on ``grpc.aio``: ``await m.sample(...)``, ``async with``, ``async for``.

    The same answers and the same fail-safe: a broken stream, or no answer within
    ``answer_timeout_s``, comes back as a STOP answer, and that STOP is final."""

    def __init__(self, stub, metadata, target: str, start: Optional[pb.MonitorStart] = None,
                 samples: Optional[Iterable[Any]] = None, answer_timeout_s: float = 0.3):
        super().__init__(target, answer_timeout_s, samples)
        self._call = stub.MonitorMotion(metadata=metadata)
        self._start = start

    async def _details(self, err: BaseException) -> str:
        if isinstance(err, grpc.RpcError):
            return err.details()
        try:  # a write to a finished call: the call's own status says why
            return await asyncio.wait_for(self._call.details(), self._timeout) or "closed by the daemon"
        except Exception:
            return f"{type(err).__name__}: {err}"

    async def sample(self, t_s: float, angles: Mapping[str, float],
                     velocities: Optional[Mapping[str, float]] = None, moving: Sequence[str] = ()) -> MonitorAnswer:
        """Sends one sample and waits for its answer (at most ``answer_timeout_s`` in all)."""
        latched, axes = self._begin(moving)
        if latched is not None:
            return latched
        request = sample_pb(t_s, angles, velocities, moving)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self._timeout
        try:
            if self._start is not None:
                await asyncio.wait_for(self._call.write(pb.MonitorMotionRequest(start=self._start)), self._timeout)
                self._start = None
            await asyncio.wait_for(self._call.write(request), max(0.0, deadline - loop.time()))
        except asyncio.TimeoutError:
            return self._no_answer(t_s, axes)
        except (grpc.RpcError, asyncio.InvalidStateError) as err:
            return self._broke(t_s, await self._details(err), axes)
        while True:
            try:
                item = await asyncio.wait_for(self._call.read(), max(0.0, deadline - loop.time()))
            except asyncio.TimeoutError:
                return self._no_answer(t_s, axes)
            except grpc.RpcError as err:
                return self._broke(t_s, err.details(), axes)
            if item is grpc.aio.EOF:
                return self._broke(t_s, "closed by the daemon", axes)
            answer = self._answer(answer_from_pb(item), t_s)
            if answer is not None:
                return answer

    def __aiter__(self) -> AsyncIterator[MonitorAnswer]:
        """With ``samples=``: one answer per sample, as :meth:`Monitor.__iter__`."""
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[MonitorAnswer]:
        for t_s, angles, v, moving in self._dicts():
            yield await self.sample(t_s, angles, v, moving)

    def close(self) -> None:
        self._call.cancel()

    async def __aenter__(self) -> "AsyncMonitor":
        return self

    async def __aexit__(self, *exc) -> None:
        self.close()
