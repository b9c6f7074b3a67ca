"""GuardClient: plain dicts in motor degrees in, small frozen dataclasses out."""
from __future__ import annotations

import math
import time
from dataclasses import asdict
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Union

import grpc

from . import types as t
from . import vocab
from .monitor import Monitor
from .ranges import AxisRanges, ranges_from_pb, ranges_request
from .errors import GuardError, InvalidArgument, Unavailable, Unreachable, from_rpc_error
from .v1 import guard_pb2 as pb
from .v1 import guard_pb2_grpc as pb_grpc
from .v1 import health_pb2

SERVICE = "tasguard.v1.GuardService"
AXES = ("a1", "a2", "a3", "a4", "a5", "a6")
HKLE_KEYS = {"h": "h", "k": "k", "l": "l", "energy_mev": "energy_mev", "e": "energy_mev", "E": "energy_mev",
             "energy": "energy_mev"}

_MODES = vocab.MODES
_STRATEGIES = vocab.STRATEGIES
_EXPORTS = {None: pb.EXPORT_FORMAT_UNSPECIFIED, **vocab.EXPORT_FORMATS}
_SHAPES = ("box", "cylinder", "sphere", "capsule")
_VEC_KEYS = {"box": ("center", "size"), "cylinder": ("base",), "sphere": ("center",), "capsule": ("a", "b")}
_SCALAR_KEYS = {"box": ("yaw_deg",), "cylinder": ("radius_m", "height_m"), "sphere": ("radius_m",),
                "capsule": ("radius_m",)}
HEALTH_CHECK = "/grpc.health.v1.Health/Check"


