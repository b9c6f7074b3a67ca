"""The simulated experiment behind autonomous_dispersion.py: a spin wave to measure, an
instrument whose motion comes from the guard, and the three ways to measure it (gpCAM with the
guard, gpCAM without it, a grid scan).

Units: h in reciprocal lattice units along (h, 0, 0), energy transfer E in meV, times in
seconds, count rates in counts per second, angles in motor degrees.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from tasguard.integrations.gpcam import GuardCost, HkleSpace, ask_reachable


@dataclass(frozen=True)
class SpinWave:
    """Ferromagnetic spin wave along (h, 0, 0): omega(h) = gap + 4 J sin^2(pi h), a Gaussian line
    of width ``sigma_mev`` (standard deviation) on a flat background, in counts per second."""
    gap_mev: float = 1.8
    j_mev: float = 0.55
    sigma_mev: float = 0.35
    peak_per_s: float = 6.0
    background_per_s: float = 0.3

    def omega(self, h: np.ndarray) -> np.ndarray:
        return self.gap_mev + 4.0 * self.j_mev * np.sin(np.pi * np.asarray(h)) ** 2

    def rate(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        line = np.exp(-0.5 * ((x[:, 1] - self.omega(x[:, 0])) / self.sigma_mev) ** 2)
        return self.background_per_s + self.peak_per_s * line

    def counts(self, rng: np.random.Generator, x: np.ndarray, time_s: float) -> int:
        return int(rng.poisson(self.rate(x)[0] * time_s))


@dataclass
class Settings:
    space: HkleSpace
    candidates: np.ndarray  # V x 2, the points an agent may choose
    start_pose: Dict[str, float]
    counting_time_s: float = 30.0
    budget_s: float = float("inf")
    steps: int = 20
    initial_points: int = 3
    train_every: int = 5
    train_iter: int = 40
    model: SpinWave = field(default_factory=SpinWave)


@dataclass
class Run:
    """What one case did: the measured points in order, the moves, the refusals, the clock."""
    name: str
    points: List[np.ndarray] = field(default_factory=list)
    counts: List[int] = field(default_factory=list)
    paths: List[Tuple[Dict[str, float], ...]] = field(default_factory=list)  # waypoints per move (angles)
    refused: List[Tuple[np.ndarray, str]] = field(default_factory=list)
    collisions: int = 0  # refused proposals whose straight move would have collided (unguarded)
    experiment_time_s: float = 0.0
    travel_time_s: float = 0.0
    reconstruction_error: float = float("nan")
    gp: Any = None

    def summary(self) -> Dict[str, Any]:
        return {"steps": len(self.points), "experiment_time_s": round(self.experiment_time_s, 1),
                "travel_time_s": round(self.travel_time_s, 1),
                "counting_time_s": round(self.experiment_time_s - self.travel_time_s, 1),
                "reconstruction_error": round(self.reconstruction_error, 4),
                "refused_proposals": len(self.refused), "would_collide": self.collisions,
                "unreachable": len(self.refused) - self.collisions}


class SimulatedTAS:
    """The instrument: it moves only as the guard allows, taking the daemon's travel time at the
    motor speeds (the same figure EvaluateTargets reports); the clock adds counting time."""

    def __init__(self, client, pose: Dict[str, float], run: Run):
        self.client, self.pose, self.run = client, dict(pose), run

    def drive(self, ev) -> Tuple[bool, str]:
        """To an evaluated target as EvaluateTargets timed it: the direct move when it is safe
        directly (re-checked now), else the planned path (verified by the daemon)."""
        if ev.safe_directly:
            v = self.drive_direct(ev.target_angles)
            return v.safe, v.reason
        plan = self.client.plan_path(self.pose, ev.target_angles)
        if plan.found:
            self._moved(plan.waypoints, plan.travel_time_s)
        return plan.found, plan.reason

    def drive_direct(self, goal: Dict[str, float]):
        verdict = self.client.validate_move(self.pose, goal)
        if verdict.safe:
            self._moved((dict(self.pose), dict(goal)), verdict.duration_s)
        return verdict

    def _moved(self, waypoints, seconds: float) -> None:
        self.run.paths.append(tuple(dict(w) for w in waypoints))
        self.run.travel_time_s += seconds
        self.run.experiment_time_s += seconds
        self.pose = dict(waypoints[-1])

    def count(self, settings: Settings, rng: np.random.Generator, x: np.ndarray) -> None:
        n = settings.model.counts(rng, x, settings.counting_time_s)
        self.run.experiment_time_s += settings.counting_time_s
        self.run.points.append(np.array(x, dtype=float))
        self.run.counts.append(n)


# --- the GP (gpCAM's log-GP: intensities are positive and span decades) -----------------------
def observations(run: Run, settings: Settings) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, rate (counts+1)/t (positive, for the log-GP) and its Poisson variance (counts+1)/t^2."""
    t = settings.counting_time_s
    c = np.asarray(run.counts, dtype=float) + 1.0
    return np.asarray(run.points), c / t, c / t ** 2


