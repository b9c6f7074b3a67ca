"""gpCAM with the guard as constraint and cost (``pip install "tasguard[gpcam]"``).

gpCAM (``gpcam`` 8.x) scores a candidate ``x`` as ``acquisition(x) / cost(origin, x)``, where the
``cost_function`` given to ``GPOptimizer(..., cost_function=...)`` is called as
``cost(origin, x)`` with ``origin`` the ``position=`` passed to ``ask()`` and ``x`` a V x D array.
Here:

- :class:`HkleSpace` is gpCAM's input space: a cut through (h, k, l, E), ``x = (s_1.., E)``
  with ``(h, k, l) = origin + sum(s_i * direction_i)``. Points reach the daemon as (h, k, l, E);
  the daemon turns them into motor angles through the instrument's UB matrix and fixed k
  (``EvaluateTargets``/``ComputeAngles``). No angle is computed in Python.
- :class:`GuardCost` is the cost function: travel time in seconds from the instrument's pose to
  every candidate, from ONE batched ``EvaluateTargets`` call (``plan_paths``) per gpCAM call,
  plus an optional fixed counting time. One rule (:func:`~tasguard.integrations.agent.costed_seconds`):
  the direct move's time when the sweep check passes it, else the planned path's (detours
  count); unreachable candidates cost ``inf``. :func:`drive_as_costed` drives that same way.
- :class:`StraightLineCost` is the cost of the Front. Mater. 2022 TAS benchmark, without any
  collision knowledge: max over axes of |delta angle| / speed, plus the counting time.
- :func:`ask_batch` asks gpCAM for ``n`` reachable points and orders them into a tour with the
  guard's pairwise travel times.
- :func:`ask_reachable` is the feasibility filter, done the way gpCAM supports it for a
  discrete search: a **candidate set** (``ask(input_set=[...])`` with a list). The candidates
  are evaluated once; only the reachable ones (angles exist, within limits, not blocked, and in
  the start's free region) are handed to ``ask()``, whose cost function reads that same
  evaluation. So one ``EvaluateTargets`` call per ask, and an unreachable point can never be
  proposed. Why not the alternatives: an infinite cost alone is not enough (gpCAM divides the
  score by the cost, so a negative score over ``inf`` is ``-0.0`` and beats every reachable
  point whose score is negative, and with nothing reachable gpCAM still returns a point), and
  scipy ``constraints`` only work with the continuous optimisers, which call the cost once per
  population member and generation (thousands of calls per ask), and need a smooth constraint
  function that a collision map does not have.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..client import GuardClient
from ..types import Evaluations, TargetEvaluation, Versions
from ..v1 import guard_pb2 as pb
from .agent import Drive, costed_reachable, costed_seconds, drive_as_costed, order_tour, tour_seconds

__all__ = ["HkleSpace", "GuardCost", "StraightLineCost", "Proposal", "Batch", "ask_reachable", "ask_batch",
           "drive_as_costed", "Drive", "axis_speeds", "costed_seconds"]

AnglesDict = Dict[str, float]


class HkleSpace:
    """gpCAM's input space: ``x = (s_1, ..., s_n, E)``, ``(h, k, l) = origin + sum(s_i * d_i)``.

    ``bounds``: n + 1 rows ``[low, high]`` (the s_i in reciprocal lattice units along each
    direction, E in meV). ``HkleSpace([[0.2, 2.0], [0.5, 5.0]])`` is the (h, 0, 0) line against
    energy; ``HkleSpace.full(...)`` is all of (h, k, l, E).
    """

    def __init__(self, bounds: Sequence[Sequence[float]], origin: Sequence[float] = (0.0, 0.0, 0.0),
                 directions: Sequence[Sequence[float]] = ((1.0, 0.0, 0.0),),
                 names: Optional[Sequence[str]] = None):
        self.bounds = np.asarray(bounds, dtype=float)
        self.origin = np.asarray(origin, dtype=float).reshape(3)
        self.directions = np.asarray(directions, dtype=float).reshape(-1, 3)
        if self.bounds.shape != (len(self.directions) + 1, 2):
            raise ValueError(f"bounds: need {len(self.directions) + 1} rows [low, high] (one per direction, "
                             f"then energy), got shape {self.bounds.shape}")
        if not np.all(np.isfinite(self.bounds)) or np.any(self.bounds[:, 0] > self.bounds[:, 1]):
            raise ValueError(f"bounds: each row must be finite [low, high], got {self.bounds.tolist()}")
        self.names = tuple(names) if names else tuple(f"s{i + 1}" for i in range(len(self.directions))) + ("E",)

    @classmethod
    def full(cls, bounds: Sequence[Sequence[float]]) -> "HkleSpace":
        """x = (h, k, l, E) with ``bounds`` four rows."""
        return cls(bounds, directions=np.eye(3), names=("h", "k", "l", "E"))

    @property
    def dim(self) -> int:
        return len(self.bounds)

    def rows(self, x: Any) -> np.ndarray:
        """Any point or points → a V x D float array."""
        a = np.asarray(x, dtype=float)
        return a.reshape(-1, self.dim)

    def hkle(self, x: Any) -> Dict[str, float]:
        """One point → {"h", "k", "l", "energy_mev"} (what the daemon takes as a position)."""
        row = self.rows(x)
        if len(row) != 1:
            raise ValueError(f"hkle: expected one point, got {len(row)}")
        return self.hkles(row)[0]

    def hkles(self, x: Any) -> List[Dict[str, float]]:
        rows = self.rows(x)
        hkl = self.origin + rows[:, :-1] @ self.directions
        return [{"h": float(q[0]), "k": float(q[1]), "l": float(q[2]), "energy_mev": float(r[-1])}
                for q, r in zip(hkl, rows)]

    def grid(self, counts: Sequence[int]) -> np.ndarray:
        """A regular grid over the bounds, ``counts[i]`` points along dimension i (V x D, last axis fastest)."""
        if len(counts) != self.dim or any(int(c) < 1 for c in counts):
            raise ValueError(f"counts: need {self.dim} positive integers, got {list(counts)}")
        axes = [np.linspace(lo, hi, int(c)) if int(c) > 1 else np.array([(lo + hi) / 2])
                for (lo, hi), c in zip(self.bounds, counts)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def candidates(self, counts: Sequence[int]) -> List[np.ndarray]:
        """The grid as gpCAM's candidate-set format (a list of 1-D arrays)."""
        return list(self.grid(counts))


