"""The simulated experiment behind autonomous_dispersion.py and benches/agents.py: an instrument
whose motion comes from the guard, gpCAM agents with and without it, and a grid scan.

An agent is a cost (gpCAM's ``cost_function``: none, the straight-line axis time of the
Front. Mater. 2022 benchmark, or the guard's costed travel time) with or without the guard:

- with the guard, gpCAM asks over the candidates the guard can reach (one EvaluateTargets call
  per ask) and each point is driven as costed (:func:`drive_as_costed`: the direct move when the
  sweep check passes it, else the planned path, every segment checked again);
- without it, gpCAM asks over every candidate and the instrument drives straight. What a real
  instrument would lose is charged to the clock (``Settings.collision_charge_s``,
  ``refusal_charge_s``): a straight move that hits something costs the time to the contact, the
  same again to back out, and the recovery; a target the control system refuses (no angles, or
  outside the software limits) costs the refusal. The pose stays where it was, and the point is
  dropped from that agent's candidates.

Units: h in r.l.u. along (h, 0, 0), E in meV, times in seconds, angles in motor degrees.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

import tasguard
from tasguard.integrations.agent import costed_reachable, drive_as_costed
from tasguard.integrations.gpcam import GuardCost, HkleSpace, StraightLineCost, ask_reachable

from dispersion_models import SpinWave, weighted_error

COSTS = ("none", "straight", "guard")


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
    collision_charge_s: float = 600.0  # recovery after a collision (plus twice the time to the contact)
    refusal_charge_s: float = 10.0  # a target the control system refuses (no angles, outside limits)
    obstacle: Optional[Dict[str, Any]] = None  # placed in the hall once the clock passes obstacle_at_s
    obstacle_at_s: float = float("inf")


@dataclass
class Run:
    """What one agent did: the measured points in order, the moves, the refusals, the clock."""
    name: str
    points: List[np.ndarray] = field(default_factory=list)
    counts: List[int] = field(default_factory=list)
    times: List[float] = field(default_factory=list)  # experiment time when each point was counted
    paths: List[Tuple[Dict[str, float], ...]] = field(default_factory=list)  # waypoints per move (angles)
    refused: List[Tuple[np.ndarray, str]] = field(default_factory=list)
    collisions: int = 0  # straight moves that hit something (no guard)
    experiment_time_s: float = 0.0
    travel_time_s: float = 0.0
    lost_time_s: float = 0.0  # charged for collisions and refusals (no guard)
    obstacle_placed_s: Optional[float] = None
    reconstruction_error: float = float("nan")
    gp: Any = None

    def summary(self) -> Dict[str, Any]:
        counting = len(self.points) and self.experiment_time_s - self.travel_time_s - self.lost_time_s
        return {"steps": len(self.points), "experiment_time_s": round(self.experiment_time_s, 1),
                "travel_time_s": round(self.travel_time_s, 1), "counting_time_s": round(counting, 1),
                "lost_time_s": round(self.lost_time_s, 1),
                "reconstruction_error": round(self.reconstruction_error, 4),
                "refused_proposals": len(self.refused), "would_collide": self.collisions,
                "unreachable": len(self.refused) - self.collisions}


class SimulatedTAS:
    """The instrument: it moves taking the daemon's travel time at the motor speeds (the figure
    ValidateMove and EvaluateTargets report); the clock adds counting time and what is lost."""

    def __init__(self, client, settings: Settings, run: Run):
        self.client, self.settings, self.run = client, settings, run
        self.pose = dict(settings.start_pose)

    def drive_guarded(self, ev) -> Tuple[bool, str]:
        """As the evaluation costed it, every segment checked again (drive_as_costed)."""
        d = drive_as_costed(self.client, self.pose, ev, move=lambda a, b: None)
        if d.segments_driven:
            self._moved(d.waypoints, d.travel_time_s)
        return d.ok, d.reason

    def drive_straight(self, angles: Optional[Dict[str, float]], why: str = "") -> Tuple[bool, str]:
        """Straight, without the guard; ValidateMove stands in for the hall (what would happen)."""
        if angles is None:
            self._lose(self.settings.refusal_charge_s)
            return False, f"no angles: {why}"
        try:
            v = self.client.validate_move(self.pose, angles)
        except tasguard.GuardError as err:  # outside the software limits: the control system refuses
            self._lose(self.settings.refusal_charge_s)
            return False, f"refused by the control system: {err}"
        if v.safe:
            self._moved((dict(self.pose), dict(angles)), v.duration_s)
            return True, ""
        hit = v.contact.time_s if v.contact is not None else 0.0
        self.run.collisions += 1
        self._lose(2.0 * hit + self.settings.collision_charge_s)
        return False, f"the straight move collides: {v.reason}"

    def _lose(self, seconds: float) -> None:
        self.run.lost_time_s += seconds
        self.run.experiment_time_s += seconds

    def _moved(self, waypoints, seconds: float) -> None:
        self.run.paths.append(tuple(dict(w) for w in waypoints))
        self.run.travel_time_s += seconds
        self.run.experiment_time_s += seconds
        self.pose = dict(waypoints[-1])

    def count(self, rng: np.random.Generator, x: np.ndarray) -> None:
        n = self.settings.model.counts(rng, x, self.settings.counting_time_s)
        self.run.experiment_time_s += self.settings.counting_time_s
        self.run.points.append(np.array(x, dtype=float))
        self.run.counts.append(n)
        self.run.times.append(self.run.experiment_time_s)

    def place_obstacle(self) -> None:
        """The obstacle arrives once the clock passes its time, when it does not stand on the
        instrument (a crane waits for the arm to be clear)."""
        s = self.settings
        if s.obstacle is None or self.run.obstacle_placed_s is not None or self.run.experiment_time_s < s.obstacle_at_s:
            return
        dry = self.client.update_obstacles(add=[s.obstacle], validate_only=True, probe_poses=[self.pose])
        if dry.newly_blocked:
            return
        self.client.update_obstacles(add=[s.obstacle])
        self.run.obstacle_placed_s = self.run.experiment_time_s


# --- the GP (gpCAM's log-GP: intensities are positive and span decades) -----------------------
def observations(points, counts, settings: Settings) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, rate (counts+1)/t (positive, for the log-GP) and its Poisson variance (counts+1)/t^2."""
    t = settings.counting_time_s
    c = np.asarray(counts, dtype=float) + 1.0
    return np.asarray(points), c / t, c / t ** 2