def hyperparameter_bounds(space: HkleSpace) -> np.ndarray:
    span = space.bounds[:, 1] - space.bounds[:, 0]
    return np.array([[0.05, 20.0], [0.02, span[0]], [0.05, span[1]]])


def new_gp(run: Run, settings: Settings, cost: Optional[GuardCost] = None):
    import gpcam

    x, y, v = observations(run, settings)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gp = gpcam.LogGPOptimizer(x, y, noise_variances=v, cost_function=cost,
                                  init_hyperparameters=np.array([1.0, 0.2, 0.5]))
    return gp


def train(gp, settings: Settings, seed: int) -> None:
    np.random.seed(seed)  # gpCAM's local training draws its restarts from numpy's global generator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gp.train(hyperparameter_bounds=hyperparameter_bounds(settings.space), method="local", n_restarts=2,
                 max_iter=settings.train_iter)


def tell(gp, run: Run, settings: Settings) -> None:
    x, y, v = observations(run, settings)
    gp.tell(x[-1:], y[-1:], noise_variances=v[-1:])


def intensity_std(x, gpo) -> np.ndarray:
    """Acquisition: the posterior standard deviation of the intensity (not of its log), as in
    log-GP active learning for TAS: the agent looks where the signal is uncertain."""
    return np.asarray(gpo.evaluate_posterior(x)["std"]).reshape(-1)


def reconstruction_error(run: Run, settings: Settings, test: np.ndarray, seed: int) -> float:
    """Relative L2 error of the log-GP mean intensity against the true model on ``test``."""
    if len(run.points) < 2:
        return float("nan")
    gp = new_gp(run, settings)
    train(gp, settings, seed)
    mean = np.asarray(gp.evaluate_posterior(test)["mean"]).reshape(-1)
    truth = settings.model.rate(test)
    run.gp = gp
    return float(np.linalg.norm(mean - truth) / np.linalg.norm(truth))


# --- the three cases ----------------------------------------------------------------------------
def start(client, tas: SimulatedTAS, settings: Settings, seed: int, rng) -> None:
    """The same seeded first points for every case: each drawn from the candidates the guard can
    reach from where the instrument stands, and driven to as the guard allows."""
    pick = np.random.default_rng(seed)
    for _ in range(settings.initial_points):
        evs = client.evaluate_targets(tas.pose, settings.space.hkles(settings.candidates), plan_paths=True)
        ok = np.flatnonzero([e.reachable for e in evs])
        i = int(ok[pick.integers(len(ok))])
        if tas.drive(evs[i])[0]:
            tas.count(settings, rng, settings.candidates[i])


