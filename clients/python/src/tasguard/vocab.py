"""One vocabulary from the proto, by one rule: the word for an enum value is its name in
``guard.proto`` without the enum's prefix, in lower case (``OUTCOME_START_IN_COLLISION`` →
``"start_in_collision"``, ``PLAN_OUTCOME_NO_PATH`` → ``"no_path"``). The daemon's command line,
metrics and load test use the same words. The prefix is read off the zero value, which the
proto's convention names ``<PREFIX>_UNSPECIFIED``; so a value added to the proto has its word
here without an edit (``tests/test_vocab.py`` checks every value of every enum).
"""
from __future__ import annotations

from typing import Any, Dict

from .v1 import guard_pb2 as pb


def prefix(enum: Any) -> str:
    """``"OUTCOME_"`` for ``pb.Outcome``: the zero value's name without ``UNSPECIFIED``."""
    zero = enum.Name(0)
    if not zero.endswith("_UNSPECIFIED"):
        raise ValueError(f"{enum.DESCRIPTOR.full_name}: the zero value {zero} is not <PREFIX>_UNSPECIFIED")
    return zero[: -len("UNSPECIFIED")]


def labels(enum: Any) -> Dict[int, str]:
    """{number: word} for every value of a generated enum, ``unspecified`` included."""
    p = prefix(enum)
    return {v.number: v.name[len(p):].lower() for v in enum.DESCRIPTOR.values}


def numbers(enum: Any) -> Dict[str, int]:
    """{word: number} for the values a caller may name (all but ``unspecified``), in proto order."""
    return {word: n for n, word in labels(enum).items() if n != 0}


OUTCOMES = labels(pb.Outcome)
PLAN_OUTCOMES = labels(pb.PlanOutcome)
REBUILD_STATES = labels(pb.RebuildState)
RANGE_BOUNDS = labels(pb.RangeBound)
STOP_CAUSES = {**labels(pb.StopCause), pb.STOP_CAUSE_UNSPECIFIED: ""}  # "" goes with CONTINUE
MODES = numbers(pb.MotionMode)
STRATEGIES = numbers(pb.Strategy)
EXPORT_FORMATS = numbers(pb.ExportFormat)

__all__ = ["prefix", "labels", "numbers", "OUTCOMES", "PLAN_OUTCOMES", "REBUILD_STATES", "RANGE_BOUNDS", "STOP_CAUSES", "MODES",
           "STRATEGIES", "EXPORT_FORMATS"]