def hyperparameter_bounds(space: HkleSpace) -> np.ndarray:
    span = space.bounds[:, 1] - space.bounds[:, 0]
    return np.array([[0.05, 20.0], [0.02, span[0]], [0.05, span[1]]])


def new_gp(points, counts, settings: Settings, cost=None):
    import gpcam

    x, y, v = observations(points, counts, settings)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gpcam.LogGPOptimizer(x, y, noise_variances=v, cost_function=cost,
                                    init_hyperparameters=np.array([1.0, 0.2, 0.5]))


def train(gp, settings: Settings, seed: int) -> None:
    np.random.seed(seed)  # gpCAM's local training draws its restarts from numpy's global generator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gp.train(hyperparameter_bounds=hyperparameter_bounds(settings.space), method="local", n_restarts=2,
                 max_iter=settings.train_iter)


def intensity_std(x, gpo) -> np.ndarray:
    """Acquisition: the posterior standard deviation of the intensity (not of its log), as in
    log-GP active learning for TAS: the agent looks where the signal is uncertain."""
    return np.asarray(gpo.evaluate_posterior(x)["std"]).reshape(-1)


def error_at(run: Run, settings: Settings, test: np.ndarray, seed: int, until_s: float = float("inf")) -> float:
    """The weighted error (dispersion_models.weighted_error) of a log-GP fitted to the points
    counted by ``until_s`` of experiment time, on the ``test`` points."""
    n = int(np.searchsorted(np.asarray(run.times), until_s, side="right"))
    if n < 2:
        return float("nan")
    gp = new_gp(run.points[:n], run.counts[:n], settings)
    train(gp, settings, seed)
    mean = np.asarray(gp.evaluate_posterior(test)["mean"]).reshape(-1)
    if n == len(run.points):
        run.gp = gp
    return weighted_error(mean, settings.model.rate(test))


# --- the agents -------------------------------------------------------------------------------
def start(client, tas: SimulatedTAS, settings: Settings, seed: int, rng) -> None:
    """The same seeded first points for every agent: each drawn from the candidates the guard can
    reach from where the instrument stands, and driven to as costed."""
    pick = np.random.default_rng(seed)
    for _ in range(settings.initial_points):
        evs = client.evaluate_targets(tas.pose, settings.space.hkles(settings.candidates), plan_paths=True)
        ok = np.flatnonzero([costed_reachable(e) for e in evs])
        i = int(ok[pick.integers(len(ok))])
        if tas.drive_guarded(evs[i])[0]:
            tas.count(rng, settings.candidates[i])


def agent_name(cost: str, guarded: bool) -> str:
    return f"{cost}-cost{'+guard' if guarded else ''}"