def run_guarded(client, settings: Settings, seed: int, on_step=None) -> Run:
    """gpCAM with the guard: GuardCost as gpCAM's cost, candidates filtered by ask_reachable, each
    point driven as the guard timed it (direct when safe, else along the planned path)."""
    run = Run("guarded")
    rng = np.random.default_rng(seed + 1)
    tas = SimulatedTAS(client, settings.start_pose, run)
    cost = GuardCost(client, settings.space, counting_time_s=settings.counting_time_s)
    start(client, tas, settings, seed, rng)
    gp = new_gp(run, settings, cost)
    train(gp, settings, seed)
    while len(run.points) < settings.steps:
        here = run.points[-1]
        cost.place(here, tas.pose)
        prop = ask_reachable(gp, cost, settings.candidates, position=here, acquisition_function=intensity_std)
        if on_step is not None:
            on_step(run, prop)
        if not prop.found or run.experiment_time_s + prop.cost_s > settings.budget_s:
            break
        ok, reason = tas.drive(prop.evaluation)
        if not ok:  # the obstacles changed between the ask and the drive
            run.refused.append((prop.x, reason))
            continue
        tas.count(settings, rng, prop.x)
        tell(gp, run, settings)
        if len(run.points) % settings.train_every == 0:
            train(gp, settings, seed + len(run.points))
    return run


def run_unguarded(client, settings: Settings, seed: int) -> Run:
    """gpCAM without the guard: no travel cost, every candidate allowed, straight moves.

    A proposal with no angles within limits, or colliding where it stands, or out of reach, is
    counted and dropped from the candidates. A straight move that would collide is counted too;
    the simulation then lets an operator drive the guard's planned path instead, charging only its
    travel time (a real instrument would have hit something first)."""
    run = Run("unguarded")
    rng = np.random.default_rng(seed + 1)
    tas = SimulatedTAS(client, settings.start_pose, run)
    start(client, tas, settings, seed, rng)  # the same start as the guarded run
    gp = new_gp(run, settings)
    train(gp, settings, seed)
    left = [np.array(c) for c in settings.candidates]
    while len(run.points) < settings.steps and left:
        res = gp.ask(left, acquisition_function=intensity_std, n=1, vectorized=True)
        x = np.asarray(res["x"], dtype=float).reshape(-1, 2)[0]
        ev = client.evaluate_targets(tas.pose, [settings.space.hkle(x)], plan_paths=True)[0]
        if not ev.reachable:
            run.refused.append((x, ev.reason))
            left = [c for c in left if not np.array_equal(c, x)]
            continue
        if run.experiment_time_s + ev.path_travel_time_s + settings.counting_time_s > settings.budget_s:
            break
        if not ev.safe_directly:
            run.refused.append((x, f"the straight move would collide: {ev.reason}"))
            run.collisions += 1
        if not tas.drive(ev)[0]:
            left = [c for c in left if not np.array_equal(c, x)]
            continue
        tas.count(settings, rng, x)
        tell(gp, run, settings)
        if len(run.points) % settings.train_every == 0:
            train(gp, settings, seed + len(run.points))
    return run


def grid_points(settings: Settings, n: int) -> np.ndarray:
    """About ``n`` points on a regular grid over the window, in serpentine constant-Q order."""
    (h0, h1), (e0, e1) = settings.space.bounds
    aspect = (h1 - h0) / 0.1 / ((e1 - e0) / 0.25)  # grid steps of ~0.1 r.l.u. against ~0.25 meV
    nh = max(2, int(round(np.sqrt(n * aspect))))
    ne = max(2, int(round(n / nh)))
    out = []
    for i, h in enumerate(np.linspace(h0, h1, nh)):
        es = np.linspace(e0, e1, ne)
        out.extend((h, e) for e in (es if i % 2 == 0 else es[::-1]))
    return np.array(out)


def run_grid(client, settings: Settings, n_points: int, seed: int) -> Run:
    """A plain grid scan of about ``n_points`` points, driven along planned paths; points the guard
    finds unreachable are skipped (and counted)."""
    run = Run("grid")
    rng = np.random.default_rng(seed + 1)
    tas = SimulatedTAS(client, settings.start_pose, run)
    for x in grid_points(settings, n_points):
        goal = client.evaluate_targets(tas.pose, [settings.space.hkle(x)], plan_paths=True)[0]
        if not goal.reachable:
            run.refused.append((x, goal.reason))
            continue
        if run.experiment_time_s + goal.path_travel_time_s + settings.counting_time_s > settings.budget_s:
            break
        ok, reason = tas.drive(goal)
        if not ok:
            run.refused.append((x, reason))
            continue
        tas.count(settings, rng, x)
    return run
