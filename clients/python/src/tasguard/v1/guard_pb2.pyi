from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class MotionMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    MOTION_MODE_UNSPECIFIED: _ClassVar[MotionMode]
    MOTION_MODE_SIMULTANEOUS: _ClassVar[MotionMode]
    MOTION_MODE_SEQUENTIAL: _ClassVar[MotionMode]
    MOTION_MODE_LINEAR: _ClassVar[MotionMode]

class Outcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OUTCOME_UNSPECIFIED: _ClassVar[Outcome]
    OUTCOME_SAFE: _ClassVar[Outcome]
    OUTCOME_CONTACT: _ClassVar[Outcome]
    OUTCOME_START_IN_COLLISION: _ClassVar[Outcome]
    OUTCOME_UNDECIDED: _ClassVar[Outcome]

class Strategy(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    STRATEGY_UNSPECIFIED: _ClassVar[Strategy]
    STRATEGY_SHORTEST: _ClassVar[Strategy]
    STRATEGY_CLEARANCE: _ClassVar[Strategy]

class ExportFormat(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    EXPORT_FORMAT_UNSPECIFIED: _ClassVar[ExportFormat]
    EXPORT_FORMAT_NICOS: _ClassVar[ExportFormat]
    EXPORT_FORMAT_NOMAD: _ClassVar[ExportFormat]
    EXPORT_FORMAT_SICS: _ClassVar[ExportFormat]
    EXPORT_FORMAT_CSV: _ClassVar[ExportFormat]

class PlanOutcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PLAN_OUTCOME_UNSPECIFIED: _ClassVar[PlanOutcome]
    PLAN_OUTCOME_FOUND: _ClassVar[PlanOutcome]
    PLAN_OUTCOME_START_BLOCKED: _ClassVar[PlanOutcome]
    PLAN_OUTCOME_GOAL_BLOCKED: _ClassVar[PlanOutcome]
    PLAN_OUTCOME_NO_PATH: _ClassVar[PlanOutcome]
    PLAN_OUTCOME_UNDECIDED: _ClassVar[PlanOutcome]

class RebuildState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    REBUILD_STATE_UNSPECIFIED: _ClassVar[RebuildState]
    REBUILD_STATE_IDLE: _ClassVar[RebuildState]
    REBUILD_STATE_BUILDING: _ClassVar[RebuildState]
    REBUILD_STATE_FAILED: _ClassVar[RebuildState]

class Advice(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ADVICE_UNSPECIFIED: _ClassVar[Advice]
    ADVICE_CONTINUE: _ClassVar[Advice]
    ADVICE_STOP: _ClassVar[Advice]

class StopCause(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    STOP_CAUSE_UNSPECIFIED: _ClassVar[StopCause]
    STOP_CAUSE_COLLISION: _ClassVar[StopCause]
    STOP_CAUSE_LIMIT: _ClassVar[StopCause]
    STOP_CAUSE_CONTACT_AHEAD: _ClassVar[StopCause]
    STOP_CAUSE_OFF_TRAJECTORY: _ClassVar[StopCause]
    STOP_CAUSE_SILENCE: _ClassVar[StopCause]
    STOP_CAUSE_COMMAND_UNSAFE: _ClassVar[StopCause]
    STOP_CAUSE_UNKNOWN_MOTION: _ClassVar[StopCause]

class RangeBound(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RANGE_BOUND_UNSPECIFIED: _ClassVar[RangeBound]
    RANGE_BOUND_LIMIT: _ClassVar[RangeBound]
    RANGE_BOUND_CONTACT: _ClassVar[RangeBound]
    RANGE_BOUND_ENDLESS: _ClassVar[RangeBound]
    RANGE_BOUND_COLLISION: _ClassVar[RangeBound]
    RANGE_BOUND_UNDECIDED: _ClassVar[RangeBound]
MOTION_MODE_UNSPECIFIED: MotionMode
MOTION_MODE_SIMULTANEOUS: MotionMode
MOTION_MODE_SEQUENTIAL: MotionMode
MOTION_MODE_LINEAR: MotionMode
OUTCOME_UNSPECIFIED: Outcome
OUTCOME_SAFE: Outcome
OUTCOME_CONTACT: Outcome
OUTCOME_START_IN_COLLISION: Outcome
OUTCOME_UNDECIDED: Outcome
STRATEGY_UNSPECIFIED: Strategy
STRATEGY_SHORTEST: Strategy
STRATEGY_CLEARANCE: Strategy
EXPORT_FORMAT_UNSPECIFIED: ExportFormat
EXPORT_FORMAT_NICOS: ExportFormat
EXPORT_FORMAT_NOMAD: ExportFormat
EXPORT_FORMAT_SICS: ExportFormat
EXPORT_FORMAT_CSV: ExportFormat
PLAN_OUTCOME_UNSPECIFIED: PlanOutcome
PLAN_OUTCOME_FOUND: PlanOutcome
PLAN_OUTCOME_START_BLOCKED: PlanOutcome
PLAN_OUTCOME_GOAL_BLOCKED: PlanOutcome
PLAN_OUTCOME_NO_PATH: PlanOutcome
PLAN_OUTCOME_UNDECIDED: PlanOutcome
REBUILD_STATE_UNSPECIFIED: RebuildState
REBUILD_STATE_IDLE: RebuildState
REBUILD_STATE_BUILDING: RebuildState
REBUILD_STATE_FAILED: RebuildState
ADVICE_UNSPECIFIED: Advice
ADVICE_CONTINUE: Advice
ADVICE_STOP: Advice
STOP_CAUSE_UNSPECIFIED: StopCause
STOP_CAUSE_COLLISION: StopCause
STOP_CAUSE_LIMIT: StopCause
STOP_CAUSE_CONTACT_AHEAD: StopCause
STOP_CAUSE_OFF_TRAJECTORY: StopCause
STOP_CAUSE_SILENCE: StopCause
STOP_CAUSE_COMMAND_UNSAFE: StopCause
STOP_CAUSE_UNKNOWN_MOTION: StopCause
RANGE_BOUND_UNSPECIFIED: RangeBound
RANGE_BOUND_LIMIT: RangeBound
RANGE_BOUND_CONTACT: RangeBound
RANGE_BOUND_ENDLESS: RangeBound
RANGE_BOUND_COLLISION: RangeBound
RANGE_BOUND_UNDECIDED: RangeBound

class Angles(_message.Message):
    __slots__ = ("a1_deg", "a2_deg", "a3_deg", "a4_deg", "a5_deg", "a6_deg")
    A1_DEG_FIELD_NUMBER: _ClassVar[int]
    A2_DEG_FIELD_NUMBER: _ClassVar[int]
    A3_DEG_FIELD_NUMBER: _ClassVar[int]
    A4_DEG_FIELD_NUMBER: _ClassVar[int]
    A5_DEG_FIELD_NUMBER: _ClassVar[int]
    A6_DEG_FIELD_NUMBER: _ClassVar[int]
    a1_deg: float
    a2_deg: float
    a3_deg: float
    a4_deg: float
    a5_deg: float
    a6_deg: float
    def __init__(self, a1_deg: _Optional[float] = ..., a2_deg: _Optional[float] = ..., a3_deg: _Optional[float] = ..., a4_deg: _Optional[float] = ..., a5_deg: _Optional[float] = ..., a6_deg: _Optional[float] = ...) -> None: ...

class Hkle(_message.Message):
    __slots__ = ("h", "k", "l", "energy_mev")
    H_FIELD_NUMBER: _ClassVar[int]
    K_FIELD_NUMBER: _ClassVar[int]
    L_FIELD_NUMBER: _ClassVar[int]
    ENERGY_MEV_FIELD_NUMBER: _ClassVar[int]
    h: float
    k: float
    l: float
    energy_mev: float
    def __init__(self, h: _Optional[float] = ..., k: _Optional[float] = ..., l: _Optional[float] = ..., energy_mev: _Optional[float] = ...) -> None: ...

class Position(_message.Message):
    __slots__ = ("angles", "hkle")
    ANGLES_FIELD_NUMBER: _ClassVar[int]
    HKLE_FIELD_NUMBER: _ClassVar[int]
    angles: Angles
    hkle: Hkle
    def __init__(self, angles: _Optional[_Union[Angles, _Mapping]] = ..., hkle: _Optional[_Union[Hkle, _Mapping]] = ...) -> None: ...

class DriveCommand(_message.Message):
    __slots__ = ("start", "target", "mode", "order", "speeds_deg_per_s", "ignore_acceleration")
    START_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    ORDER_FIELD_NUMBER: _ClassVar[int]
    SPEEDS_DEG_PER_S_FIELD_NUMBER: _ClassVar[int]
    IGNORE_ACCELERATION_FIELD_NUMBER: _ClassVar[int]
    start: Angles
    target: Angles
    mode: MotionMode
    order: _containers.RepeatedScalarFieldContainer[str]
    speeds_deg_per_s: Angles
    ignore_acceleration: bool
    def __init__(self, start: _Optional[_Union[Angles, _Mapping]] = ..., target: _Optional[_Union[Angles, _Mapping]] = ..., mode: _Optional[_Union[MotionMode, str]] = ..., order: _Optional[_Iterable[str]] = ..., speeds_deg_per_s: _Optional[_Union[Angles, _Mapping]] = ..., ignore_acceleration: _Optional[bool] = ...) -> None: ...

class Contact(_message.Message):
    __slots__ = ("time_s", "fraction", "pose", "bodies", "distance_m")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    FRACTION_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    BODIES_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    fraction: float
    pose: Angles
    bodies: _containers.RepeatedScalarFieldContainer[str]
    distance_m: float
    def __init__(self, time_s: _Optional[float] = ..., fraction: _Optional[float] = ..., pose: _Optional[_Union[Angles, _Mapping]] = ..., bodies: _Optional[_Iterable[str]] = ..., distance_m: _Optional[float] = ...) -> None: ...

class Verdict(_message.Message):
    __slots__ = ("safe", "outcome", "reason", "contact", "last_safe_pose", "last_safe_time_s", "last_safe_fraction", "min_clearance_m", "duration_s", "tolerance_m")
    SAFE_FIELD_NUMBER: _ClassVar[int]
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    CONTACT_FIELD_NUMBER: _ClassVar[int]
    LAST_SAFE_POSE_FIELD_NUMBER: _ClassVar[int]
    LAST_SAFE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    LAST_SAFE_FRACTION_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_M_FIELD_NUMBER: _ClassVar[int]
    safe: bool
    outcome: Outcome
    reason: str
    contact: Contact
    last_safe_pose: Angles
    last_safe_time_s: float
    last_safe_fraction: float
    min_clearance_m: float
    duration_s: float
    tolerance_m: float
    def __init__(self, safe: _Optional[bool] = ..., outcome: _Optional[_Union[Outcome, str]] = ..., reason: _Optional[str] = ..., contact: _Optional[_Union[Contact, _Mapping]] = ..., last_safe_pose: _Optional[_Union[Angles, _Mapping]] = ..., last_safe_time_s: _Optional[float] = ..., last_safe_fraction: _Optional[float] = ..., min_clearance_m: _Optional[float] = ..., duration_s: _Optional[float] = ..., tolerance_m: _Optional[float] = ...) -> None: ...

class Versions(_message.Message):
    __slots__ = ("obstacles_etag", "obstacles_version", "roadmap_version", "roadmap_obstacles_version")
    OBSTACLES_ETAG_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROADMAP_VERSION_FIELD_NUMBER: _ClassVar[int]
    ROADMAP_OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    obstacles_etag: str
    obstacles_version: int
    roadmap_version: int
    roadmap_obstacles_version: int
    def __init__(self, obstacles_etag: _Optional[str] = ..., obstacles_version: _Optional[int] = ..., roadmap_version: _Optional[int] = ..., roadmap_obstacles_version: _Optional[int] = ...) -> None: ...

class ValidateMoveRequest(_message.Message):
    __slots__ = ("command",)
    COMMAND_FIELD_NUMBER: _ClassVar[int]
    command: DriveCommand
    def __init__(self, command: _Optional[_Union[DriveCommand, _Mapping]] = ...) -> None: ...

class ValidateMoveResponse(_message.Message):
    __slots__ = ("verdict", "versions")
    VERDICT_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    verdict: Verdict
    versions: Versions
    def __init__(self, verdict: _Optional[_Union[Verdict, _Mapping]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class ValidateMovesRequest(_message.Message):
    __slots__ = ("commands",)
    COMMANDS_FIELD_NUMBER: _ClassVar[int]
    commands: _containers.RepeatedCompositeFieldContainer[DriveCommand]
    def __init__(self, commands: _Optional[_Iterable[_Union[DriveCommand, _Mapping]]] = ...) -> None: ...

class ValidateMovesResponse(_message.Message):
    __slots__ = ("verdicts", "versions")
    VERDICTS_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    verdicts: _containers.RepeatedCompositeFieldContainer[Verdict]
    versions: Versions
    def __init__(self, verdicts: _Optional[_Iterable[_Union[Verdict, _Mapping]]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class PlanPathRequest(_message.Message):
    __slots__ = ("start", "goal", "strategy", "mode", "order", "speeds_deg_per_s", "export_format")
    START_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    STRATEGY_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    ORDER_FIELD_NUMBER: _ClassVar[int]
    SPEEDS_DEG_PER_S_FIELD_NUMBER: _ClassVar[int]
    EXPORT_FORMAT_FIELD_NUMBER: _ClassVar[int]
    start: Position
    goal: Position
    strategy: Strategy
    mode: MotionMode
    order: _containers.RepeatedScalarFieldContainer[str]
    speeds_deg_per_s: Angles
    export_format: ExportFormat
    def __init__(self, start: _Optional[_Union[Position, _Mapping]] = ..., goal: _Optional[_Union[Position, _Mapping]] = ..., strategy: _Optional[_Union[Strategy, str]] = ..., mode: _Optional[_Union[MotionMode, str]] = ..., order: _Optional[_Iterable[str]] = ..., speeds_deg_per_s: _Optional[_Union[Angles, _Mapping]] = ..., export_format: _Optional[_Union[ExportFormat, str]] = ...) -> None: ...

class PlanPathResponse(_message.Message):
    __slots__ = ("outcome", "reason", "waypoints", "direct", "length_deg", "travel_time_s", "min_clearance_m", "min_clearance_deg", "export_text", "versions")
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    DIRECT_FIELD_NUMBER: _ClassVar[int]
    LENGTH_DEG_FIELD_NUMBER: _ClassVar[int]
    TRAVEL_TIME_S_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_DEG_FIELD_NUMBER: _ClassVar[int]
    EXPORT_TEXT_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    outcome: PlanOutcome
    reason: str
    waypoints: _containers.RepeatedCompositeFieldContainer[Angles]
    direct: bool
    length_deg: float
    travel_time_s: float
    min_clearance_m: float
    min_clearance_deg: float
    export_text: str
    versions: Versions
    def __init__(self, outcome: _Optional[_Union[PlanOutcome, str]] = ..., reason: _Optional[str] = ..., waypoints: _Optional[_Iterable[_Union[Angles, _Mapping]]] = ..., direct: _Optional[bool] = ..., length_deg: _Optional[float] = ..., travel_time_s: _Optional[float] = ..., min_clearance_m: _Optional[float] = ..., min_clearance_deg: _Optional[float] = ..., export_text: _Optional[str] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class EvaluateTargetsRequest(_message.Message):
    __slots__ = ("current", "targets", "mode", "plan_paths")
    CURRENT_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    PLAN_PATHS_FIELD_NUMBER: _ClassVar[int]
    current: Angles
    targets: _containers.RepeatedCompositeFieldContainer[Position]
    mode: MotionMode
    plan_paths: bool
    def __init__(self, current: _Optional[_Union[Angles, _Mapping]] = ..., targets: _Optional[_Iterable[_Union[Position, _Mapping]]] = ..., mode: _Optional[_Union[MotionMode, str]] = ..., plan_paths: _Optional[bool] = ...) -> None: ...

class TargetEvaluation(_message.Message):
    __slots__ = ("reachable", "safe_directly", "direct_travel_time_s", "path_travel_time_s", "path_length_deg", "reason", "target_angles", "min_clearance_m")
    REACHABLE_FIELD_NUMBER: _ClassVar[int]
    SAFE_DIRECTLY_FIELD_NUMBER: _ClassVar[int]
    DIRECT_TRAVEL_TIME_S_FIELD_NUMBER: _ClassVar[int]
    PATH_TRAVEL_TIME_S_FIELD_NUMBER: _ClassVar[int]
    PATH_LENGTH_DEG_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    TARGET_ANGLES_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    reachable: bool
    safe_directly: bool
    direct_travel_time_s: float
    path_travel_time_s: float
    path_length_deg: float
    reason: str
    target_angles: Angles
    min_clearance_m: float
    def __init__(self, reachable: _Optional[bool] = ..., safe_directly: _Optional[bool] = ..., direct_travel_time_s: _Optional[float] = ..., path_travel_time_s: _Optional[float] = ..., path_length_deg: _Optional[float] = ..., reason: _Optional[str] = ..., target_angles: _Optional[_Union[Angles, _Mapping]] = ..., min_clearance_m: _Optional[float] = ...) -> None: ...

class EvaluateTargetsResponse(_message.Message):
    __slots__ = ("evaluations", "versions")
    EVALUATIONS_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    evaluations: _containers.RepeatedCompositeFieldContainer[TargetEvaluation]
    versions: Versions
    def __init__(self, evaluations: _Optional[_Iterable[_Union[TargetEvaluation, _Mapping]]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class ComputeAnglesRequest(_message.Message):
    __slots__ = ("hkle", "angles", "kf_per_angstrom", "ki_per_angstrom")
    HKLE_FIELD_NUMBER: _ClassVar[int]
    ANGLES_FIELD_NUMBER: _ClassVar[int]
    KF_PER_ANGSTROM_FIELD_NUMBER: _ClassVar[int]
    KI_PER_ANGSTROM_FIELD_NUMBER: _ClassVar[int]
    hkle: Hkle
    angles: Angles
    kf_per_angstrom: float
    ki_per_angstrom: float
    def __init__(self, hkle: _Optional[_Union[Hkle, _Mapping]] = ..., angles: _Optional[_Union[Angles, _Mapping]] = ..., kf_per_angstrom: _Optional[float] = ..., ki_per_angstrom: _Optional[float] = ...) -> None: ...

class ComputeAnglesResponse(_message.Message):
    __slots__ = ("angles", "hkle", "ki_per_angstrom", "kf_per_angstrom")
    ANGLES_FIELD_NUMBER: _ClassVar[int]
    HKLE_FIELD_NUMBER: _ClassVar[int]
    KI_PER_ANGSTROM_FIELD_NUMBER: _ClassVar[int]
    KF_PER_ANGSTROM_FIELD_NUMBER: _ClassVar[int]
    angles: Angles
    hkle: Hkle
    ki_per_angstrom: float
    kf_per_angstrom: float
    def __init__(self, angles: _Optional[_Union[Angles, _Mapping]] = ..., hkle: _Optional[_Union[Hkle, _Mapping]] = ..., ki_per_angstrom: _Optional[float] = ..., kf_per_angstrom: _Optional[float] = ...) -> None: ...

class Vec3(_message.Message):
    __slots__ = ("x_m", "y_m", "z_m")
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    Z_M_FIELD_NUMBER: _ClassVar[int]
    x_m: float
    y_m: float
    z_m: float
    def __init__(self, x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., z_m: _Optional[float] = ...) -> None: ...

class Box(_message.Message):
    __slots__ = ("center", "size", "yaw_deg")
    CENTER_FIELD_NUMBER: _ClassVar[int]
    SIZE_FIELD_NUMBER: _ClassVar[int]
    YAW_DEG_FIELD_NUMBER: _ClassVar[int]
    center: Vec3
    size: Vec3
    yaw_deg: float
    def __init__(self, center: _Optional[_Union[Vec3, _Mapping]] = ..., size: _Optional[_Union[Vec3, _Mapping]] = ..., yaw_deg: _Optional[float] = ...) -> None: ...

class Cylinder(_message.Message):
    __slots__ = ("base", "radius_m", "height_m")
    BASE_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    base: Vec3
    radius_m: float
    height_m: float
    def __init__(self, base: _Optional[_Union[Vec3, _Mapping]] = ..., radius_m: _Optional[float] = ..., height_m: _Optional[float] = ...) -> None: ...

class Sphere(_message.Message):
    __slots__ = ("center", "radius_m")
    CENTER_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    center: Vec3
    radius_m: float
    def __init__(self, center: _Optional[_Union[Vec3, _Mapping]] = ..., radius_m: _Optional[float] = ...) -> None: ...

class Capsule(_message.Message):
    __slots__ = ("a", "b", "radius_m")
    A_FIELD_NUMBER: _ClassVar[int]
    B_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    a: Vec3
    b: Vec3
    radius_m: float
    def __init__(self, a: _Optional[_Union[Vec3, _Mapping]] = ..., b: _Optional[_Union[Vec3, _Mapping]] = ..., radius_m: _Optional[float] = ...) -> None: ...

class Mesh(_message.Message):
    __slots__ = ("vertices_m", "triangles", "offset", "yaw_deg")
    VERTICES_M_FIELD_NUMBER: _ClassVar[int]
    TRIANGLES_FIELD_NUMBER: _ClassVar[int]
    OFFSET_FIELD_NUMBER: _ClassVar[int]
    YAW_DEG_FIELD_NUMBER: _ClassVar[int]
    vertices_m: _containers.RepeatedScalarFieldContainer[float]
    triangles: _containers.RepeatedScalarFieldContainer[int]
    offset: Vec3
    yaw_deg: float
    def __init__(self, vertices_m: _Optional[_Iterable[float]] = ..., triangles: _Optional[_Iterable[int]] = ..., offset: _Optional[_Union[Vec3, _Mapping]] = ..., yaw_deg: _Optional[float] = ...) -> None: ...

class Hull(_message.Message):
    __slots__ = ("points_m",)
    POINTS_M_FIELD_NUMBER: _ClassVar[int]
    points_m: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, points_m: _Optional[_Iterable[float]] = ...) -> None: ...

class Obstacle(_message.Message):
    __slots__ = ("name", "padding_m", "box", "cylinder", "sphere", "capsule", "mesh", "hull")
    NAME_FIELD_NUMBER: _ClassVar[int]
    PADDING_M_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    CYLINDER_FIELD_NUMBER: _ClassVar[int]
    SPHERE_FIELD_NUMBER: _ClassVar[int]
    CAPSULE_FIELD_NUMBER: _ClassVar[int]
    MESH_FIELD_NUMBER: _ClassVar[int]
    HULL_FIELD_NUMBER: _ClassVar[int]
    name: str
    padding_m: float
    box: Box
    cylinder: Cylinder
    sphere: Sphere
    capsule: Capsule
    mesh: Mesh
    hull: Hull
    def __init__(self, name: _Optional[str] = ..., padding_m: _Optional[float] = ..., box: _Optional[_Union[Box, _Mapping]] = ..., cylinder: _Optional[_Union[Cylinder, _Mapping]] = ..., sphere: _Optional[_Union[Sphere, _Mapping]] = ..., capsule: _Optional[_Union[Capsule, _Mapping]] = ..., mesh: _Optional[_Union[Mesh, _Mapping]] = ..., hull: _Optional[_Union[Hull, _Mapping]] = ...) -> None: ...

class GetObstaclesRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetObstaclesResponse(_message.Message):
    __slots__ = ("obstacles", "versions")
    OBSTACLES_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    obstacles: _containers.RepeatedCompositeFieldContainer[Obstacle]
    versions: Versions
    def __init__(self, obstacles: _Optional[_Iterable[_Union[Obstacle, _Mapping]]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class ReplaceObstacle(_message.Message):
    __slots__ = ("name", "obstacle")
    NAME_FIELD_NUMBER: _ClassVar[int]
    OBSTACLE_FIELD_NUMBER: _ClassVar[int]
    name: str
    obstacle: Obstacle
    def __init__(self, name: _Optional[str] = ..., obstacle: _Optional[_Union[Obstacle, _Mapping]] = ...) -> None: ...

class MoveObstacle(_message.Message):
    __slots__ = ("name", "delta")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DELTA_FIELD_NUMBER: _ClassVar[int]
    name: str
    delta: Vec3
    def __init__(self, name: _Optional[str] = ..., delta: _Optional[_Union[Vec3, _Mapping]] = ...) -> None: ...

class ObstacleOp(_message.Message):
    __slots__ = ("add", "remove", "replace", "move")
    ADD_FIELD_NUMBER: _ClassVar[int]
    REMOVE_FIELD_NUMBER: _ClassVar[int]
    REPLACE_FIELD_NUMBER: _ClassVar[int]
    MOVE_FIELD_NUMBER: _ClassVar[int]
    add: Obstacle
    remove: str
    replace: ReplaceObstacle
    move: MoveObstacle
    def __init__(self, add: _Optional[_Union[Obstacle, _Mapping]] = ..., remove: _Optional[str] = ..., replace: _Optional[_Union[ReplaceObstacle, _Mapping]] = ..., move: _Optional[_Union[MoveObstacle, _Mapping]] = ...) -> None: ...

class UpdateObstaclesRequest(_message.Message):
    __slots__ = ("ops", "expected_etag", "validate_only", "request_id", "probe_poses")
    OPS_FIELD_NUMBER: _ClassVar[int]
    EXPECTED_ETAG_FIELD_NUMBER: _ClassVar[int]
    VALIDATE_ONLY_FIELD_NUMBER: _ClassVar[int]
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    PROBE_POSES_FIELD_NUMBER: _ClassVar[int]
    ops: _containers.RepeatedCompositeFieldContainer[ObstacleOp]
    expected_etag: str
    validate_only: bool
    request_id: str
    probe_poses: _containers.RepeatedCompositeFieldContainer[Angles]
    def __init__(self, ops: _Optional[_Iterable[_Union[ObstacleOp, _Mapping]]] = ..., expected_etag: _Optional[str] = ..., validate_only: _Optional[bool] = ..., request_id: _Optional[str] = ..., probe_poses: _Optional[_Iterable[_Union[Angles, _Mapping]]] = ...) -> None: ...

class UpdateObstaclesResponse(_message.Message):
    __slots__ = ("applied", "etag_before", "etag_after", "obstacles_version", "newly_blocked", "replayed")
    APPLIED_FIELD_NUMBER: _ClassVar[int]
    ETAG_BEFORE_FIELD_NUMBER: _ClassVar[int]
    ETAG_AFTER_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    NEWLY_BLOCKED_FIELD_NUMBER: _ClassVar[int]
    REPLAYED_FIELD_NUMBER: _ClassVar[int]
    applied: bool
    etag_before: str
    etag_after: str
    obstacles_version: int
    newly_blocked: _containers.RepeatedScalarFieldContainer[int]
    replayed: bool
    def __init__(self, applied: _Optional[bool] = ..., etag_before: _Optional[str] = ..., etag_after: _Optional[str] = ..., obstacles_version: _Optional[int] = ..., newly_blocked: _Optional[_Iterable[int]] = ..., replayed: _Optional[bool] = ...) -> None: ...

class GetStatusRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetStatusResponse(_message.Message):
    __slots__ = ("instrument", "versions", "roadmap_age_s", "rebuild_state", "rebuild_error", "last_build_time_s", "obstacle_count", "build_version", "serving")
    INSTRUMENT_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    ROADMAP_AGE_S_FIELD_NUMBER: _ClassVar[int]
    REBUILD_STATE_FIELD_NUMBER: _ClassVar[int]
    REBUILD_ERROR_FIELD_NUMBER: _ClassVar[int]
    LAST_BUILD_TIME_S_FIELD_NUMBER: _ClassVar[int]
    OBSTACLE_COUNT_FIELD_NUMBER: _ClassVar[int]
    BUILD_VERSION_FIELD_NUMBER: _ClassVar[int]
    SERVING_FIELD_NUMBER: _ClassVar[int]
    instrument: str
    versions: Versions
    roadmap_age_s: float
    rebuild_state: RebuildState
    rebuild_error: str
    last_build_time_s: float
    obstacle_count: int
    build_version: str
    serving: bool
    def __init__(self, instrument: _Optional[str] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ..., roadmap_age_s: _Optional[float] = ..., rebuild_state: _Optional[_Union[RebuildState, str]] = ..., rebuild_error: _Optional[str] = ..., last_build_time_s: _Optional[float] = ..., obstacle_count: _Optional[int] = ..., build_version: _Optional[str] = ..., serving: _Optional[bool] = ...) -> None: ...

class WatchEventsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class WatchEventsResponse(_message.Message):
    __slots__ = ("status", "obstacles_changed", "rebuild_started", "rebuild_finished", "rebuild_failed")
    STATUS_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_CHANGED_FIELD_NUMBER: _ClassVar[int]
    REBUILD_STARTED_FIELD_NUMBER: _ClassVar[int]
    REBUILD_FINISHED_FIELD_NUMBER: _ClassVar[int]
    REBUILD_FAILED_FIELD_NUMBER: _ClassVar[int]
    status: GetStatusResponse
    obstacles_changed: ObstaclesChanged
    rebuild_started: RebuildStarted
    rebuild_finished: RebuildFinished
    rebuild_failed: RebuildFailed
    def __init__(self, status: _Optional[_Union[GetStatusResponse, _Mapping]] = ..., obstacles_changed: _Optional[_Union[ObstaclesChanged, _Mapping]] = ..., rebuild_started: _Optional[_Union[RebuildStarted, _Mapping]] = ..., rebuild_finished: _Optional[_Union[RebuildFinished, _Mapping]] = ..., rebuild_failed: _Optional[_Union[RebuildFailed, _Mapping]] = ...) -> None: ...

class ObstaclesChanged(_message.Message):
    __slots__ = ("obstacles_version", "obstacles_etag", "actor")
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_ETAG_FIELD_NUMBER: _ClassVar[int]
    ACTOR_FIELD_NUMBER: _ClassVar[int]
    obstacles_version: int
    obstacles_etag: str
    actor: str
    def __init__(self, obstacles_version: _Optional[int] = ..., obstacles_etag: _Optional[str] = ..., actor: _Optional[str] = ...) -> None: ...

class RebuildStarted(_message.Message):
    __slots__ = ("obstacles_version",)
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    obstacles_version: int
    def __init__(self, obstacles_version: _Optional[int] = ...) -> None: ...

class RebuildFinished(_message.Message):
    __slots__ = ("roadmap_version", "obstacles_version", "build_time_s")
    ROADMAP_VERSION_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    BUILD_TIME_S_FIELD_NUMBER: _ClassVar[int]
    roadmap_version: int
    obstacles_version: int
    build_time_s: float
    def __init__(self, roadmap_version: _Optional[int] = ..., obstacles_version: _Optional[int] = ..., build_time_s: _Optional[float] = ...) -> None: ...

class RebuildFailed(_message.Message):
    __slots__ = ("obstacles_version", "message")
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    obstacles_version: int
    message: str
    def __init__(self, obstacles_version: _Optional[int] = ..., message: _Optional[str] = ...) -> None: ...

class RenderConfigSpaceRequest(_message.Message):
    __slots__ = ("path_from", "path_to", "width_px", "height_px")
    PATH_FROM_FIELD_NUMBER: _ClassVar[int]
    PATH_TO_FIELD_NUMBER: _ClassVar[int]
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    path_from: Angles
    path_to: Angles
    width_px: int
    height_px: int
    def __init__(self, path_from: _Optional[_Union[Angles, _Mapping]] = ..., path_to: _Optional[_Union[Angles, _Mapping]] = ..., width_px: _Optional[int] = ..., height_px: _Optional[int] = ...) -> None: ...

class RenderConfigSpaceResponse(_message.Message):
    __slots__ = ("png", "versions")
    PNG_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    png: bytes
    versions: Versions
    def __init__(self, png: _Optional[bytes] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class MonitorMotionRequest(_message.Message):
    __slots__ = ("start", "sample")
    START_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_FIELD_NUMBER: _ClassVar[int]
    start: MonitorStart
    sample: MotionSample
    def __init__(self, start: _Optional[_Union[MonitorStart, _Mapping]] = ..., sample: _Optional[_Union[MotionSample, _Mapping]] = ...) -> None: ...

class MonitorStart(_message.Message):
    __slots__ = ("command", "versions", "start_t_s")
    COMMAND_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    START_T_S_FIELD_NUMBER: _ClassVar[int]
    command: DriveCommand
    versions: Versions
    start_t_s: float
    def __init__(self, command: _Optional[_Union[DriveCommand, _Mapping]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ..., start_t_s: _Optional[float] = ...) -> None: ...

class MotionSample(_message.Message):
    __slots__ = ("t_s", "angles", "velocities_deg_per_s", "moving_axes")
    T_S_FIELD_NUMBER: _ClassVar[int]
    ANGLES_FIELD_NUMBER: _ClassVar[int]
    VELOCITIES_DEG_PER_S_FIELD_NUMBER: _ClassVar[int]
    MOVING_AXES_FIELD_NUMBER: _ClassVar[int]
    t_s: float
    angles: Angles
    velocities_deg_per_s: Angles
    moving_axes: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, t_s: _Optional[float] = ..., angles: _Optional[_Union[Angles, _Mapping]] = ..., velocities_deg_per_s: _Optional[_Union[Angles, _Mapping]] = ..., moving_axes: _Optional[_Iterable[str]] = ...) -> None: ...

class MonitorMotionResponse(_message.Message):
    __slots__ = ("t_s", "advice", "cause", "stop_axes", "reason", "warnings", "clearance_m", "closest", "time_to_contact_s", "contact_bodies", "stopping_margin_s", "braking_time_s", "deviation_deg", "velocities_deg_per_s", "moving_axes", "versions", "server_time_s")
    T_S_FIELD_NUMBER: _ClassVar[int]
    ADVICE_FIELD_NUMBER: _ClassVar[int]
    CAUSE_FIELD_NUMBER: _ClassVar[int]
    STOP_AXES_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    WARNINGS_FIELD_NUMBER: _ClassVar[int]
    CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    CLOSEST_FIELD_NUMBER: _ClassVar[int]
    TIME_TO_CONTACT_S_FIELD_NUMBER: _ClassVar[int]
    CONTACT_BODIES_FIELD_NUMBER: _ClassVar[int]
    STOPPING_MARGIN_S_FIELD_NUMBER: _ClassVar[int]
    BRAKING_TIME_S_FIELD_NUMBER: _ClassVar[int]
    DEVIATION_DEG_FIELD_NUMBER: _ClassVar[int]
    VELOCITIES_DEG_PER_S_FIELD_NUMBER: _ClassVar[int]
    MOVING_AXES_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    SERVER_TIME_S_FIELD_NUMBER: _ClassVar[int]
    t_s: float
    advice: Advice
    cause: StopCause
    stop_axes: _containers.RepeatedScalarFieldContainer[str]
    reason: str
    warnings: _containers.RepeatedScalarFieldContainer[str]
    clearance_m: float
    closest: _containers.RepeatedScalarFieldContainer[str]
    time_to_contact_s: float
    contact_bodies: _containers.RepeatedScalarFieldContainer[str]
    stopping_margin_s: float
    braking_time_s: float
    deviation_deg: Angles
    velocities_deg_per_s: Angles
    moving_axes: _containers.RepeatedScalarFieldContainer[str]
    versions: Versions
    server_time_s: float
    def __init__(self, t_s: _Optional[float] = ..., advice: _Optional[_Union[Advice, str]] = ..., cause: _Optional[_Union[StopCause, str]] = ..., stop_axes: _Optional[_Iterable[str]] = ..., reason: _Optional[str] = ..., warnings: _Optional[_Iterable[str]] = ..., clearance_m: _Optional[float] = ..., closest: _Optional[_Iterable[str]] = ..., time_to_contact_s: _Optional[float] = ..., contact_bodies: _Optional[_Iterable[str]] = ..., stopping_margin_s: _Optional[float] = ..., braking_time_s: _Optional[float] = ..., deviation_deg: _Optional[_Union[Angles, _Mapping]] = ..., velocities_deg_per_s: _Optional[_Union[Angles, _Mapping]] = ..., moving_axes: _Optional[_Iterable[str]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ..., server_time_s: _Optional[float] = ...) -> None: ...

class GetSceneRequest(_message.Message):
    __slots__ = ("pose",)
    POSE_FIELD_NUMBER: _ClassVar[int]
    pose: Angles
    def __init__(self, pose: _Optional[_Union[Angles, _Mapping]] = ...) -> None: ...

class Placement(_message.Message):
    __slots__ = ("origin", "yaw_deg")
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    YAW_DEG_FIELD_NUMBER: _ClassVar[int]
    origin: Vec3
    yaw_deg: float
    def __init__(self, origin: _Optional[_Union[Vec3, _Mapping]] = ..., yaw_deg: _Optional[float] = ...) -> None: ...

class SceneBody(_message.Message):
    __slots__ = ("name", "frame", "obstacle", "padding_m", "box", "cylinder", "sphere", "capsule", "mesh", "hull", "frame_placement", "unchecked_with", "in_contact")
    NAME_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    OBSTACLE_FIELD_NUMBER: _ClassVar[int]
    PADDING_M_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    CYLINDER_FIELD_NUMBER: _ClassVar[int]
    SPHERE_FIELD_NUMBER: _ClassVar[int]
    CAPSULE_FIELD_NUMBER: _ClassVar[int]
    MESH_FIELD_NUMBER: _ClassVar[int]
    HULL_FIELD_NUMBER: _ClassVar[int]
    FRAME_PLACEMENT_FIELD_NUMBER: _ClassVar[int]
    UNCHECKED_WITH_FIELD_NUMBER: _ClassVar[int]
    IN_CONTACT_FIELD_NUMBER: _ClassVar[int]
    name: str
    frame: str
    obstacle: bool
    padding_m: float
    box: Box
    cylinder: Cylinder
    sphere: Sphere
    capsule: Capsule
    mesh: Mesh
    hull: Hull
    frame_placement: Placement
    unchecked_with: _containers.RepeatedScalarFieldContainer[str]
    in_contact: bool
    def __init__(self, name: _Optional[str] = ..., frame: _Optional[str] = ..., obstacle: _Optional[bool] = ..., padding_m: _Optional[float] = ..., box: _Optional[_Union[Box, _Mapping]] = ..., cylinder: _Optional[_Union[Cylinder, _Mapping]] = ..., sphere: _Optional[_Union[Sphere, _Mapping]] = ..., capsule: _Optional[_Union[Capsule, _Mapping]] = ..., mesh: _Optional[_Union[Mesh, _Mapping]] = ..., hull: _Optional[_Union[Hull, _Mapping]] = ..., frame_placement: _Optional[_Union[Placement, _Mapping]] = ..., unchecked_with: _Optional[_Iterable[str]] = ..., in_contact: _Optional[bool] = ...) -> None: ...

class AxisInfo(_message.Message):
    __slots__ = ("axis", "motor", "lower_deg", "upper_deg", "speed_deg_per_s", "accel_deg_per_s2", "sense", "wrap", "value_deg")
    AXIS_FIELD_NUMBER: _ClassVar[int]
    MOTOR_FIELD_NUMBER: _ClassVar[int]
    LOWER_DEG_FIELD_NUMBER: _ClassVar[int]
    UPPER_DEG_FIELD_NUMBER: _ClassVar[int]
    SPEED_DEG_PER_S_FIELD_NUMBER: _ClassVar[int]
    ACCEL_DEG_PER_S2_FIELD_NUMBER: _ClassVar[int]
    SENSE_FIELD_NUMBER: _ClassVar[int]
    WRAP_FIELD_NUMBER: _ClassVar[int]
    VALUE_DEG_FIELD_NUMBER: _ClassVar[int]
    axis: str
    motor: str
    lower_deg: float
    upper_deg: float
    speed_deg_per_s: float
    accel_deg_per_s2: float
    sense: int
    wrap: bool
    value_deg: float
    def __init__(self, axis: _Optional[str] = ..., motor: _Optional[str] = ..., lower_deg: _Optional[float] = ..., upper_deg: _Optional[float] = ..., speed_deg_per_s: _Optional[float] = ..., accel_deg_per_s2: _Optional[float] = ..., sense: _Optional[int] = ..., wrap: _Optional[bool] = ..., value_deg: _Optional[float] = ...) -> None: ...

class BodyPair(_message.Message):
    __slots__ = ("a", "b", "point")
    A_FIELD_NUMBER: _ClassVar[int]
    B_FIELD_NUMBER: _ClassVar[int]
    POINT_FIELD_NUMBER: _ClassVar[int]
    a: str
    b: str
    point: Vec3
    def __init__(self, a: _Optional[str] = ..., b: _Optional[str] = ..., point: _Optional[_Union[Vec3, _Mapping]] = ...) -> None: ...

class SceneFrame(_message.Message):
    __slots__ = ("name", "placement")
    NAME_FIELD_NUMBER: _ClassVar[int]
    PLACEMENT_FIELD_NUMBER: _ClassVar[int]
    name: str
    placement: Placement
    def __init__(self, name: _Optional[str] = ..., placement: _Optional[_Union[Placement, _Mapping]] = ...) -> None: ...

class GetSceneResponse(_message.Message):
    __slots__ = ("instrument", "pose", "bodies", "axes", "frames", "contacts", "clearance_m", "closest", "limit_violations", "allowed_contacts", "versions")
    INSTRUMENT_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    BODIES_FIELD_NUMBER: _ClassVar[int]
    AXES_FIELD_NUMBER: _ClassVar[int]
    FRAMES_FIELD_NUMBER: _ClassVar[int]
    CONTACTS_FIELD_NUMBER: _ClassVar[int]
    CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    CLOSEST_FIELD_NUMBER: _ClassVar[int]
    LIMIT_VIOLATIONS_FIELD_NUMBER: _ClassVar[int]
    ALLOWED_CONTACTS_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    instrument: str
    pose: Angles
    bodies: _containers.RepeatedCompositeFieldContainer[SceneBody]
    axes: _containers.RepeatedCompositeFieldContainer[AxisInfo]
    frames: _containers.RepeatedCompositeFieldContainer[SceneFrame]
    contacts: _containers.RepeatedCompositeFieldContainer[BodyPair]
    clearance_m: float
    closest: BodyPair
    limit_violations: _containers.RepeatedScalarFieldContainer[str]
    allowed_contacts: _containers.RepeatedCompositeFieldContainer[BodyPair]
    versions: Versions
    def __init__(self, instrument: _Optional[str] = ..., pose: _Optional[_Union[Angles, _Mapping]] = ..., bodies: _Optional[_Iterable[_Union[SceneBody, _Mapping]]] = ..., axes: _Optional[_Iterable[_Union[AxisInfo, _Mapping]]] = ..., frames: _Optional[_Iterable[_Union[SceneFrame, _Mapping]]] = ..., contacts: _Optional[_Iterable[_Union[BodyPair, _Mapping]]] = ..., clearance_m: _Optional[float] = ..., closest: _Optional[_Union[BodyPair, _Mapping]] = ..., limit_violations: _Optional[_Iterable[str]] = ..., allowed_contacts: _Optional[_Iterable[_Union[BodyPair, _Mapping]]] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class GetMapRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetMapResponse(_message.Message):
    __slots__ = ("x_axis", "y_axis", "x0_deg", "dx_deg", "nx", "y0_deg", "dy_deg", "ny", "cell_runs", "road_segments_deg", "base_pose", "a3_follows_a4", "min_clearance_deg", "versions")
    X_AXIS_FIELD_NUMBER: _ClassVar[int]
    Y_AXIS_FIELD_NUMBER: _ClassVar[int]
    X0_DEG_FIELD_NUMBER: _ClassVar[int]
    DX_DEG_FIELD_NUMBER: _ClassVar[int]
    NX_FIELD_NUMBER: _ClassVar[int]
    Y0_DEG_FIELD_NUMBER: _ClassVar[int]
    DY_DEG_FIELD_NUMBER: _ClassVar[int]
    NY_FIELD_NUMBER: _ClassVar[int]
    CELL_RUNS_FIELD_NUMBER: _ClassVar[int]
    ROAD_SEGMENTS_DEG_FIELD_NUMBER: _ClassVar[int]
    BASE_POSE_FIELD_NUMBER: _ClassVar[int]
    A3_FOLLOWS_A4_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_DEG_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    x_axis: str
    y_axis: str
    x0_deg: float
    dx_deg: float
    nx: int
    y0_deg: float
    dy_deg: float
    ny: int
    cell_runs: _containers.RepeatedScalarFieldContainer[int]
    road_segments_deg: _containers.RepeatedScalarFieldContainer[float]
    base_pose: Angles
    a3_follows_a4: bool
    min_clearance_deg: float
    versions: Versions
    def __init__(self, x_axis: _Optional[str] = ..., y_axis: _Optional[str] = ..., x0_deg: _Optional[float] = ..., dx_deg: _Optional[float] = ..., nx: _Optional[int] = ..., y0_deg: _Optional[float] = ..., dy_deg: _Optional[float] = ..., ny: _Optional[int] = ..., cell_runs: _Optional[_Iterable[int]] = ..., road_segments_deg: _Optional[_Iterable[float]] = ..., base_pose: _Optional[_Union[Angles, _Mapping]] = ..., a3_follows_a4: _Optional[bool] = ..., min_clearance_deg: _Optional[float] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...

class GetAuditLogRequest(_message.Message):
    __slots__ = ("limit",)
    LIMIT_FIELD_NUMBER: _ClassVar[int]
    limit: int
    def __init__(self, limit: _Optional[int] = ...) -> None: ...

class AuditEntry(_message.Message):
    __slots__ = ("time", "time_unix_s", "actor", "request_id", "ops", "etag_before", "etag_after", "obstacles_version")
    TIME_FIELD_NUMBER: _ClassVar[int]
    TIME_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    ACTOR_FIELD_NUMBER: _ClassVar[int]
    REQUEST_ID_FIELD_NUMBER: _ClassVar[int]
    OPS_FIELD_NUMBER: _ClassVar[int]
    ETAG_BEFORE_FIELD_NUMBER: _ClassVar[int]
    ETAG_AFTER_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_VERSION_FIELD_NUMBER: _ClassVar[int]
    time: str
    time_unix_s: float
    actor: str
    request_id: str
    ops: _containers.RepeatedScalarFieldContainer[str]
    etag_before: str
    etag_after: str
    obstacles_version: int
    def __init__(self, time: _Optional[str] = ..., time_unix_s: _Optional[float] = ..., actor: _Optional[str] = ..., request_id: _Optional[str] = ..., ops: _Optional[_Iterable[str]] = ..., etag_before: _Optional[str] = ..., etag_after: _Optional[str] = ..., obstacles_version: _Optional[int] = ...) -> None: ...

class GetAuditLogResponse(_message.Message):
    __slots__ = ("entries", "total")
    ENTRIES_FIELD_NUMBER: _ClassVar[int]
    TOTAL_FIELD_NUMBER: _ClassVar[int]
    entries: _containers.RepeatedCompositeFieldContainer[AuditEntry]
    total: int
    def __init__(self, entries: _Optional[_Iterable[_Union[AuditEntry, _Mapping]]] = ..., total: _Optional[int] = ...) -> None: ...

class GetAxisRangesRequest(_message.Message):
    __slots__ = ("pose",)
    POSE_FIELD_NUMBER: _ClassVar[int]
    pose: Angles
    def __init__(self, pose: _Optional[_Union[Angles, _Mapping]] = ...) -> None: ...

class RangeEnd(_message.Message):
    __slots__ = ("deg", "bound", "bodies", "reason")
    DEG_FIELD_NUMBER: _ClassVar[int]
    BOUND_FIELD_NUMBER: _ClassVar[int]
    BODIES_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    deg: float
    bound: RangeBound
    bodies: _containers.RepeatedScalarFieldContainer[str]
    reason: str
    def __init__(self, deg: _Optional[float] = ..., bound: _Optional[_Union[RangeBound, str]] = ..., bodies: _Optional[_Iterable[str]] = ..., reason: _Optional[str] = ...) -> None: ...

class AxisRange(_message.Message):
    __slots__ = ("axis", "motor", "value_deg", "lower", "upper")
    AXIS_FIELD_NUMBER: _ClassVar[int]
    MOTOR_FIELD_NUMBER: _ClassVar[int]
    VALUE_DEG_FIELD_NUMBER: _ClassVar[int]
    LOWER_FIELD_NUMBER: _ClassVar[int]
    UPPER_FIELD_NUMBER: _ClassVar[int]
    axis: str
    motor: str
    value_deg: float
    lower: RangeEnd
    upper: RangeEnd
    def __init__(self, axis: _Optional[str] = ..., motor: _Optional[str] = ..., value_deg: _Optional[float] = ..., lower: _Optional[_Union[RangeEnd, _Mapping]] = ..., upper: _Optional[_Union[RangeEnd, _Mapping]] = ...) -> None: ...

class GetAxisRangesResponse(_message.Message):
    __slots__ = ("pose", "ranges", "resolution_deg", "tolerance_m", "collides", "reason", "versions")
    POSE_FIELD_NUMBER: _ClassVar[int]
    RANGES_FIELD_NUMBER: _ClassVar[int]
    RESOLUTION_DEG_FIELD_NUMBER: _ClassVar[int]
    TOLERANCE_M_FIELD_NUMBER: _ClassVar[int]
    COLLIDES_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    VERSIONS_FIELD_NUMBER: _ClassVar[int]
    pose: Angles
    ranges: _containers.RepeatedCompositeFieldContainer[AxisRange]
    resolution_deg: float
    tolerance_m: float
    collides: bool
    reason: str
    versions: Versions
    def __init__(self, pose: _Optional[_Union[Angles, _Mapping]] = ..., ranges: _Optional[_Iterable[_Union[AxisRange, _Mapping]]] = ..., resolution_deg: _Optional[float] = ..., tolerance_m: _Optional[float] = ..., collides: _Optional[bool] = ..., reason: _Optional[str] = ..., versions: _Optional[_Union[Versions, _Mapping]] = ...) -> None: ...
