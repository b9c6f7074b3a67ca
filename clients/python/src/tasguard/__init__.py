"""Python client of the tasguard collision-guard daemon (gRPC API tasguard.v1)."""
from .aio import AsyncGuardClient
from .client import AXES, EventStream, GuardClient
from .monitor import AsyncMonitor, Monitor, MonitorAnswer
from .ranges import AxisRange, AxisRanges, RangeEnd
from .errors import (FailedPrecondition, GuardError, InvalidArgument, OutOfRange, PermissionDenied,
                     Unauthenticated, Unavailable, Unreachable)
from .types import (ComputedAngles, Contact, Evaluations, Obstacle, Obstacles, ObstaclesChangedEvent, Plan,
                    RebuildFailedEvent, RebuildFinishedEvent, RebuildStartedEvent, Status, StatusEvent,
                    TargetEvaluation, UpdateResult, Verdict, Versions)

__version__ = "0.1.0"

__all__ = [
    "AXES", "GuardClient", "AsyncGuardClient", "EventStream", "Monitor", "AsyncMonitor", "MonitorAnswer",
    "GuardError", "InvalidArgument", "OutOfRange", "Unauthenticated", "PermissionDenied", "FailedPrecondition",
    "Unavailable", "Unreachable",
    "ComputedAngles", "Contact", "Evaluations", "Obstacle", "Obstacles", "Plan", "Status", "TargetEvaluation",
    "UpdateResult", "Verdict", "Versions", "StatusEvent", "ObstaclesChangedEvent", "RebuildStartedEvent",
    "RebuildFinishedEvent", "RebuildFailedEvent", "AxisRange", "AxisRanges", "RangeEnd",
]
