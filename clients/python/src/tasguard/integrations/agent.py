"""Helpers for autonomous agents (e.g. a GP loop): cost, filter, drive and order candidate targets.

One rule decides what a target costs and how it is driven (:func:`costed_seconds`,
:func:`drive_as_costed`): the direct move when the guard's sweep check passes it
(``safe_directly``), else the planned path (``plan_paths``). Times are seconds, angles motor
degrees.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from ..client import GuardClient
from ..types import TargetEvaluation, Versions

AnglesDict = Dict[str, float]


def costed_reachable(ev: TargetEvaluation) -> bool:
    """A safe way is known: the direct move passes the sweep check, or a path was planned."""
    return bool(ev.safe_directly or ev.reachable)


def costed_seconds(ev: TargetEvaluation) -> float:
    """The travel time of the way that will be driven: the direct move's when it is safe
    directly, else the planned path's; ``inf`` when neither exists."""
    if ev.safe_directly:
        return float(ev.direct_travel_time_s)
    if ev.reachable:
        return float(ev.path_travel_time_s)
    return math.inf


def evaluate(client: GuardClient, current: Optional[Mapping[str, float]], candidates: Sequence[Mapping[str, float]],
             plan_paths: bool = True) -> List[Tuple[Mapping[str, float], TargetEvaluation]]:
    """(candidate, evaluation) pairs in candidate order, one EvaluateTargets call."""
    evs = client.evaluate_targets(current, candidates, plan_paths=plan_paths)
    return list(zip(candidates, evs))


def filter_reachable(client: GuardClient, current: Optional[Mapping[str, float]],
                     candidates: Sequence[Mapping[str, float]], require_direct: bool = False,
                     max_travel_s: Optional[float] = None) -> List[Tuple[Mapping[str, float], TargetEvaluation]]:
    """Keeps candidates that are reachable (directly, if asked) within ``max_travel_s`` (costed time)."""
    out = []
    for cand, ev in evaluate(client, current, candidates, plan_paths=not require_direct):
        if not costed_reachable(ev) or (require_direct and not ev.safe_directly):
            continue
        if max_travel_s is not None and costed_seconds(ev) > max_travel_s:
            continue
        out.append((cand, ev))
    return out


def best_by_cost(client: GuardClient, current: Optional[Mapping[str, float]],
                 candidates: Sequence[Mapping[str, float]], utilities: Sequence[float],
                 seconds_per_unit: float = 60.0) -> Optional[Tuple[Mapping[str, Any], TargetEvaluation, float]]:
    """Picks the reachable candidate maximising utility - costed travel time / seconds_per_unit."""
    best = None
    for (cand, ev), u in zip(evaluate(client, current, candidates), utilities):
        if not costed_reachable(ev):
            continue
        score = float(u) - costed_seconds(ev) / seconds_per_unit
        if best is None or score > best[2]:
            best = (cand, ev, score)
    return best


# --- driving the way the cost assumed ------------------------------------------------------------
@dataclass(frozen=True)
class Drive:
    """What :func:`drive_as_costed` did. ``pose`` is where the instrument stands afterwards (the
    start when nothing moved); ``waypoints`` the poses passed, start first."""
    ok: bool
    reason: str
    direct: bool  # driven (or meant to be driven) as the direct move
    pose: AnglesDict
    waypoints: Tuple[AnglesDict, ...]
    segments_driven: int
    travel_time_s: float  # the guard's time of the segments driven (ValidateMove durations)
    costed_s: float  # what the evaluation charged (costed_seconds)
    versions: Versions = field(default_factory=Versions)


Mover = Callable[[AnglesDict, AnglesDict], Optional[Mapping[str, float]]]


