"""Run metrics computed from the sim's ground truth (pure)."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from schemas import VehicleState


@dataclass(frozen=True)
class RunSummary:
    sim_time_s: float
    collided: bool
    distance_m: float
    mean_abs_error_m: float | None
    max_abs_error_m: float | None
    samples: int

    def as_dict(self) -> dict:
        return asdict(self)


def wall_errors(states: list[VehicleState], side: int, desired_distance: float, after_s: float = 0.0) -> np.ndarray:
    """True distance to the followed wall minus the desired distance, per
    ground-truth sample after `after_s` (samples with no wall in range skipped)."""
    values = [s.wall_distance(side) for s in states if s.stamp >= after_s and not s.paused]
    return np.array([v - desired_distance for v in values if v is not None], dtype=float)


def summarize(states: list[VehicleState], side: int, desired_distance: float) -> RunSummary:
    errors = np.abs(wall_errors(states, side, desired_distance))
    last = states[-1] if states else None
    return RunSummary(
        sim_time_s=round(last.stamp, 3) if last else 0.0,
        collided=any(s.collided for s in states),
        distance_m=round(last.distance_driven, 3) if last else 0.0,
        mean_abs_error_m=round(float(errors.mean()), 4) if errors.size else None,
        max_abs_error_m=round(float(errors.max()), 4) if errors.size else None,
        samples=len(states),
    )
