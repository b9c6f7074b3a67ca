"""The watcher's MonitorMotion stream, pipelined: samples go out on their schedule without
waiting for the previous answer, so a link whose round trip is longer than the daemon's silence
timeout (0.25 s) still delivers a sample every ``1 / watchrate`` s. An answer is due within the
answer timeout after its sample was sent; a sample left unanswered longer, or a broken stream,
is a STOP (``no_answer``, ``stream_broken``), as with :class:`tasguard.monitor.Monitor`.
"""
from __future__ import annotations

import queue
import threading
import time
from collections import OrderedDict
from typing import Any, Callable, List, Mapping, Sequence, Tuple

import grpc

from ..client import monitor_start
from ..monitor import MonitorAnswer, answer_from_pb, sample_pb
from ..v1 import guard_pb2 as pb

_END = object()


class PipelinedMonitor:
    def __init__(self, client: Any, command: Mapping[str, Any], start_t_s: float, answer_timeout_s: float,
                 clock: Callable[[], float] = time.monotonic):
        self._timeout = float(answer_timeout_s)
        self._clock = clock
        self._target = client.target
        self._requests: "queue.Queue[Any]" = queue.Queue()
        self._answers: "queue.Queue[Any]" = queue.Queue()
        self._pending: "OrderedDict[float, float]" = OrderedDict()  # sample t_s -> when it was sent
        self._moving: Tuple[str, ...] = ()
        self._requests.put(pb.MonitorMotionRequest(start=monitor_start(command, None, start_t_s)))
        self._call = client._stub.MonitorMotion(iter(self._requests.get, _END), metadata=client._metadata())
        threading.Thread(target=self._read, name="tasguard-watch-stream", daemon=True).start()

    def _read(self) -> None:
        try:
            for r in self._call:
                self._answers.put(answer_from_pb(r))
        except grpc.RpcError as err:
            self._answers.put(err)
        self._answers.put(_END)

    def send(self, t_s: float, angles: Mapping[str, float], moving: Sequence[str]) -> None:
        self._moving = tuple(moving) or self._moving
        self._pending[t_s] = self._clock()
        self._requests.put(sample_pb(t_s, angles, None, moving))

    def answers(self, wait_s: float = 0.0) -> List[Tuple[MonitorAnswer, float]]:
        """The answers that arrived (each with its round trip, s), and a STOP for a broken stream
        or an answer overdue; waits at most ``wait_s`` for the first."""
        out: List[Tuple[MonitorAnswer, float]] = []
        first = True
        while True:
            try:
                item = self._answers.get(timeout=wait_s) if first and wait_s > 0 else self._answers.get_nowait()
            except queue.Empty:
                break
            first = False
            now = self._clock()
            if item is _END or isinstance(item, grpc.RpcError):
                detail = item.details() if isinstance(item, grpc.RpcError) else "closed by the daemon"
                out.append((self._stop(self._clock(), "stream_broken", f"the monitor stream broke ({detail}): stop"),
                            0.0))
                return out
            sent = None
            for t in [t for t in self._pending if t <= item.t_s]:
                sent = self._pending.pop(t)
            out.append((item, now - sent if sent is not None else 0.0))
            if item.stop:
                return out
        now = self._clock()
        if self._pending:
            _, sent = next(iter(self._pending.items()))
            if now - sent > self._timeout:
                out.append((self._stop(now, "no_answer", f"no answer from the guard at {self._target} within "
                                                         f"{self._timeout:.2f} s: stop"), 0.0))
        return out

    def _stop(self, t_s: float, cause: str, reason: str) -> MonitorAnswer:
        return MonitorAnswer(t_s=t_s, advice="STOP", cause=cause, reason=reason, stop_axes=self._moving)

    def close(self) -> None:
        self._requests.put(_END)
        self._call.cancel()

    def __enter__(self) -> "PipelinedMonitor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