def drive_as_costed(client: GuardClient, pose: Mapping[str, float], evaluation: TargetEvaluation, move: Mover,
                    mode: Optional[str] = None, timeout_s: Optional[float] = None) -> Drive:
    """Drives to an evaluated target the way :func:`costed_seconds` charged it.

    The direct move when ``evaluation.safe_directly``, else ``PlanPath``'s path. Every segment is
    checked again with ``ValidateMove`` from where the instrument stands, just before
    ``move(start, goal)`` drives it; ``move`` returns the pose reached (motor degrees) or None
    for ``goal``. A refused check stops the drive where it stands (``ok`` False, the guard's
    reason); nothing is replanned silently, so the caller asks again with the new state.
    """
    here = dict(pose)
    costed = costed_seconds(evaluation)
    if not costed_reachable(evaluation) or evaluation.target_angles is None:
        return Drive(False, evaluation.reason or "unreachable", False, here, (here,), 0, 0.0, costed)
    goal = dict(evaluation.target_angles)
    direct = bool(evaluation.safe_directly)
    if direct:
        route = [dict(here), goal]
        versions = Versions()
    else:
        plan = client.plan_path(here, goal, mode=mode, timeout_s=timeout_s)
        if not plan.found:
            return Drive(False, f"no path now: {plan.reason}", False, here, (here,), 0, 0.0, costed, plan.versions)
        route = [dict(w) for w in plan.waypoints]
        versions = plan.versions
    passed, seconds = [dict(here)], 0.0
    for i, nxt in enumerate(route[1:]):
        v = client.validate_move(here, nxt, mode=mode or "simultaneous", timeout_s=timeout_s)
        versions = v.versions
        if not v.safe:
            what = "the direct move" if direct else f"segment {i + 1} of {len(route) - 1}"
            return Drive(False, f"{what} refused now: {v.reason}", direct, here, tuple(passed), i, seconds, costed,
                         versions)
        reached = move(dict(here), dict(nxt))
        here = dict(nxt) if reached is None else dict(reached)
        passed.append(dict(here))
        seconds += v.duration_s
    return Drive(True, "", direct, here, tuple(passed), len(route) - 1, seconds, costed, versions)


# --- ordering a batch into a tour ----------------------------------------------------------------
def tour_seconds(order: Sequence[int], start_s: Sequence[float], between_s: Sequence[Sequence[float]]) -> float:
    """Time of visiting the points in ``order`` from the instrument's pose: ``start_s[i]`` from the
    pose to point i, ``between_s[i][j]`` from point i to point j (seconds, may be asymmetric)."""
    if not order:
        return 0.0
    total = float(start_s[order[0]])
    for a, b in zip(order[:-1], order[1:]):
        total += float(between_s[a][b])
    return total


def order_tour(start_s: Sequence[float], between_s: Sequence[Sequence[float]], exact_up_to: int = 7) -> List[int]:
    """An open tour through every point, starting from the pose: exact (all orders) for at most
    ``exact_up_to`` points, else nearest neighbour improved by 2-opt and single moves until no
    change helps. ``inf`` legs (no safe way) are avoided when any order avoids them."""
    n = len(start_s)
    if n <= 1:
        return list(range(n))
    if n <= exact_up_to:
        return list(min(itertools.permutations(range(n)), key=lambda o: tour_seconds(o, start_s, between_s)))
    left = set(range(n))
    order = [min(left, key=lambda j: start_s[j])]
    left.discard(order[0])
    while left:
        nxt = min(left, key=lambda j: between_s[order[-1]][j])
        order.append(nxt)
        left.discard(nxt)
    best = tour_seconds(order, start_s, between_s)
    improved = True
    while improved:
        improved = False
        for i, j in itertools.combinations(range(n), 2):
            for cand in (order[:i] + order[i:j + 1][::-1] + order[j + 1:],  # 2-opt: reverse i..j
                         order[:i] + order[i + 1:j + 1] + [order[i]] + order[j + 1:]):  # move i after j
                t = tour_seconds(cand, start_s, between_s)
                if t < best - 1e-9:
                    order, best, improved = cand, t, True
    return order