def _key(row: np.ndarray) -> bytes:
    return np.ascontiguousarray(row, dtype=float).tobytes()


class GuardCost:
    """gpCAM cost function: seconds to get to each candidate and measure it.

    ``cost(origin, x)`` = the travel time of the way that will be driven from the instrument's
    pose to each row of ``x`` (one batched ``EvaluateTargets`` call with ``plan_paths``): the
    direct move's time (``direct_travel_time_s``) when the sweep check passes it, else the
    planned path's (``path_travel_time_s``), plus ``counting_time_s``; ``inf`` where the guard
    finds no safe way (``unreachable_cost``). The
    pose: the motor angles given to :meth:`place` for that origin (the pose the instrument really
    has, e.g. after driving), otherwise the daemon's ``ComputeAngles`` of ``origin``.

    gpCAM divides the score by the cost, so a zero cost (the current point with no counting
    time) would score infinite: costs are at least ``min_cost_s``.
    """

    def __init__(self, client: GuardClient, space: HkleSpace, counting_time_s: float = 0.0,
                 mode: Optional[str] = None, min_cost_s: float = 1e-3, unreachable_cost: float = np.inf,
                 timeout_s: Optional[float] = None):
        if not counting_time_s >= 0 or not min_cost_s > 0:
            raise ValueError("counting_time_s must be >= 0 and min_cost_s > 0 (seconds)")
        self.client = client
        self.space = space
        self.counting_time_s = float(counting_time_s)
        self.mode = mode
        self.min_cost_s = float(min_cost_s)
        self.unreachable_cost = float(unreachable_cost)
        self.timeout_s = timeout_s
        self.calls = 0  # EvaluateTargets calls this object made
        self.last: Optional[Tuple[np.ndarray, Evaluations]] = None
        self._placed: Optional[Tuple[bytes, AnglesDict]] = None
        self._prefetched: Optional[Dict[bytes, TargetEvaluation]] = None

    def place(self, x: Any, angles: Mapping[str, float]) -> None:
        """The instrument stands at space point ``x`` with these motor angles (degrees)."""
        self._placed = (_key(self.space.rows(x)[0]), dict(angles))

    def pose(self, origin: Any) -> AnglesDict:
        """Motor angles for ``origin``: the placed pose, or the daemon's ComputeAngles."""
        row = self.space.rows(origin)[0]
        if self._placed is not None and self._placed[0] == _key(row):
            return dict(self._placed[1])
        return self.client.compute_angles(hkle=self.space.hkle(row), timeout_s=self.timeout_s).angles

    def evaluate(self, origin: Any, x: Any) -> Evaluations:
        """ONE EvaluateTargets call (plan_paths) from the pose at ``origin`` to every row of ``x``."""
        rows = self.space.rows(x)
        evs = self.client.evaluate_targets(self.pose(origin), self.space.hkles(rows), plan_paths=True,
                                           mode=self.mode, timeout_s=self.timeout_s)
        self.calls += 1
        if len(evs) != len(rows):
            raise RuntimeError(f"EvaluateTargets answered {len(evs)} evaluations for {len(rows)} targets")
        self.last = (rows, evs)
        return evs

    def seconds(self, evaluations: Sequence[TargetEvaluation]) -> np.ndarray:
        """Travel + counting time per evaluation (``unreachable_cost`` where not reachable)."""
        out = np.array([costed_seconds(e) + self.counting_time_s if costed_reachable(e) else self.unreachable_cost
                        for e in evaluations], dtype=float)
        return np.maximum(out, self.min_cost_s)

    def __call__(self, origin: Any, x: Any, cost_func_params: Any = None) -> np.ndarray:
        rows = self.space.rows(x)
        if self._prefetched is not None:
            found = [self._prefetched.get(_key(r)) for r in rows]
            if all(e is not None for e in found):
                return self.seconds(found)
        return self.seconds(self.evaluate(origin, rows))

    @contextlib.contextmanager
    def prefetched(self, rows: np.ndarray, evaluations: Sequence[TargetEvaluation]) -> Iterator[None]:
        """Within the block, calls for exactly these rows read ``evaluations`` instead of calling."""
        self._prefetched = {_key(r): e for r, e in zip(rows, evaluations)}
        try:
            yield
        finally:
            self._prefetched = None



