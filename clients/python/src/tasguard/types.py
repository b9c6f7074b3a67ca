"""Small frozen result types. Angles are plain dicts of motor degrees: {"a1": 45.0, ...}."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Dict, Iterator, Optional, Tuple

AnglesDict = Dict[str, float]


@dataclass(frozen=True)
class Versions:
    obstacles_etag: str = ""
    obstacles_version: int = 0
    roadmap_version: int = 0
    roadmap_obstacles_version: int = 0


@dataclass(frozen=True)
class Contact:
    time_s: float
    fraction: float
    pose: AnglesDict
    bodies: Tuple[str, ...]
    distance_m: float


@dataclass(frozen=True)
class Verdict:
    safe: bool
    # a vocab.OUTCOMES word: "safe" | "contact" | "start_in_collision" | "undecided" | "unspecified"
    outcome: str
    reason: str
    contact: Optional[Contact]
    min_clearance_m: float
    duration_s: float
    last_safe_pose: Optional[AnglesDict] = None
    last_safe_time_s: float = 0.0
    last_safe_fraction: float = 0.0
    tolerance_m: float = 0.0
    versions: Versions = field(default_factory=Versions)

    def __bool__(self) -> bool:
        return self.safe


@dataclass(frozen=True)
class Plan:
    # a vocab.PLAN_OUTCOMES word: "found" | "start_blocked" | "goal_blocked" | "no_path" | "undecided" | "unspecified"
    outcome: str
    reason: str
    waypoints: Tuple[AnglesDict, ...]
    direct: bool
    length_deg: float
    travel_time_s: float
    min_clearance_m: float
    min_clearance_deg: float
    export_text: str = ""
    versions: Versions = field(default_factory=Versions)

    @property
    def found(self) -> bool:
        return self.outcome == "found"


@dataclass(frozen=True)
class TargetEvaluation:
    reachable: bool
    safe_directly: bool
    direct_travel_time_s: float
    path_travel_time_s: float
    path_length_deg: float
    reason: str
    target_angles: Optional[AnglesDict]
    #: smallest padded body distance the sweep check measured along the way costed, metres
    #: (0 where the target is not reachable)
    min_clearance_m: float = 0.0


@dataclass(frozen=True)
class Evaluations:
    evaluations: Tuple[TargetEvaluation, ...]
    versions: Versions = field(default_factory=Versions)

    def __iter__(self) -> Iterator[TargetEvaluation]:
        return iter(self.evaluations)

    def __len__(self) -> int:
        return len(self.evaluations)

    def __getitem__(self, i):
        return self.evaluations[i]


@dataclass(frozen=True)
class ComputedAngles:
    angles: AnglesDict
    hkle: Dict[str, float]
    ki_per_angstrom: float
    kf_per_angstrom: float


@dataclass(frozen=True)
class Obstacle:
    name: str
    shape: str  # "box" | "cylinder" | "sphere" | "capsule"
    params: Dict[str, Any]  # vectors as [x, y, z] lists, keys as in the instrument TOML (center_m, ...)
    padding_m: float = 0.0

    def to_dict(self) -> Dict[str, Any]:
        d: Dict[str, Any] = {"name": self.name, self.shape: dict(self.params)}
        if self.padding_m:
            d["padding_m"] = self.padding_m
        return d


@dataclass(frozen=True)
class Obstacles:
    obstacles: Tuple[Obstacle, ...]
    versions: Versions = field(default_factory=Versions)

    @property
    def etag(self) -> str:
        return self.versions.obstacles_etag

    def names(self) -> Tuple[str, ...]:
        return tuple(o.name for o in self.obstacles)

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.obstacles)

    def __len__(self) -> int:
        return len(self.obstacles)


@dataclass(frozen=True)
class UpdateResult:
    applied: bool
    etag_before: str
    etag_after: str
    obstacles_version: int
    newly_blocked: Tuple[int, ...] = ()
    replayed: bool = False


@dataclass(frozen=True)
class Status:
    instrument: str
    serving: bool
    versions: Versions
    roadmap_age_s: float
    rebuild_state: str  # "idle" | "building" | "failed" | "unspecified"
    rebuild_error: str
    last_build_time_s: float
    obstacle_count: int
    build_version: str


# --- events from watch_events() -----------------------------------------------------------
@dataclass(frozen=True)
class StatusEvent:
    status: Status
    kind: str = "status"


@dataclass(frozen=True)
class ObstaclesChangedEvent:
    obstacles_version: int
    obstacles_etag: str
    actor: str
    kind: str = "obstacles_changed"


@dataclass(frozen=True)
class RebuildStartedEvent:
    obstacles_version: int
    kind: str = "rebuild_started"


@dataclass(frozen=True)
class RebuildFinishedEvent:
    roadmap_version: int
    obstacles_version: int
    build_time_s: float
    kind: str = "rebuild_finished"


@dataclass(frozen=True)
class RebuildFailedEvent:
    obstacles_version: int
    message: str
    kind: str = "rebuild_failed"


def to_jsonable(obj: Any) -> Any:
    """Dataclass (or list of them) → plain JSON-ready data."""
    if hasattr(obj, "__dataclass_fields__"):
        return asdict(obj)
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(o) for o in obj]
    return obj
