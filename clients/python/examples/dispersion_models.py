"""Test cases for the autonomous-TAS examples and benchmark: dispersion models to measure, and the
benefit measure (an intensity-weighted error of the reconstruction).

Units: h in reciprocal lattice units along (h, 0, 0), energy transfer E in meV, count rates in
counts per second.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np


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

    def branches(self, h: np.ndarray) -> Tuple[np.ndarray, ...]:
        return (self.omega(h),)

    def rate(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        line = np.exp(-0.5 * ((x[:, 1] - self.omega(x[:, 0])) / self.sigma_mev) ** 2)
        return self.background_per_s + self.peak_per_s * line

    def counts(self, rng: np.random.Generator, x: np.ndarray, time_s: float) -> int:
        return int(rng.poisson(self.rate(x)[0] * time_s))


@dataclass(frozen=True)
class TwoBranches(SpinWave):
    """An acoustic branch (the spin wave's) and an optical branch above it,
    omega_2(h) = optical + band cos(2 pi h), weaker by ``optical_weight``."""
    optical_mev: float = 4.6
    band_mev: float = 0.5
    optical_weight: float = 0.6

    def omega2(self, h: np.ndarray) -> np.ndarray:
        return self.optical_mev + self.band_mev * np.cos(2.0 * np.pi * np.asarray(h))

    def branches(self, h: np.ndarray) -> Tuple[np.ndarray, ...]:
        return (self.omega(h), self.omega2(h))

    def rate(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        one = np.exp(-0.5 * ((x[:, 1] - self.omega(x[:, 0])) / self.sigma_mev) ** 2)
        two = np.exp(-0.5 * ((x[:, 1] - self.omega2(x[:, 0])) / self.sigma_mev) ** 2)
        return self.background_per_s + self.peak_per_s * (one + self.optical_weight * two)


@dataclass(frozen=True)
class Antiferromagnet(SpinWave):
    """Gapped antiferromagnetic magnon with minima at the zone centres h = 1, 2:
    omega(h) = sqrt(gap^2 + (velocity sin(pi h))^2), intensity rising towards the minima."""
    gap_mev: float = 1.9
    velocity_mev: float = 3.4
    sigma_mev: float = 0.3

    def omega(self, h: np.ndarray) -> np.ndarray:
        return np.sqrt(self.gap_mev ** 2 + (self.velocity_mev * np.sin(np.pi * np.asarray(h))) ** 2)

    def rate(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        w = self.omega(x[:, 0])
        line = np.exp(-0.5 * ((x[:, 1] - w) / self.sigma_mev) ** 2)
        return self.background_per_s + self.peak_per_s * (self.gap_mev / w) * line


MODELS: Dict[str, SpinWave] = {
    "spin-wave": SpinWave(),
    "two-branch": TwoBranches(),
    "antiferromagnet": Antiferromagnet(),
}


def weighted_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    """The benefit measure: the intensity-weighted relative L2 error,
    sqrt(sum w (estimate - truth)^2 / sum w truth^2) with weights w = truth (counts/s), so that
    errors where the signal is count more than errors in the background. 0 is perfect; an
    estimate of zero everywhere scores 1."""
    estimate, truth = np.asarray(estimate, dtype=float).reshape(-1), np.asarray(truth, dtype=float).reshape(-1)
    w = truth
    return float(np.sqrt(np.sum(w * (estimate - truth) ** 2) / np.sum(w * truth ** 2)))
