"""AsyncGuardClient: :class:`tasguard.GuardClient` on ``grpc.aio``, for asyncio programs.

Same constructor arguments, method names, results and errors as the sync client; requests are
built and responses converted by the same functions in :mod:`tasguard.client`. Create the client
inside the coroutine that uses it (a ``grpc.aio`` channel belongs to the running event loop)::

    async with AsyncGuardClient("127.0.0.1:50051") as c:
        v = await c.validate_move({"a2": 90, "a4": -90}, {"a4": -60})
        async for ev in c.watch_events():
            ...
"""
from __future__ import annotations

import asyncio
from typing import Any, Iterable, List, Mapping, Optional, Sequence

import grpc
import grpc.aio

from . import types as t
from .client import (SERVICE, _ClientCore, _EventCall, auth_metadata, compute_angles_request,
                     computed_angles_from_pb, drive_command, evaluate_request, evaluations_from_pb, event_from_pb,
                     health_name, monitor_start, moves_request, obstacles_from_pb, plan_from_pb, plan_request,
                     render_request, render_timeout, status_from_pb, update_request, update_result_from_pb,
                     verdict_from_pb)
from .errors import GuardError, Unavailable, Unreachable, from_rpc_error
from .monitor import AsyncMonitor
from .ranges import AxisRanges, ranges_from_pb, ranges_request
from .v1 import guard_pb2 as pb
from .v1 import health_pb2

__all__ = ["AsyncGuardClient", "AsyncEventStream", "AsyncMonitor"]


class AsyncEventStream(_EventCall):
    """Async iterator of event dataclasses from WatchEvents; ``cancel()`` (or ``async with``) ends it."""

    def __aiter__(self) -> "AsyncEventStream":
        return self

    async def __anext__(self):
        while True:
            try:
                msg = await self._call.read()
            except asyncio.CancelledError:
                if self._cancelled:  # our own cancel(); a cancelled task still propagates
                    raise StopAsyncIteration from None
                raise
            except grpc.RpcError as err:
                raise (self._error(err) or StopAsyncIteration()) from None
            if msg is grpc.aio.EOF:
                raise StopAsyncIteration
            ev = event_from_pb(msg)
            if ev is not None:
                return ev

    async def __aenter__(self) -> "AsyncEventStream":
        return self

    async def __aexit__(self, *exc) -> None:
        self.cancel()