def run_agent(client, settings: Settings, seed: int, cost: str, guarded: bool, straight: Optional[StraightLineCost]
              = None, name: Optional[str] = None) -> Run:
    """gpCAM (log-GP, acquisition = posterior standard deviation of the intensity) with ``cost``
    ("none", "straight", "guard") as its cost function, with or without the guard."""
    if cost not in COSTS:
        raise ValueError(f"cost: one of {COSTS}, got {cost!r}")
    run = Run(name or agent_name(cost, guarded))
    rng = np.random.default_rng(seed + 1)
    tas = SimulatedTAS(client, settings, run)
    guard_cost = GuardCost(client, settings.space, counting_time_s=settings.counting_time_s)
    if cost == "straight" and straight is None:
        straight = StraightLineCost.from_guard(client, settings.space, settings.candidates, settings.counting_time_s)
    gp_cost = {"none": None, "straight": straight, "guard": guard_cost}[cost]
    start(client, tas, settings, seed, rng)
    gp = new_gp(run.points, run.counts, settings, gp_cost)
    train(gp, settings, seed)
    left = [np.array(c) for c in settings.candidates]
    try:
        while len(run.points) < settings.steps and left:
            tas.place_obstacle()
            here = run.points[-1]
            for c in (guard_cost, straight):
                if c is not None:
                    c.place(here, tas.pose)
            position = None if gp_cost is None else here
            if guarded:
                ok, x, ev = _ask_guarded(gp, guard_cost, gp_cost, settings, here, position)
                if not ok:
                    break
                if run.experiment_time_s + guard_cost.seconds([ev])[0] > settings.budget_s:
                    break
                moved, reason = tas.drive_guarded(ev)
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    res = gp.ask(left, position=position, acquisition_function=intensity_std, n=1, vectorized=True)
                x = np.asarray(res["x"], dtype=float).reshape(-1, 2)[0]
                angles = straight.angles(x) if straight is not None else _angles(client, settings.space, x)
                if run.experiment_time_s + settings.counting_time_s > settings.budget_s:
                    break
                moved, reason = tas.drive_straight(angles, "the daemon's ComputeAngles refused it")
                if not moved:
                    left = [c for c in left if not np.array_equal(c, x)]
            if not moved:
                run.refused.append((x, reason))
                continue
            tas.count(rng, x)
            px, py, pv = observations(run.points[-1:], run.counts[-1:], settings)
            gp.tell(px, py, noise_variances=pv)
            if len(run.points) % settings.train_every == 0:
                train(gp, settings, seed + len(run.points))
    finally:
        if run.obstacle_placed_s is not None:
            client.update_obstacles(remove=[settings.obstacle["name"]])
    return run


def _ask_guarded(gp, guard_cost: GuardCost, gp_cost, settings: Settings, here, position):
    """One ask over the reachable candidates: ask_reachable with the guard's cost, else the same
    filter with gpCAM's own cost (or none)."""
    if gp_cost is guard_cost:
        prop = ask_reachable(gp, guard_cost, settings.candidates, position=here, acquisition_function=intensity_std)
        return prop.found, prop.x, prop.evaluation
    evs = guard_cost.evaluate(here, settings.candidates)
    keep = [i for i, e in enumerate(evs) if costed_reachable(e)]
    if not keep:
        return False, None, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = gp.ask([settings.candidates[i] for i in keep], position=position, acquisition_function=intensity_std,
                     n=1, vectorized=True)
    x = np.asarray(res["x"], dtype=float).reshape(-1, 2)[0]
    i = next(i for i in keep if np.array_equal(settings.candidates[i], x))
    return True, x, evs[i]


def _angles(client, space: HkleSpace, x) -> Optional[Dict[str, float]]:
    try:
        return client.compute_angles(hkle=space.hkle(x)).angles
    except tasguard.GuardError:
        return None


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
    """A plain grid scan of about ``n_points`` points, driven as costed; points the guard finds
    unreachable are skipped (and counted)."""
    run = Run("grid")
    rng = np.random.default_rng(seed + 1)
    tas = SimulatedTAS(client, settings, run)
    for x in grid_points(settings, n_points):
        goal = client.evaluate_targets(tas.pose, [settings.space.hkle(x)], plan_paths=True)[0]
        if not costed_reachable(goal):
            run.refused.append((x, goal.reason))
            continue
        if run.experiment_time_s + GuardCost(client, settings.space).seconds([goal])[0] \
                + settings.counting_time_s > settings.budget_s:
            break
        ok, reason = tas.drive_guarded(goal)
        if not ok:
            run.refused.append((x, reason))
            continue
        tas.count(rng, x)
    return run
