"""The car's footprint swept along a steering arc, and how far it goes before it touches a point.
The predictive safety controller stops the car on it (services/safety/predictive.py) and perception
gives the wall follower the same figure per steering (services/perception/path_clearance.py), so the
follower plans its speed on the geometry the safety controller judges, from one implementation."""
from __future__ import annotations

import math

import numba
import numpy as np

from runtime.params import CarParams

FOOTPRINT_PAD_M = 0.0  # the footprint is the car's own: the margins are in the stopping model (runtime/stopping.py)
# Slack on the footprint's reach when points are pruned by the path's bounding box: far above the
# rounding of the frame change (about 1e-15 m), far below anything physical, so no point the
# footprint test would find inside is ever pruned.
PRUNE_SLACK_M = 1e-6


def arc_path(curvature: float, car: CarParams, max_distance: float, step: float,
             target_curvature: float | None = None, speed: float = 0.0) -> tuple[np.ndarray, ...]:
    """Arc lengths s (every `step` m up to `max_distance`) and the rear axle's poses (x, y, yaw) there,
    from the origin: the path starts with `curvature` and, if `target_curvature` is given, the steering
    turns toward it at the servo's rate, as it will: the command is already on its way."""
    s = np.arange(0.0, max_distance + step, step)
    if target_curvature is None or speed <= 0.0:
        kappa = np.full_like(s, curvature)
    else:
        delta0, delta1 = math.atan(curvature * car.wheelbase), math.atan(target_curvature * car.wheelbase)
        turned = car.max_steering_rate * (s / speed)  # how far the servo can have turned by then
        delta = delta0 + np.clip(delta1 - delta0, -turned, turned)
        kappa = np.tan(delta) / car.wheelbase
    yaw = np.concatenate([[0.0], np.cumsum(kappa[:-1] * step)])
    px = np.concatenate([[0.0], np.cumsum(np.cos(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    py = np.concatenate([[0.0], np.cumsum(np.sin(yaw[:-1] + kappa[:-1] * step / 2) * step)])
    return s, px, py, yaw


@numba.njit(cache=True, nogil=True)
def first_contact(px, py, yaw, x, y, back, front, half):  # pragma: no cover
    """Index of the first pose (in order) whose footprint [back, front] x [-half, half] holds one of the
    points (x, y), in the poses' frame; -1 if none does. Poses after the first contact cannot change
    the answer, so the search stops there."""
    for i in range(px.shape[0]):
        c, s = math.cos(-yaw[i]), math.sin(-yaw[i])
        for j in range(x.shape[0]):
            dx, dy = x[j] - px[i], y[j] - py[i]
            bx, by = c * dx - s * dy, s * dx + c * dy
            if back <= bx <= front and abs(by) <= half:
                return i
    return -1


def swept_contact(points: np.ndarray, curvature: float, car: CarParams, max_distance: float,
                  step: float, target_curvature: float | None = None, speed: float = 0.0) -> float | None:
    """Arc length (rear axle) at which the footprint, driven forward along `arc_path`, first touches one
    of `points` (rear-axle frame, x forward); None if not within `max_distance`."""
    if len(points) == 0:
        return None
    back, front, half = -car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2 + FOOTPRINT_PAD_M
    # Only points the sweep can reach: within max_distance plus the car's reach.
    reach = max_distance + math.hypot(front, half)
    near = points[np.hypot(points[:, 0], points[:, 1]) <= reach]
    if len(near) == 0:
        return None
    s, px, py, yaw = arc_path(curvature, car, max_distance, step, target_curvature, speed)
    # A point inside the footprint at a pose is no farther from that pose's rear axle than the
    # footprint's farthest corner, so no farther than that from the path's bounding box: only such
    # points are tested against the poses (the walls beside a straight path are not), which changes
    # no result.
    corner = math.hypot(max(front, -back), half) + PRUNE_SLACK_M
    nx, ny = near[:, 0], near[:, 1]
    near = near[(nx >= px.min() - corner) & (nx <= px.max() + corner)
                & (ny >= py.min() - corner) & (ny <= py.max() + corner)]
    if len(near) == 0:
        return None
    hit = first_contact(px, py, yaw, np.ascontiguousarray(near[:, 0]), np.ascontiguousarray(near[:, 1]),
                        back, front, half)
    return float(s[hit]) if hit >= 0 else None

