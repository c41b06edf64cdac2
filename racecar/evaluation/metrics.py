"""Run metrics computed from the sim's ground truth (pure)."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from schemas import VehicleState

CORRIDOR_MAX_WIDTH_M = 3.0  # a sample is in a corridor when the true left + right distances are within this
STUCK_WINDOW_S = 5.0  # no progress for more than 5 s is stuck (the buildings suite's bound)
PROGRESS_M = 0.1  # odometry over the window that counts as progress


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


def wall_error_series(states: list[VehicleState], side: int, desired_distance: float,
                      after_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(stamps, errors): the true distance to the followed wall minus the
    desired distance, per ground-truth sample from `after_s` on (paused
    samples and samples with no wall in range skipped)."""
    pairs = [(s.stamp, s.wall_distance(side)) for s in states if s.stamp >= after_s and not s.paused]
    pairs = [(t, d - desired_distance) for t, d in pairs if d is not None]
    stamps = np.array([t for t, _ in pairs], dtype=float)
    return stamps, np.array([e for _, e in pairs], dtype=float)


def wall_errors(states: list[VehicleState], side: int, desired_distance: float, after_s: float = 0.0) -> np.ndarray:
    return wall_error_series(states, side, desired_distance, after_s)[1]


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


def scenario_metrics(states: list[VehicleState], side: int, desired_distance: float,
                     end: tuple[float, float, float] | None, realtime_factor: float | None,
                     late_commands: int | None) -> dict:
    """The metrics of a scenario run (docs/experiments/scenarios.md)."""
    errors = wall_errors(states, side, desired_distance)
    mit = [abs(v - desired_distance) for v in (s.mit_mean_abs_y(side) for s in states if not s.paused)
           if v is not None]
    clearances = [s.obstacle_clearance for s in states if s.obstacle_clearance is not None]
    last = states[-1] if states else None
    return {
        "reached_end": end is not None and any(reached(s, end) for s in states),
        "collided": any(s.collided for s in states),
        "time_s": round(last.stamp, 3) if last else 0.0,
        "distance_m": round(last.distance_driven, 3) if last else 0.0,
        "mean_abs_error_m": _round(np.abs(errors).mean()) if errors.size else None,
        "max_abs_error_m": _round(np.abs(errors).max()) if errors.size else None,
        "mit_loss_m": _round(np.mean(mit)) if mit else None,
        "min_obstacle_clearance_m": _round(min(clearances)) if clearances else None,
        "stopped": bool(last is not None and abs(last.speed) < STOPPED_SPEED and not last.collided),
        "realtime_factor": round(realtime_factor, 3) if realtime_factor is not None else None,
        "late_commands": late_commands,
    }


STOPPED_SPEED = 1e-6  # m/s: at rest


def reached(state: VehicleState, end: tuple[float, float, float]) -> bool:
    return (state.x - end[0]) ** 2 + (state.y - end[1]) ** 2 <= end[2] ** 2


def _round(value: float) -> float:
    return round(float(value), 4)


def settle_time(stamps: np.ndarray, errors: np.ndarray, band: float, hold_s: float = 1.0) -> float | None:
    """The first time from which |error| stays within `band` for `hold_s`
    (or to the end of the run, if shorter); None if it never does."""
    inside = np.abs(errors) <= band
    for i in np.flatnonzero(inside):
        window = (stamps >= stamps[i]) & (stamps <= stamps[i] + hold_s)
        if inside[window].all():
            return round(float(stamps[i]), 3)
    return None


def corridor_errors(states: list[VehicleState], side: int, desired: float) -> np.ndarray:
    """|error| per corridor sample: the true distance to the followed wall minus
    what the corridor allows (the desired distance, or half the corridor where it
    is narrower than twice that)."""
    errors = []
    for s in states:
        left, right = s.wall_distance_left, s.wall_distance_right
        if left is None or right is None or left + right > CORRIDOR_MAX_WIDTH_M:
            continue
        target = min(desired, (left + right) / 2)
        errors.append(abs((left if side > 0 else right) - target))
    return np.array(errors)


def stuck_time(states: list[VehicleState]) -> float:
    """Sim seconds during which the car had covered less than PROGRESS_M in the last STUCK_WINDOW_S."""
    if len(states) < 2:
        return 0.0
    t = np.array([s.stamp for s in states])
    odometer = np.array([s.distance_driven for s in states])
    watched = t >= t[0] + STUCK_WINDOW_S
    before = np.interp(t[watched] - STUCK_WINDOW_S, t, odometer)
    stuck = odometer[watched] - before < PROGRESS_M
    dt = np.diff(t, prepend=t[0])[watched]
    return round(float(dt[stuck].sum()), 3)


LAP_RADIUS_M = 1.0  # back within this of the start is a lap done: the width of a lane either side of the car
LAP_MIN_DISTANCE_M = 10.0  # m driven before a return counts as a lap: longer than any start's own surroundings


def mean_speed(states: list[VehicleState]) -> float | None:
    """Distance driven over sim time, m/s, from the first state to the last (the stops included)."""
    if len(states) < 2 or states[-1].stamp <= states[0].stamp:
        return None
    return _round((states[-1].distance_driven - states[0].distance_driven) / (states[-1].stamp - states[0].stamp))


def lap_time(states: list[VehicleState]) -> float | None:
    """Sim seconds from the first state to the car's first return within LAP_RADIUS_M of where it started,
    after at least LAP_MIN_DISTANCE_M driven; None if it never came round."""
    if not states:
        return None
    first = states[0]
    start = (first.x, first.y, LAP_RADIUS_M)
    for s in states:
        if s.distance_driven - first.distance_driven >= LAP_MIN_DISTANCE_M and reached(s, start):
            return _round(s.stamp - first.stamp)
    return None


def time_to_end(states: list[VehicleState], end: tuple[float, float, float] | None) -> float | None:
    """Sim seconds from the first state to the first in the end zone; None with no zone or never reached."""
    if end is None or not states:
        return None
    return next((_round(s.stamp - states[0].stamp) for s in states if reached(s, end)), None)