class AsyncGuardClient(_ClientCore):
    """Client of one tasguard daemon for asyncio; see :class:`tasguard.GuardClient` for the arguments.

    Every call has a deadline of ``timeout_s``; read calls are retried ``retries`` times with
    exponential backoff (``asyncio.sleep``) on UNAVAILABLE only; UpdateObstacles is never retried.
    """

    def __init__(self, target: str = "127.0.0.1:50051", token: Optional[str] = None, tls=None,
                 timeout_s: float = 5, retries: int = 3, backoff_s: float = 0.2):
        super().__init__(grpc.aio, target, token, tls, timeout_s, retries, backoff_s)

    # --- plumbing -------------------------------------------------------------------------
    async def close(self) -> None:
        await self._channel.close()

    async def __aenter__(self) -> "AsyncGuardClient":
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()

    def _metadata(self):
        return auth_metadata(self.token)

    async def _call(self, method, request, idempotent: bool = True, timeout_s: Optional[float] = None):
        timeout = self.timeout_s if timeout_s is None else timeout_s
        attempts = 1 + (self.retries if idempotent else 0)
        delay = self.backoff_s
        for attempt in range(attempts):
            try:
                return await method(request, timeout=timeout, metadata=self._metadata())
            except grpc.RpcError as err:
                error = from_rpc_error(err, self.target)
                if isinstance(error, Unavailable) and attempt + 1 < attempts:
                    await asyncio.sleep(delay)
                    delay *= 2
                    continue
                raise error from None
        raise AssertionError("unreachable")  # pragma: no cover

    # --- API ------------------------------------------------------------------------------
    async def validate_move(self, start: Optional[Mapping[str, float]], target: Mapping[str, float],
                            mode: str = "simultaneous", order: Optional[Sequence[str]] = None,
                            speeds: Optional[Mapping[str, float]] = None, ignore_acceleration: bool = False,
                            timeout_s: Optional[float] = None) -> t.Verdict:
        """May I drive from ``start`` to ``target``? A refused move is a Verdict with safe=False."""
        cmd = drive_command(start, target, mode, order, speeds, ignore_acceleration)
        r = await self._call(self._stub.ValidateMove, pb.ValidateMoveRequest(command=cmd), timeout_s=timeout_s)
        return verdict_from_pb(r.verdict, r.versions)

    async def validate_moves(self, moves: Iterable[Any], timeout_s: Optional[float] = None) -> List[t.Verdict]:
        r = await self._call(self._stub.ValidateMoves, moves_request(moves), timeout_s=timeout_s)
        return [verdict_from_pb(v, r.versions) for v in r.verdicts]

    async def plan_path(self, start: Optional[Mapping[str, float]], goal: Mapping[str, float],
                        strategy: str = "shortest", export: Optional[str] = None, mode: Optional[str] = None,
                        order: Optional[Sequence[str]] = None, speeds: Optional[Mapping[str, float]] = None,
                        timeout_s: Optional[float] = None) -> t.Plan:
        req = plan_request(start, goal, strategy, export, mode, order, speeds)
        return plan_from_pb(await self._call(self._stub.PlanPath, req, timeout_s=timeout_s))

    async def evaluate_targets(self, current: Optional[Mapping[str, float]],
                               targets: Iterable[Mapping[str, float]], plan_paths: bool = True,
                               mode: Optional[str] = None, timeout_s: Optional[float] = None) -> t.Evaluations:
        req = evaluate_request(current, targets, plan_paths, mode)
        return evaluations_from_pb(await self._call(self._stub.EvaluateTargets, req, timeout_s=timeout_s))

    async def compute_angles(self, hkle: Optional[Mapping[str, float]] = None,
                             angles: Optional[Mapping[str, float]] = None, kf: Optional[float] = None,
                             ki: Optional[float] = None, timeout_s: Optional[float] = None) -> t.ComputedAngles:
        req = compute_angles_request(hkle, angles, kf, ki)
        return computed_angles_from_pb(await self._call(self._stub.ComputeAngles, req, timeout_s=timeout_s))

    async def get_obstacles(self, timeout_s: Optional[float] = None) -> t.Obstacles:
        r = await self._call(self._stub.GetObstacles, pb.GetObstaclesRequest(), timeout_s=timeout_s)
        return obstacles_from_pb(r)

    async def update_obstacles(self, add: Sequence[Any] = (), remove: Sequence[str] = (), move: Sequence[Any] = (),
                               replace: Sequence[Any] = (), expected_etag: Optional[str] = None,
                               validate_only: bool = False, request_id: Optional[str] = None,
                               probe_poses: Sequence[Mapping[str, float]] = (),
                               ops: Optional[Sequence[pb.ObstacleOp]] = None,
                               timeout_s: Optional[float] = None) -> t.UpdateResult:
        """As :meth:`tasguard.GuardClient.update_obstacles`; never retried automatically."""
        req = update_request(add, remove, move, replace, expected_etag, validate_only, request_id, probe_poses, ops)
        r = await self._call(self._stub.UpdateObstacles, req, idempotent=False, timeout_s=timeout_s)
        return update_result_from_pb(r)

    async def get_status(self, timeout_s: Optional[float] = None) -> t.Status:
        return status_from_pb(await self._call(self._stub.GetStatus, pb.GetStatusRequest(), timeout_s=timeout_s))

    def watch_events(self, timeout_s: Optional[float] = None) -> AsyncEventStream:
        """``async for ev in client.watch_events()``: status first, then obstacle changes and rebuild
        events. No deadline unless ``timeout_s``."""
        call = self._stub.WatchEvents(pb.WatchEventsRequest(), timeout=timeout_s, metadata=self._metadata())
        return AsyncEventStream(call, self.target)

    def monitor(self, command: Optional[Mapping[str, Any]] = None, versions: Optional[t.Versions] = None,
                start_t_s: Optional[float] = None, samples: Optional[Iterable[Any]] = None,
                answer_timeout_s: float = 0.3) -> AsyncMonitor:
        """As :meth:`tasguard.GuardClient.monitor`: ``async with c.monitor(...) as m: await
        m.sample(...)``, or ``async for answer in c.monitor(samples=...)``. No deadline."""
        start = monitor_start(command, versions, start_t_s)
        return AsyncMonitor(self._stub, self._metadata(), self.target, start=start, samples=samples,
                            answer_timeout_s=answer_timeout_s)

    async def get_axis_ranges(self, pose: Optional[Mapping[str, float]] = None,
                              timeout_s: Optional[float] = None) -> AxisRanges:
        """As :meth:`tasguard.GuardClient.get_axis_ranges`."""
        return ranges_from_pb(await self._call(self._stub.GetAxisRanges, ranges_request(pose), timeout_s=timeout_s))

    async def render_config_space(self, path_from: Optional[Mapping[str, float]] = None,
                                  path_to: Optional[Mapping[str, float]] = None, width_px: Optional[int] = None,
                                  height_px: Optional[int] = None, timeout_s: Optional[float] = None) -> bytes:
        req = render_request(path_from, path_to, width_px, height_px)
        r = await self._call(self._stub.RenderConfigSpace, req, timeout_s=render_timeout(self.timeout_s, timeout_s))
        return r.png

    async def health(self, service: str = SERVICE, timeout_s: Optional[float] = None) -> str:
        """grpc.health.v1 status: "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN" or "UNKNOWN"."""
        try:
            data = await self._call(self._health, health_pb2.HealthCheckRequest(service=service),
                                    timeout_s=timeout_s)
        except GuardError as err:
            if err.code == grpc.StatusCode.NOT_FOUND:
                return "SERVICE_UNKNOWN"
            raise
        return health_name(data)

    async def wait_serving(self, timeout_s: float = 60.0) -> None:
        """Waits until health says SERVING (raises Unavailable/Unreachable after ``timeout_s``)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        last: Optional[Exception] = None
        while loop.time() < deadline:
            try:
                if await self.health(timeout_s=min(self.timeout_s, 2)) == "SERVING":
                    return
            except Unavailable as err:
                last = err
            await asyncio.sleep(0.1)
        if isinstance(last, Unreachable):
            raise last
        raise Unavailable(f"tasguard daemon at {self.target} not serving after {timeout_s:g} s",
                          code=grpc.StatusCode.UNAVAILABLE)
