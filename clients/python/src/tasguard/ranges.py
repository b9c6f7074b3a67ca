"""GetAxisRanges: each axis' free interval at a pose (dynamic soft limits), as small dataclasses.

For a pose (default: the instrument's current pose), each axis may travel alone, the other axes
held, from its value to anywhere in ``[lower.deg, upper.deg]`` without a contact or a limit, by
the daemon's exact sweep check (conservative: every end is a move ``validate_move`` calls safe).
A ``contact`` end lies at most ``resolution_deg`` before the first contact. Motor degrees.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional, Tuple

from . import types as t
from . import vocab
from .v1 import guard_pb2 as pb


@dataclass(frozen=True)
class RangeEnd:
    deg: float
    # a vocab.RANGE_BOUNDS word: "limit" | "contact" | "endless" | "collision" | "undecided"
    bound: str
    bodies: Tuple[str, ...] = ()
    reason: str = ""


@dataclass(frozen=True)
class AxisRange:
    axis: str
    motor: str
    value_deg: float
    lower: RangeEnd
    upper: RangeEnd

    @property
    def interval(self) -> Tuple[float, float]:
        """(lower, upper) in motor degrees."""
        return (self.lower.deg, self.upper.deg)

    def allows(self, deg: float) -> bool:
        """True when driving this axis alone from its value to ``deg`` stays in the free interval."""
        return self.lower.deg <= deg <= self.upper.deg


@dataclass(frozen=True)
class AxisRanges:
    pose: Dict[str, float]
    ranges: Tuple[AxisRange, ...]
    resolution_deg: float
    tolerance_m: float
    collides: bool
    reason: str
    versions: t.Versions = field(default_factory=t.Versions)

    def __getitem__(self, key: str) -> AxisRange:
        """The range of an axis by axis name (``"a4"``) or motor name (``"stt"``)."""
        for r in self.ranges:
            if key in (r.axis, r.motor):
                return r
        raise KeyError(key)

    def to_dict(self) -> dict:
        from dataclasses import asdict
        return asdict(self)


def ranges_request(pose: Optional[Mapping[str, float]] = None) -> pb.GetAxisRangesRequest:
    from .client import angles_pb  # the client module imports this one
    req = pb.GetAxisRangesRequest()
    if pose is not None:
        req.pose.CopyFrom(angles_pb(pose, "pose"))
    return req


def _end(e: pb.RangeEnd) -> RangeEnd:
    return RangeEnd(e.deg, vocab.RANGE_BOUNDS.get(e.bound, "unspecified"), tuple(e.bodies), e.reason)


def ranges_from_pb(r: pb.GetAxisRangesResponse) -> AxisRanges:
    from .client import angles_dict, versions_from_pb
    return AxisRanges(
        pose=angles_dict(r.pose),
        ranges=tuple(AxisRange(x.axis, x.motor, x.value_deg, _end(x.lower), _end(x.upper)) for x in r.ranges),
        resolution_deg=r.resolution_deg, tolerance_m=r.tolerance_m, collides=r.collides, reason=r.reason,
        versions=versions_from_pb(r.versions),
    )