def axis_speeds(client: GuardClient, timeout_s: Optional[float] = None) -> Dict[str, Tuple[float, bool]]:
    """{axis: (speed in deg/s, wrap)} of the daemon's instrument (GetScene's axes)."""
    r = client._call(client._stub.GetScene, pb.GetSceneRequest(), timeout_s=timeout_s)
    return {a.axis: (float(a.speed_deg_per_s), bool(a.wrap)) for a in r.axes}


class StraightLineCost:
    """The cost of the Front. Mater. 2022 TAS benchmark: ``max over axes |delta angle| / speed``
    (seconds, constant speeds, no accelerations, a wrapping axis the shorter way round) from the
    origin's angles to each candidate's, plus ``counting_time_s``. It knows nothing of
    collisions: every candidate with angles has a finite cost. Angles come from ``angles`` (one
    dict per candidate row, motor degrees; None: no angles, cost ``inf``), the origin's from
    :meth:`place` or the same table.
    """

    def __init__(self, space: HkleSpace, candidates: Any, angles: Sequence[Optional[Mapping[str, float]]],
                 speeds: Mapping[str, Tuple[float, bool]], counting_time_s: float = 0.0, min_cost_s: float = 1e-3):
        rows = space.rows(candidates)
        if len(angles) != len(rows):
            raise ValueError(f"angles: need one entry per candidate ({len(rows)}), got {len(angles)}")
        if not counting_time_s >= 0 or not min_cost_s > 0:
            raise ValueError("counting_time_s must be >= 0 and min_cost_s > 0 (seconds)")
        self.space, self.speeds = space, dict(speeds)
        self.counting_time_s, self.min_cost_s = float(counting_time_s), float(min_cost_s)
        self.table = {_key(r): (dict(a) if a is not None else None) for r, a in zip(rows, angles)}
        self._placed: Optional[Tuple[bytes, AnglesDict]] = None

    @classmethod
    def from_guard(cls, client: GuardClient, space: HkleSpace, candidates: Any, counting_time_s: float = 0.0,
                   timeout_s: Optional[float] = None) -> "StraightLineCost":
        """Speeds from the daemon's instrument, each candidate's angles from ``ComputeAngles``
        (kinematics only: an agent without the guard still needs angles to drive)."""
        rows = space.rows(candidates)
        angles: List[Optional[AnglesDict]] = []
        for q in space.hkles(rows):
            try:
                angles.append(client.compute_angles(hkle=q, timeout_s=timeout_s).angles)
            except Exception:  # no scattering triangle: no angles (the daemon said why)
                angles.append(None)
        return cls(space, rows, angles, axis_speeds(client, timeout_s), counting_time_s)

    def place(self, x: Any, angles: Mapping[str, float]) -> None:
        """The instrument stands at space point ``x`` with these motor angles (degrees)."""
        self._placed = (_key(self.space.rows(x)[0]), dict(angles))

    def angles(self, x: Any) -> Optional[AnglesDict]:
        return self.table.get(_key(self.space.rows(x)[0]))

    def seconds_between(self, a: Optional[Mapping[str, float]], b: Optional[Mapping[str, float]]) -> float:
        """max over axes |b - a| / speed, seconds; ``inf`` without angles at either end."""
        if a is None or b is None:
            return float("inf")
        worst = 0.0
        for axis, (speed, wrap) in self.speeds.items():
            if axis not in a or axis not in b or not speed > 0:
                continue
            d = float(b[axis]) - float(a[axis])
            if wrap:
                d = (d + 180.0) % 360.0 - 180.0
            worst = max(worst, abs(d) / speed)
        return worst

    def __call__(self, origin: Any, x: Any, cost_func_params: Any = None) -> np.ndarray:
        row = self.space.rows(origin)[0]
        if self._placed is not None and self._placed[0] == _key(row):
            here: Optional[AnglesDict] = self._placed[1]
        else:
            here = self.table.get(_key(row))
        out = np.array([self.seconds_between(here, self.table.get(_key(r))) + self.counting_time_s
                        for r in self.space.rows(x)], dtype=float)
        return np.maximum(out, self.min_cost_s)