# --- conversions ---------------------------------------------------------------------------
def _num(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            return float(value)
        except (TypeError, ValueError):
            raise InvalidArgument(f"{where}: must be a number, got {value!r}", field=where) from None
    return float(value)


def angles_pb(d: Optional[Mapping[str, Any]], where: str) -> Optional[pb.Angles]:
    """{"a2": 90, "a4_deg": -60} → pb.Angles (unset axes stay unset)."""
    if d is None:
        return None
    if isinstance(d, pb.Angles):
        return d
    if not isinstance(d, Mapping):
        raise InvalidArgument(f"{where}: expected a dict of motor angles, got {type(d).__name__}", field=where)
    msg = pb.Angles()
    for key, value in d.items():
        axis = key[:-4] if key.endswith("_deg") else key
        if axis not in AXES:
            raise InvalidArgument(f"{where}.{key}: unknown axis (use a1..a6)", field=f"{where}.{key}")
        if value is None:
            continue
        setattr(msg, f"{axis}_deg", _num(value, f"{where}.{axis}_deg"))
    return msg


def angles_dict(msg: pb.Angles) -> Dict[str, float]:
    return {a: getattr(msg, f"{a}_deg") for a in AXES if msg.HasField(f"{a}_deg")}


def hkle_pb(d: Mapping[str, Any], where: str) -> pb.Hkle:
    msg = pb.Hkle()
    for key, value in d.items():
        name = HKLE_KEYS.get(key)
        if name is None:
            raise InvalidArgument(f"{where}.{key}: unknown key (use h, k, l, energy_mev)", field=f"{where}.{key}")
        setattr(msg, name, _num(value, f"{where}.{name}"))
    return msg


def position_pb(d: Optional[Mapping[str, Any]], where: str) -> Optional[pb.Position]:
    """Angles dict or {"h", "k", "l", "energy_mev"} dict → pb.Position."""
    if d is None:
        return None
    if isinstance(d, pb.Position):
        return d
    if not isinstance(d, Mapping):
        raise InvalidArgument(f"{where}: expected a dict, got {type(d).__name__}", field=where)
    if any(k in HKLE_KEYS for k in d):
        if any(k not in HKLE_KEYS for k in d):
            raise InvalidArgument(f"{where}: mixes (h, k, l, E) and motor angles", field=where)
        return pb.Position(hkle=hkle_pb(d, f"{where}.hkle"))
    return pb.Position(angles=angles_pb(d, f"{where}.angles"))


def _mode(mode: Optional[str], where: str = "mode") -> int:
    if mode is None:
        return pb.MOTION_MODE_UNSPECIFIED
    try:
        return _MODES[str(mode).lower()]
    except KeyError:
        raise InvalidArgument(f"{where}: unknown mode {mode!r} (use {', '.join(_MODES)})", field=where) from None


def drive_command(start, target, mode="simultaneous", order=None, speeds=None, ignore_acceleration=False,
                  where="command") -> pb.DriveCommand:
    cmd = pb.DriveCommand(mode=_mode(mode, f"{where}.mode"), order=list(order or ()),
                          ignore_acceleration=bool(ignore_acceleration))
    if start is not None:
        cmd.start.CopyFrom(angles_pb(start, f"{where}.start"))
    if target is not None:
        cmd.target.CopyFrom(angles_pb(target, f"{where}.target"))
    if speeds is not None:
        cmd.speeds_deg_per_s.CopyFrom(angles_pb(speeds, f"{where}.speeds_deg_per_s"))
    return cmd


def monitor_start(command: Optional[Mapping[str, Any]] = None, versions: Optional[t.Versions] = None,
                  start_t_s: Optional[float] = None) -> Optional[pb.MonitorStart]:
    """The first MonitorMotion message (None when there is nothing to send): the drive command as
    validated (a dict with ``start``, ``target`` and optionally ``mode``, ``order``, ``speeds``,
    ``ignore_acceleration``; or a ``pb.DriveCommand``), the verdict's versions, the start time."""
    if command is None and versions is None and start_t_s is None:
        return None
    start = pb.MonitorStart()
    if isinstance(command, pb.DriveCommand):
        start.command.CopyFrom(command)
    elif command is not None:
        c = dict(command)
        start.command.CopyFrom(drive_command(c.pop("start", None), c.pop("target", None), where="start.command",
                                             **c))
    if versions is not None:
        start.versions.CopyFrom(pb.Versions(**asdict(versions)))
    if start_t_s is not None:
        start.start_t_s = float(start_t_s)
    return start


def _vec(value: Any, where: str) -> pb.Vec3:
    if isinstance(value, Mapping):
        get = lambda a: value.get(f"{a}_m", value.get(a, 0.0))  # noqa: E731
        return pb.Vec3(x_m=_num(get("x"), where), y_m=_num(get("y"), where), z_m=_num(get("z"), where))
    vals = list(value)
    if len(vals) == 2:
        vals.append(0.0)
    if len(vals) != 3:
        raise InvalidArgument(f"{where}: expected [x, y, z] in metres", field=where)
    return pb.Vec3(x_m=_num(vals[0], where), y_m=_num(vals[1], where), z_m=_num(vals[2], where))


def obstacle_pb(d: Union[Mapping[str, Any], t.Obstacle, pb.Obstacle], where: str = "obstacle") -> pb.Obstacle:
    """{"name": "dewar", "cylinder": {"base_m": [-1, -4, 0], "radius_m": 0.3, "height_m": 1.5}} → pb.Obstacle.

    Vector keys may be written as in the instrument TOML (``center_m``) or as in the proto
    (``center``), as [x, y, z] lists or {"x_m", "y_m", "z_m"} dicts.
    """
    if isinstance(d, pb.Obstacle):
        return d
    if isinstance(d, t.Obstacle):
        d = d.to_dict()
    if not isinstance(d, Mapping) or "name" not in d:
        raise InvalidArgument(f"{where}.name: an obstacle needs a name", field=f"{where}.name")
    msg = pb.Obstacle(name=str(d["name"]), padding_m=_num(d.get("padding_m", 0.0), f"{where}.padding_m"))
    shapes = [s for s in _SHAPES if s in d]
    if len(shapes) != 1:
        raise InvalidArgument(f"{where}.shape: give exactly one of {', '.join(_SHAPES)}", field=f"{where}.shape")
    shape = shapes[0]
    params = d[shape]
    sub = getattr(msg, shape)
    for key, value in params.items():
        base = key[:-2] if key.endswith("_m") and key[:-2] in _VEC_KEYS[shape] else key
        if base in _VEC_KEYS[shape]:
            getattr(sub, base).CopyFrom(_vec(value, f"{where}.{shape}.{base}"))
        elif key in _SCALAR_KEYS[shape]:
            setattr(sub, key, _num(value, f"{where}.{shape}.{key}"))
        else:
            raise InvalidArgument(f"{where}.{shape}.{key}: unknown key", field=f"{where}.{shape}.{key}")
    return msg


def _groups(flat: Any, n: int) -> List[List[Any]]:
    return [list(flat[k:k + n]) for k in range(0, len(flat), n)]


def obstacle_from_pb(msg: pb.Obstacle) -> t.Obstacle:
    shape = msg.WhichOneof("shape") or ""
    params: Dict[str, Any] = {}
    if shape == "hull":
        params["points_m"] = _groups(msg.hull.points_m, 3)
    elif shape == "mesh":
        m = msg.mesh
        params = {"vertices_m": _groups(m.vertices_m, 3), "triangles": _groups(m.triangles, 3),
                  "offset_m": [m.offset.x_m, m.offset.y_m, m.offset.z_m], "yaw_deg": m.yaw_deg}
    elif shape:
        sub = getattr(msg, shape)
        for key in _VEC_KEYS[shape]:
            v = getattr(sub, key)
            params[f"{key}_m"] = [v.x_m, v.y_m, v.z_m]
        for key in _SCALAR_KEYS[shape]:
            params[key] = getattr(sub, key)
    return t.Obstacle(name=msg.name, shape=shape, params=params, padding_m=msg.padding_m)


def versions_from_pb(msg: pb.Versions) -> t.Versions:
    return t.Versions(msg.obstacles_etag, msg.obstacles_version, msg.roadmap_version, msg.roadmap_obstacles_version)


def verdict_from_pb(v: pb.Verdict, versions: pb.Versions) -> t.Verdict:
    contact = None
    if v.HasField("contact"):
        c = v.contact
        contact = t.Contact(c.time_s, c.fraction, angles_dict(c.pose), tuple(c.bodies), c.distance_m)
    return t.Verdict(
        safe=v.safe, outcome=vocab.OUTCOMES.get(v.outcome, "unspecified"), reason=v.reason, contact=contact,
        min_clearance_m=v.min_clearance_m, duration_s=v.duration_s,
        last_safe_pose=angles_dict(v.last_safe_pose) if v.HasField("last_safe_pose") else None,
        last_safe_time_s=v.last_safe_time_s, last_safe_fraction=v.last_safe_fraction, tolerance_m=v.tolerance_m,
        versions=versions_from_pb(versions),
    )


def status_from_pb(s: pb.GetStatusResponse) -> t.Status:
    return t.Status(
        instrument=s.instrument, serving=s.serving, versions=versions_from_pb(s.versions),
        roadmap_age_s=s.roadmap_age_s, rebuild_state=vocab.REBUILD_STATES.get(s.rebuild_state, "unspecified"),
        rebuild_error=s.rebuild_error, last_build_time_s=s.last_build_time_s, obstacle_count=s.obstacle_count,
        build_version=s.build_version,
    )


def event_from_pb(e: pb.WatchEventsResponse):
    kind = e.WhichOneof("event")
    if kind == "status":
        return t.StatusEvent(status_from_pb(e.status))
    if kind == "obstacles_changed":
        m = e.obstacles_changed
        return t.ObstaclesChangedEvent(m.obstacles_version, m.obstacles_etag, m.actor)
    if kind == "rebuild_started":
        return t.RebuildStartedEvent(e.rebuild_started.obstacles_version)
    if kind == "rebuild_finished":
        m = e.rebuild_finished
        return t.RebuildFinishedEvent(m.roadmap_version, m.obstacles_version, m.build_time_s)
    if kind == "rebuild_failed":
        m = e.rebuild_failed
        return t.RebuildFailedEvent(m.obstacles_version, m.message)
    return None


# --- requests and responses of the calls (shared with tasguard.aio) ----------------------------
def channel_credentials(tls) -> Optional[grpc.ChannelCredentials]:
    """None/False → None (plaintext); True → system roots; a path → that PEM root; or credentials as is."""
    if tls is None or tls is False:
        return None
    if isinstance(tls, grpc.ChannelCredentials):
        return tls
    if tls is True:
        return grpc.ssl_channel_credentials()
    with open(tls, "rb") as f:
        return grpc.ssl_channel_credentials(root_certificates=f.read())


def auth_metadata(token: Optional[str]):
    return (("authorization", f"Bearer {token}"),) if token else None


def moves_request(moves: Iterable[Any]) -> pb.ValidateMovesRequest:
    cmds = []
    for i, m in enumerate(moves):
        where = f"commands[{i}]"
        if isinstance(m, Mapping):
            unknown = set(m) - {"start", "target", "mode", "order", "speeds", "ignore_acceleration"}
            if unknown:
                raise InvalidArgument(f"{where}: unknown keys {sorted(unknown)}", field=where)
            cmds.append(drive_command(m.get("start"), m.get("target"), m.get("mode", "simultaneous"),
                                      m.get("order"), m.get("speeds"), m.get("ignore_acceleration", False),
                                      where))
        else:
            start, target = m
            cmds.append(drive_command(start, target, where=where))
    return pb.ValidateMovesRequest(commands=cmds)


def plan_request(start, goal, strategy="shortest", export=None, mode=None, order=None,
                 speeds=None) -> pb.PlanPathRequest:
    try:
        strat = _STRATEGIES[strategy.lower()] if strategy else pb.STRATEGY_UNSPECIFIED
    except KeyError:
        raise InvalidArgument(f"strategy: unknown {strategy!r} (use {', '.join(_STRATEGIES)})",
                              field="strategy") from None
    key = export.lower() if isinstance(export, str) else export
    if key not in _EXPORTS:
        raise InvalidArgument(f"export_format: unknown {export!r} (use {', '.join(vocab.EXPORT_FORMATS)})",
                              field="export_format")
    req = pb.PlanPathRequest(strategy=strat, mode=_mode(mode), order=list(order or ()),
                             export_format=_EXPORTS[key])
    if start is not None:
        req.start.CopyFrom(position_pb(start, "start"))
    if goal is not None:
        req.goal.CopyFrom(position_pb(goal, "goal"))
    if speeds is not None:
        req.speeds_deg_per_s.CopyFrom(angles_pb(speeds, "speeds_deg_per_s"))
    return req


def plan_from_pb(r: pb.PlanPathResponse) -> t.Plan:
    return t.Plan(
        outcome=vocab.PLAN_OUTCOMES.get(r.outcome, "unspecified"), reason=r.reason,
        waypoints=tuple(angles_dict(w) for w in r.waypoints), direct=r.direct, length_deg=r.length_deg,
        travel_time_s=r.travel_time_s, min_clearance_m=r.min_clearance_m, min_clearance_deg=r.min_clearance_deg,
        export_text=r.export_text, versions=versions_from_pb(r.versions),
    )


def evaluate_request(current, targets, plan_paths=True, mode=None) -> pb.EvaluateTargetsRequest:
    req = pb.EvaluateTargetsRequest(mode=_mode(mode), plan_paths=bool(plan_paths))
    if current is not None:
        req.current.CopyFrom(angles_pb(current, "current"))
    for i, tg in enumerate(targets):
        req.targets.append(position_pb(tg, f"targets[{i}]"))
    return req


def evaluations_from_pb(r: pb.EvaluateTargetsResponse) -> t.Evaluations:
    evs = tuple(
        t.TargetEvaluation(
            reachable=e.reachable, safe_directly=e.safe_directly, direct_travel_time_s=e.direct_travel_time_s,
            path_travel_time_s=e.path_travel_time_s, path_length_deg=e.path_length_deg, reason=e.reason,
            target_angles=angles_dict(e.target_angles) if e.HasField("target_angles") else None,
            min_clearance_m=e.min_clearance_m,
        )
        for e in r.evaluations
    )
    return t.Evaluations(evs, versions_from_pb(r.versions))


def compute_angles_request(hkle=None, angles=None, kf=None, ki=None) -> pb.ComputeAnglesRequest:
    if (hkle is None) == (angles is None):
        raise InvalidArgument("input: give exactly one of hkle or angles", field="input")
    req = pb.ComputeAnglesRequest()
    if hkle is not None:
        req.hkle.CopyFrom(hkle_pb(hkle, "hkle"))
    else:
        req.angles.CopyFrom(angles_pb(angles, "angles"))
    if kf is not None:
        req.kf_per_angstrom = _num(kf, "kf_per_angstrom")
    if ki is not None:
        req.ki_per_angstrom = _num(ki, "ki_per_angstrom")
    return req


def computed_angles_from_pb(r: pb.ComputeAnglesResponse) -> t.ComputedAngles:
    h = r.hkle
    return t.ComputedAngles(angles_dict(r.angles), {"h": h.h, "k": h.k, "l": h.l, "energy_mev": h.energy_mev},
                            r.ki_per_angstrom, r.kf_per_angstrom)


def obstacles_from_pb(r: pb.GetObstaclesResponse) -> t.Obstacles:
    return t.Obstacles(tuple(obstacle_from_pb(o) for o in r.obstacles), versions_from_pb(r.versions))


def update_request(add=(), remove=(), move=(), replace=(), expected_etag=None, validate_only=False,
                   request_id=None, probe_poses=(), ops=None) -> pb.UpdateObstaclesRequest:
    req = pb.UpdateObstaclesRequest(expected_etag=expected_etag or "", validate_only=bool(validate_only),
                                    request_id=request_id or "")
    if ops is not None:
        req.ops.extend(ops)
    n = 0
    for name in remove:
        req.ops.append(pb.ObstacleOp(remove=str(name)))
        n += 1
    for item in replace:
        name, ob = (item["name"], item["obstacle"]) if isinstance(item, Mapping) else item
        req.ops.append(pb.ObstacleOp(replace=pb.ReplaceObstacle(
            name=str(name), obstacle=obstacle_pb(ob, f"ops[{n}].replace.obstacle"))))
        n += 1
    for item in move:
        name, delta = (item["name"], item["delta"]) if isinstance(item, Mapping) else item
        req.ops.append(pb.ObstacleOp(move=pb.MoveObstacle(name=str(name),
                                                          delta=_vec(delta, f"ops[{n}].move.delta"))))
        n += 1
    for ob in add:
        req.ops.append(pb.ObstacleOp(add=obstacle_pb(ob, f"ops[{n}].add")))
        n += 1
    for i, p in enumerate(probe_poses):
        req.probe_poses.append(angles_pb(p, f"probe_poses[{i}]"))
    return req


def update_result_from_pb(r: pb.UpdateObstaclesResponse) -> t.UpdateResult:
    return t.UpdateResult(r.applied, r.etag_before, r.etag_after, r.obstacles_version, tuple(r.newly_blocked),
                          r.replayed)


def render_request(path_from=None, path_to=None, width_px=None, height_px=None) -> pb.RenderConfigSpaceRequest:
    req = pb.RenderConfigSpaceRequest(width_px=width_px or 0, height_px=height_px or 0)
    if path_from is not None:
        req.path_from.CopyFrom(angles_pb(path_from, "path_from"))
    if path_to is not None:
        req.path_to.CopyFrom(angles_pb(path_to, "path_to"))
    return req


def render_timeout(default_s: float, timeout_s: Optional[float]) -> float:
    """Rendering gets at least 30 s unless the call sets its own deadline."""
    return max(default_s, 30) if timeout_s is None else timeout_s


def health_channel_call(channel):
    """The standard grpc.health.v1 Check call on ``channel`` (sync or aio), with our generated messages."""
    return channel.unary_unary(
        HEALTH_CHECK,
        request_serializer=health_pb2.HealthCheckRequest.SerializeToString,
        response_deserializer=health_pb2.HealthCheckResponse.FromString,
    )


def health_name(response: health_pb2.HealthCheckResponse) -> str:
    """The status's proto name ("SERVING", ...); "UNKNOWN" for a value this client does not know."""
    try:
        return health_pb2.HealthCheckResponse.ServingStatus.Name(response.status)
    except ValueError:
        return "UNKNOWN"


class _EventCall:
    """What the sync and async WatchEvents streams share: the call, cancelling it, and its errors."""

    def __init__(self, call, target: str):
        self._call = call
        self._target = target
        self._cancelled = False

    def _error(self, err: grpc.RpcError) -> Optional[GuardError]:
        """None when the stream ended by a cancel (ours or the server's), else the error to raise."""
        if self._cancelled or err.code() == grpc.StatusCode.CANCELLED:
            return None
        return from_rpc_error(err, self._target)

    def cancel(self) -> None:
        self._cancelled = True
        self._call.cancel()

    def close(self) -> None:
        self.cancel()


class EventStream(_EventCall):
    """Iterator of event dataclasses from WatchEvents; ``cancel()`` (or ``with``) ends it."""

    def __iter__(self) -> "EventStream":
        return self

    def __next__(self):
        while True:
            try:
                msg = next(self._call)
            except grpc.RpcError as err:
                raise (self._error(err) or StopIteration()) from None
            ev = event_from_pb(msg)
            if ev is not None:
                return ev

    def __enter__(self) -> "EventStream":
        return self

    def __exit__(self, *exc) -> None:
        self.cancel()


class _ClientCore:
    """The settings and channel both clients share; ``channels`` is ``grpc`` or ``grpc.aio``."""

    def __init__(self, channels, target: str, token: Optional[str], tls, timeout_s: float, retries: int,
                 backoff_s: float):
        self.target = target
        self.token = token.strip() if token else None
        self.timeout_s = timeout_s
        self.retries = max(0, int(retries))
        self.backoff_s = backoff_s
        creds = channel_credentials(tls)
        self._channel = (channels.insecure_channel(target) if creds is None
                         else channels.secure_channel(target, creds))
        self._stub = pb_grpc.GuardServiceStub(self._channel)
        self._health = health_channel_call(self._channel)


class GuardClient(_ClientCore):
    """Client of one tasguard daemon.

    ``tls``: None/False = plaintext; True = TLS with the system roots; a path = TLS trusting that
    PEM root certificate; or a ``grpc.ChannelCredentials``. Every call has a deadline of
    ``timeout_s`` (override per call with ``timeout_s=``). Read calls are retried ``retries``
    times with exponential backoff on UNAVAILABLE only; UpdateObstacles is never retried
    (pass ``request_id`` and retry yourself: the daemon replays the stored outcome).
    """

    def __init__(self, target: str = "127.0.0.1:50051", token: Optional[str] = None, tls=None,
                 timeout_s: float = 5, retries: int = 3, backoff_s: float = 0.2):
        super().__init__(grpc, target, token, tls, timeout_s, retries, backoff_s)

    # --- plumbing -------------------------------------------------------------------------
    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "GuardClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _metadata(self):
        return auth_metadata(self.token)

    def _call(self, method, request, idempotent: bool = True, timeout_s: Optional[float] = None):
        timeout = self.timeout_s if timeout_s is None else timeout_s
        attempts = 1 + (self.retries if idempotent else 0)
        delay = self.backoff_s
        for attempt in range(attempts):
            try:
                return method(request, timeout=timeout, metadata=self._metadata())
            except grpc.RpcError as err:
                error = from_rpc_error(err, self.target)
                if isinstance(error, Unavailable) and attempt + 1 < attempts:
                    time.sleep(delay)
                    delay *= 2
                    continue
                raise error from None
        raise AssertionError("unreachable")  # pragma: no cover

    # --- API ------------------------------------------------------------------------------
    def validate_move(self, start: Optional[Mapping[str, float]], target: Mapping[str, float],
                      mode: str = "simultaneous", order: Optional[Sequence[str]] = None,
                      speeds: Optional[Mapping[str, float]] = None, ignore_acceleration: bool = False,
                      timeout_s: Optional[float] = None) -> t.Verdict:
        """May I drive from ``start`` to ``target``? A refused move is a Verdict with safe=False."""
        cmd = drive_command(start, target, mode, order, speeds, ignore_acceleration)
        r = self._call(self._stub.ValidateMove, pb.ValidateMoveRequest(command=cmd), timeout_s=timeout_s)
        return verdict_from_pb(r.verdict, r.versions)

    def validate_moves(self, moves: Iterable[Any], timeout_s: Optional[float] = None) -> List[t.Verdict]:
        """Many drive commands: each a dict {"start", "target", "mode", "order", "speeds"} or a (start, target) pair."""
        r = self._call(self._stub.ValidateMoves, moves_request(moves), timeout_s=timeout_s)
        return [verdict_from_pb(v, r.versions) for v in r.verdicts]

    def plan_path(self, start: Optional[Mapping[str, float]], goal: Mapping[str, float], strategy: str = "shortest",
                  export: Optional[str] = None, mode: Optional[str] = None, order: Optional[Sequence[str]] = None,
                  speeds: Optional[Mapping[str, float]] = None, timeout_s: Optional[float] = None) -> t.Plan:
        """Plans a verified path. ``export``: None, "nicos", "nomad", "sics" or "csv"."""
        req = plan_request(start, goal, strategy, export, mode, order, speeds)
        return plan_from_pb(self._call(self._stub.PlanPath, req, timeout_s=timeout_s))

    def evaluate_targets(self, current: Optional[Mapping[str, float]], targets: Iterable[Mapping[str, float]],
                         plan_paths: bool = True, mode: Optional[str] = None,
                         timeout_s: Optional[float] = None) -> t.Evaluations:
        """Reachability, direct safety and travel times of many targets (angles or hkle dicts)."""
        req = evaluate_request(current, targets, plan_paths, mode)
        return evaluations_from_pb(self._call(self._stub.EvaluateTargets, req, timeout_s=timeout_s))

    def compute_angles(self, hkle: Optional[Mapping[str, float]] = None, angles: Optional[Mapping[str, float]] = None,
                       kf: Optional[float] = None, ki: Optional[float] = None,
                       timeout_s: Optional[float] = None) -> t.ComputedAngles:
        """(h, k, l, E) → motor angles, or motor angles → (h, k, l, E). Exactly one of hkle/angles."""
        req = compute_angles_request(hkle, angles, kf, ki)
        return computed_angles_from_pb(self._call(self._stub.ComputeAngles, req, timeout_s=timeout_s))

    def get_obstacles(self, timeout_s: Optional[float] = None) -> t.Obstacles:
        return obstacles_from_pb(self._call(self._stub.GetObstacles, pb.GetObstaclesRequest(), timeout_s=timeout_s))

    def update_obstacles(self, add: Sequence[Any] = (), remove: Sequence[str] = (), move: Sequence[Any] = (),
                         replace: Sequence[Any] = (), expected_etag: Optional[str] = None, validate_only: bool = False,
                         request_id: Optional[str] = None, probe_poses: Sequence[Mapping[str, float]] = (),
                         ops: Optional[Sequence[pb.ObstacleOp]] = None,
                         timeout_s: Optional[float] = None) -> t.UpdateResult:
        """Applies, all or nothing, in this order: remove, replace, move, add (or the explicit ``ops``).

        ``move``: (name, [dx, dy, dz]) pairs or {"name", "delta"} dicts; ``replace``: (name, obstacle)
        pairs or {"name", "obstacle"} dicts; ``add``: obstacle dicts. Needs the token when the daemon
        has one. Never retried automatically.
        """
        req = update_request(add, remove, move, replace, expected_etag, validate_only, request_id, probe_poses, ops)
        r = self._call(self._stub.UpdateObstacles, req, idempotent=False, timeout_s=timeout_s)
        return update_result_from_pb(r)

    def get_status(self, timeout_s: Optional[float] = None) -> t.Status:
        return status_from_pb(self._call(self._stub.GetStatus, pb.GetStatusRequest(), timeout_s=timeout_s))

    def watch_events(self, timeout_s: Optional[float] = None) -> EventStream:
        """Status first, then obstacle changes and rebuild events. No deadline unless ``timeout_s``."""
        call = self._stub.WatchEvents(pb.WatchEventsRequest(), timeout=timeout_s, metadata=self._metadata())
        return EventStream(call, self.target)

    def monitor(self, command: Optional[Mapping[str, Any]] = None, versions: Optional[t.Versions] = None,
                start_t_s: Optional[float] = None, samples: Optional[Iterable[Any]] = None,
                answer_timeout_s: float = 0.3) -> Monitor:
        """Opens a MonitorMotion stream for one move (see :mod:`tasguard.monitor`).

        ``command``: the drive command being executed, as validated: a dict with ``start``,
        ``target`` and optionally ``mode``, ``order``, ``speeds``, ``ignore_acceleration`` (or a
        ``pb.DriveCommand``). ``versions``: the verdict's versions. ``start_t_s``: client time the
        move started (default: the first sample's). No deadline: the stream lasts the move.
        """
        start = monitor_start(command, versions, start_t_s)
        return Monitor(self._stub, self._metadata(), self.target, start=start, samples=samples,
                       answer_timeout_s=answer_timeout_s)

    def get_axis_ranges(self, pose: Optional[Mapping[str, float]] = None,
                        timeout_s: Optional[float] = None) -> AxisRanges:
        """Each axis' free interval at ``pose`` (default: the instrument's current pose; unset axes
        from it): how far it may travel alone, the others held, without a contact or a limit."""
        return ranges_from_pb(self._call(self._stub.GetAxisRanges, ranges_request(pose), timeout_s=timeout_s))

    def render_config_space(self, path_from: Optional[Mapping[str, float]] = None,
                            path_to: Optional[Mapping[str, float]] = None, width_px: Optional[int] = None,
                            height_px: Optional[int] = None, timeout_s: Optional[float] = None) -> bytes:
        """PNG bytes of the configuration space, with the planned path from → to if both are given."""
        req = render_request(path_from, path_to, width_px, height_px)
        return self._call(self._stub.RenderConfigSpace, req, timeout_s=render_timeout(self.timeout_s, timeout_s)).png

    def health(self, service: str = SERVICE, timeout_s: Optional[float] = None) -> str:
        """grpc.health.v1 status: "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN" or "UNKNOWN"."""
        try:
            data = self._call(self._health, health_pb2.HealthCheckRequest(service=service), timeout_s=timeout_s)
        except GuardError as err:
            if err.code == grpc.StatusCode.NOT_FOUND:
                return "SERVICE_UNKNOWN"
            raise
        return health_name(data)

    def wait_serving(self, timeout_s: float = 60.0) -> None:
        """Blocks until health says SERVING (raises Unavailable/Unreachable after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        last: Optional[Exception] = None
        while time.monotonic() < deadline:
            try:
                if self.health(timeout_s=min(self.timeout_s, 2)) == "SERVING":
                    return
            except Unavailable as err:
                last = err
            time.sleep(0.1)
        if isinstance(last, Unreachable):
            raise last
        raise Unavailable(f"tasguard daemon at {self.target} not serving after {timeout_s:g} s",
                          code=grpc.StatusCode.UNAVAILABLE)


def is_finite_angles(d: Mapping[str, float]) -> bool:
    return all(math.isfinite(float(v)) for v in d.values())
