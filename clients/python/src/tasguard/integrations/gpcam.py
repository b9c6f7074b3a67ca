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
  every candidate along the planned path (detours count), from ONE batched ``EvaluateTargets``
  call (``plan_paths``) per gpCAM call, plus an optional fixed counting time. Unreachable
  candidates cost ``inf``.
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

    ``cost(origin, x)`` = the planned path's travel time from the instrument's pose to each row of
    ``x`` (``EvaluateTargets.path_travel_time_s``, one batched call with ``plan_paths``) plus
    ``counting_time_s``; ``inf`` where the guard finds no safe way (``unreachable_cost``). The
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
        out = np.array([e.path_travel_time_s + self.counting_time_s if e.reachable else self.unreachable_cost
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


@dataclass(frozen=True)
class Proposal:
    """What :func:`ask_reachable` proposes: a point the guard can reach, and why the others were not."""
    x: Optional[np.ndarray]  # the chosen point (None: no candidate was reachable)
    hkle: Optional[Dict[str, float]]
    evaluation: Optional[TargetEvaluation]  # reachable, path_travel_time_s, target_angles (motor deg)
    cost_s: float  # travel + counting time of the chosen point
    score: float  # gpCAM's f_a(x): acquisition / cost
    refused: Tuple[Tuple[np.ndarray, str], ...]  # (candidate, the guard's reason) not handed to gpCAM
    versions: Versions  # the obstacle set the evaluation was computed against

    @property
    def found(self) -> bool:
        return self.x is not None


def ask_reachable(gp: Any, cost: GuardCost, candidates: Any, position: Any,
                  acquisition_function: Any = "variance", **ask_kwargs: Any) -> Proposal:
    """One gpCAM ``ask()`` over the reachable part of ``candidates``, with ONE EvaluateTargets call.

    ``gp``: a ``gpcam.GPOptimizer`` created with ``cost_function=cost``; ``position``: where the
    instrument is, in the space's coordinates (``cost.place`` it with the real motor angles).
    Extra keyword arguments go to ``gp.ask``.
    """
    if getattr(gp, "cost_function", None) is not cost:
        raise ValueError("gp.cost_function must be this GuardCost: GPOptimizer(..., cost_function=cost)")
    if position is None:
        raise ValueError("position: gpCAM applies the cost only with a position (the instrument's point)")
    rows = cost.space.rows(candidates)
    evs = cost.evaluate(position, rows)
    keep = [i for i, e in enumerate(evs) if e.reachable]
    refused = tuple((rows[i], evs[i].reason or "unreachable") for i, e in enumerate(evs) if not e.reachable)
    if not keep:
        return Proposal(None, None, None, float("inf"), float("nan"), refused, evs.versions)
    kept = rows[keep]
    with cost.prefetched(kept, [evs[i] for i in keep]):
        res = gp.ask(list(kept), position=cost.space.rows(position)[0], acquisition_function=acquisition_function,
                     n=1, vectorized=True, **ask_kwargs)
    chosen = np.asarray(res["x"], dtype=float).reshape(-1, cost.space.dim)[0]
    index = {_key(r): i for r, i in zip(kept, keep)}.get(_key(chosen))
    if index is None:  # fail closed: never hand on a point the guard did not clear
        raise RuntimeError(f"gpCAM proposed {chosen.tolist()}, which is not one of the reachable candidates")
    ev = evs[index]
    return Proposal(chosen, cost.space.hkle(chosen), ev, float(cost.seconds([ev])[0]),
                    float(np.asarray(res["f_a(x)"]).reshape(-1)[0]), refused, evs.versions)