@dataclass(frozen=True)
class Proposal:
    """What :func:`ask_reachable` proposes: a point the guard can reach, and why the others were not."""
    x: Optional[np.ndarray]  # the chosen point (None: no candidate was reachable)
    hkle: Optional[Dict[str, float]]
    evaluation: Optional[TargetEvaluation]  # safe_directly, the costed times, target_angles (motor deg)
    cost_s: float  # travel + counting time of the chosen point (the costed rule)
    score: float  # gpCAM's f_a(x) for it
    refused: Tuple[Tuple[np.ndarray, str], ...]  # (candidate, the guard's reason) not handed to gpCAM
    versions: Versions  # the obstacle set the evaluation was computed against

    @property
    def found(self) -> bool:
        return self.x is not None


def _ask(gp: Any, cost: GuardCost, candidates: Any, position: Any, n: int, acquisition_function: Any,
         ask_kwargs: Mapping[str, Any]) -> Tuple[List[Proposal], Tuple[Tuple[np.ndarray, str], ...], Evaluations]:
    """gpCAM's ask over the reachable part of ``candidates`` (one EvaluateTargets call)."""
    if getattr(gp, "cost_function", None) is not cost:
        raise ValueError("gp.cost_function must be this GuardCost: GPOptimizer(..., cost_function=cost)")
    if position is None:
        raise ValueError("position: gpCAM applies the cost only with a position (the instrument's point)")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: the number of points to ask for must be an integer >= 1, got {n!r}")
    for key in ("input_set", "position", "vectorized", "n"):
        if key in ask_kwargs:
            raise ValueError(f"{key}: set by this function, not passed on to gp.ask")
    rows = cost.space.rows(candidates)
    evs = cost.evaluate(position, rows)
    keep = [i for i, e in enumerate(evs) if costed_reachable(e)]
    refused = tuple((rows[i], evs[i].reason or "unreachable") for i, e in enumerate(evs) if not costed_reachable(e))
    if not keep:
        return [], refused, evs
    kept = rows[keep]
    with cost.prefetched(kept, [evs[i] for i in keep]):
        res = gp.ask(list(kept), position=cost.space.rows(position)[0], acquisition_function=acquisition_function,
                     n=int(n), vectorized=True, **ask_kwargs)
    chosen = np.asarray(res["x"], dtype=float).reshape(-1, cost.space.dim)
    scores = np.asarray(res["f_a(x)"], dtype=float).reshape(-1)
    index = {_key(r): i for r, i in zip(kept, keep)}
    out = []
    for k, c in enumerate(chosen):
        i = index.get(_key(c))
        if i is None:  # fail closed: never hand on a point the guard did not clear
            raise RuntimeError(f"gpCAM proposed {c.tolist()}, which is not one of the reachable candidates")
        score = float(scores[k] if len(scores) == len(chosen) else scores[0])  # set-valued: one score
        out.append(Proposal(c, cost.space.hkle(c), evs[i], float(cost.seconds([evs[i]])[0]), score, refused,
                            evs.versions))
    return out, refused, evs


def ask_reachable(gp: Any, cost: GuardCost, candidates: Any, position: Any,
                  acquisition_function: Any = "variance", **ask_kwargs: Any) -> Proposal:
    """One gpCAM ``ask()`` over the reachable part of ``candidates``, with ONE EvaluateTargets call.

    ``gp``: a ``gpcam.GPOptimizer`` created with ``cost_function=cost``; ``position``: where the
    instrument is, in the space's coordinates (``cost.place`` it with the real motor angles).
    Extra keyword arguments go to ``gp.ask``. For ``n > 1`` use :func:`ask_batch`.
    """
    if "n" in ask_kwargs and ask_kwargs["n"] != 1:
        raise ValueError("n: ask_reachable proposes one point; ask_batch(gp, cost, candidates, position, n=...) "
                         "asks for several and orders them into a tour")
    ask_kwargs.pop("n", None)
    props, refused, evs = _ask(gp, cost, candidates, position, 1, acquisition_function, ask_kwargs)
    if not props:
        return Proposal(None, None, None, float("inf"), float("nan"), refused, evs.versions)
    return props[0]


@dataclass(frozen=True)
class Batch:
    """``n`` reachable points from one gpCAM ask, ordered into a tour from the instrument's pose.

    Travel times (seconds) follow the costed rule, between the points' target angles, from one
    ``EvaluateTargets`` call per point; counting time is left out (the same for every order).
    """
    proposals: Tuple[Proposal, ...]  # in the tour's order: drive them in this order
    legs: Tuple[TargetEvaluation, ...]  # legs[k]: to proposals[k] from the pose / from proposals[k-1]
    gpcam_order: Tuple[int, ...]  # proposals[gpcam_order[j]] is gpCAM's j-th point
    tour_s: float  # travel time of the tour
    gpcam_order_s: float  # travel time in gpCAM's order
    refused: Tuple[Tuple[np.ndarray, str], ...]
    versions: Versions

    @property
    def saved_s(self) -> float:
        return self.gpcam_order_s - self.tour_s


def ask_batch(gp: Any, cost: GuardCost, candidates: Any, position: Any, n: int,
              acquisition_function: Any = "variance", **ask_kwargs: Any) -> Batch:
    """gpCAM's ``ask(n=n)`` over the reachable candidates (as :func:`ask_reachable`), then the
    points ordered into a tour (:func:`~tasguard.integrations.agent.order_tour`) with the guard's
    pairwise travel times: ``1 + len(points)`` EvaluateTargets calls in all. Fewer than ``n``
    points when fewer are reachable; none when nothing is."""
    props, refused, evs = _ask(gp, cost, candidates, position, n, acquisition_function, ask_kwargs)
    if not props:
        return Batch((), (), (), 0.0, 0.0, refused, evs.versions)
    hkles = [p.hkle for p in props]
    start = [costed_seconds(p.evaluation) for p in props]
    pair: List[List[TargetEvaluation]] = []
    for p in props:
        row = cost.client.evaluate_targets(p.evaluation.target_angles, hkles, plan_paths=True, mode=cost.mode,
                                           timeout_s=cost.timeout_s)
        cost.calls += 1
        pair.append(list(row))
    between = [[0.0 if i == j else costed_seconds(pair[i][j]) for j in range(len(props))] for i in range(len(props))]
    order = order_tour(start, between)
    legs = [props[order[0]].evaluation] + [pair[a][b] for a, b in zip(order[:-1], order[1:])]
    where = {g: k for k, g in enumerate(order)}
    return Batch(tuple(props[i] for i in order), tuple(legs), tuple(where[j] for j in range(len(props))),
                 tour_seconds(order, start, between), tour_seconds(list(range(len(props))), start, between),
                 refused, evs.versions)
