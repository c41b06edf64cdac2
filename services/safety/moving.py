"""Returns that move (another car), for the predictive stop (services/safety/predictive.py), which
otherwise takes the world as static: which LiDAR returns belong to something moving, how fast, and
where it can be until it has stopped (how, and why: docs/services/safety.md)."""
from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.spatial import cKDTree

from runtime.frames import arc_pose, to_frame
from runtime.params import CarParams, PredictiveParams

TRIM_PASSES = 2  # alignment fits: on every match, then on the matches the first fit explains
MIN_OBJECT_POINTS = 3  # fewer returns than this are a speck (a mixed pixel), not an object
TIME_SLACK_S = 1e-6  # stamps are sim seconds to the nanosecond: a scan a baseline ago is one, not two
STATIC_FRACTION = 0.5  # an object most of whose returns lie on earlier returns of something else has not moved
MIN_ALIGNMENT_PAIRS = 20  # fewer matched points than this: no alignment (too few to fit the rotation on)


def _align(previous: np.ndarray, current: np.ndarray, tolerance: float) -> float:
    """The small rotation about the car (theta) that best carries `previous` onto `current` (pairs,
    least squares), fitted on the pairs it explains to within `tolerance`. Only the rotation: what a
    slipping car's odometry gets wrong is its yaw rate; its speed it knows, and a translation fitted
    here would be fitted to the other car in a corridor, whose walls say nothing along it."""
    keep = np.ones(len(previous), dtype=bool)
    theta = 0.0
    for _ in range(TRIM_PASSES):
        if keep.sum() < MIN_ALIGNMENT_PAIRS:
            break
        p, q = previous[keep], current[keep]
        # Linearised about theta = 0: q - p = theta * (-p_y, p_x).
        lever = np.column_stack([-p[:, 1], p[:, 0]]).reshape(-1)
        theta = float(lever @ (q - p).reshape(-1) / (lever @ lever))
        moved = previous + theta * np.column_stack([-previous[:, 1], previous[:, 0]])
        keep = np.hypot(*(current - moved).T) <= tolerance
    return theta


def objects(points: np.ndarray, gap: float, max_extent: float) -> list[tuple[np.ndarray, float]]:
    """(indices, extent across) of each cluster of `points` (scan order) no larger than `max_extent`:
    a cluster breaks where two neighbouring returns are more than `gap` apart."""
    if len(points) == 0:
        return []
    breaks = np.flatnonzero(np.hypot(*np.diff(points, axis=0).T) > gap) + 1
    found = []
    for idx in np.split(np.arange(len(points)), breaks):
        extent = math.hypot(*np.ptp(points[idx], axis=0))
        if len(idx) >= MIN_OBJECT_POINTS and extent <= max_extent:
            found.append((idx, extent))
    return found


def observable(cluster: np.ndarray, shift: np.ndarray, thickness: float) -> np.ndarray:
    """The part of an object's `shift` its returns can show: all of it for an object with breadth (a
    car's corner, two faces); for a line of returns (one face, or a fragment of a wall at a grazing
    angle, its beams thinned by dropouts) only the part across the line, for a line's returns slide
    along it as the beams sweep over it, moving or not (the aperture problem)."""
    centred = cluster - cluster.mean(axis=0)
    values, vectors = np.linalg.eigh(centred.T @ centred / len(cluster))  # ascending
    if math.sqrt(max(values[0], 0.0)) >= thickness:
        return shift
    across = vectors[:, 0]
    return across * float(across @ shift)


def free_ends(idx: np.ndarray, ranges: np.ndarray, gap: float) -> bool:
    """Whether the object of returns `idx` (consecutive, in scan order) ends where it ends: the next
    return past each end (past any beams lost on the way: a background wall at a grazing angle) is
    farther by more than `gap`, the background beside the object. A line of returns whose ends are not
    cut by a nearer thing or the scan's edge shows its motion along it too; a wall's fragment ends
    where the wall goes on, nearer at one of its ends."""
    for end, beside in ((idx[0], idx[0] - 1), (idx[-1], idx[-1] + 1)):
        if not 0 <= beside < len(ranges) or ranges[beside] <= ranges[end] + gap:
            return False
    return True


def along_line(line: np.ndarray, along: np.ndarray) -> np.ndarray:
    """The part of a free-ended line's shift `along` it that is motion, not where its ends fell
    between beams: its ends are known to a beam's spacing on it (the median step between its
    returns), so its centroid's shift along it is less that."""
    quantum = float(np.median(np.hypot(*np.diff(line, axis=0).T)))
    length = math.hypot(*along)
    return along * (max(0.0, length - quantum) / length) if length > 0.0 else along


class MovingReturns:
    """Returns that move, tracked from scan to scan: each point's ground velocity (`velocities`), and
    the places a moving one can be until it has stopped, for the swept footprint to keep off (`reach`)."""

    def __init__(self, params: PredictiveParams, car: CarParams, scan_period: float, stale_timeout: float) -> None:
        """`stale_timeout`: a longer gap between two scans (the fail-safe's: the car is being stopped)
        forgets what was seen moving."""
        self.params, self.car, self.scan_period, self.stale_timeout = params, car, scan_period, stale_timeout
        # The recent scans' points, each carried into the frame of the latest scan, with their stamps.
        self.history: deque[tuple[float, np.ndarray]] = deque()
        self.last: tuple[float, float, float] | None = None  # (stamp, speed, curvature) of the latest scan

    def reset(self) -> None:
        """Forget the scans seen so far: the car's motion since is unknown (a gap, time going back)."""
        self.history.clear()
        self.last = None

    def _carry(self, stamp: float, latest: tuple[float, float, float]) -> None:
        """Carry the history into the frame of `stamp` by the car's own motion since the latest scan
        (dead reckoning at that scan's speed and curvature, `latest`: its stamp, speed and curvature);
        forget what is older than the baseline."""
        last_stamp, speed, curvature = latest
        ox, oy, oyaw = arc_pose(curvature, speed * (stamp - last_stamp))  # this frame's pose in the last one
        self.history = deque((t, np.column_stack(to_frame(q[:, 0], q[:, 1], ox, oy, oyaw)))
                             for t, q in self.history if stamp - t <= self.params.moving_baseline + TIME_SLACK_S)

    def velocities(self, stamp: float, points: np.ndarray, speed: float, curvature: float) -> np.ndarray:
        """(N, 2): each point's ground velocity in the car's frame at `stamp`, from its displacement
        since the scan `moving_baseline` ago (zero where unknown: too little history, after a gap, a
        point with no earlier point near enough)."""
        p = self.params
        finite = np.isfinite(points).all(axis=1)  # a ROS scan's inf (no return) is nowhere
        velocity = np.zeros_like(points)
        if not finite.all():
            velocity[finite] = self.velocities(stamp, points[finite], speed, curvature)
            return velocity
        if self.last is not None and not 0.0 < stamp - self.last[0] <= self.stale_timeout:
            self.reset()  # a gap (or time going back: a replay restarted): the car's motion is unknown
        if self.last is not None:
            self._carry(stamp, self.last)
        self.last = (stamp, speed, curvature)
        then = self.history[0] if self.history else None
        self.history.append((stamp, points))
        if then is None or len(points) == 0 or len(then[1]) == 0:
            return velocity
        age = stamp - then[0]
        if age < p.moving_baseline - TIME_SLACK_S:
            return velocity  # not yet a baseline's worth of history: the noise would be the velocity
        carried = then[1]
        gate = p.moving_max_speed * age
        dist, idx = cKDTree(carried).query(points, distance_upper_bound=gate)
        matched = np.isfinite(dist)
        if matched.sum() >= MIN_ALIGNMENT_PAIRS:
            theta = _align(carried[idx[matched]], points[matched], p.moving_min_speed * age)
            if abs(theta) <= p.moving_max_speed * age / self.car.wheelbase:  # a correction, not a jump
                carried = carried + theta * np.column_stack([-carried[:, 1], carried[:, 0]])
        earlier = objects(carried, p.moving_cluster_gap, p.moving_max_extent)
        if not earlier:
            return velocity
        then_c = np.array([carried[i].mean(axis=0) for i, _ in earlier])
        then_e = np.array([extent for _, extent in earlier])
        ranges = np.hypot(points[:, 0] - self.car.lidar_x, points[:, 1])
        tree = cKDTree(carried)
        found = objects(points, p.moving_cluster_gap, p.moving_max_extent)
        now_c = np.array([points[i].mean(axis=0) for i, _ in found]) if found else np.zeros((0, 2))
        for n, (idx, extent) in enumerate(found):
            centroid = now_c[n]
            k = int(np.argmin(np.hypot(*(then_c - centroid).T)))
            shift = centroid - then_c[k]
            if int(np.argmin(np.hypot(*(now_c - then_c[k]).T))) != n:
                continue  # not each other's nearest: the earlier object is another one's, this one is new
            if self._was_here(tree, points[idx], earlier[k][0], p.moving_static_tolerance):
                continue  # returns of a baseline ago lie where it is, and not the object matched: it is still
            if math.hypot(*shift) <= gate and abs(extent - then_e[k]) <= p.moving_extent_change:
                across = observable(points[idx], shift, p.moving_line_thickness)
                if free_ends(idx, ranges, p.moving_cluster_gap):
                    shift = across + along_line(points[idx], shift - across)
                else:
                    shift = across
                velocity[idx] = shift / age
        return velocity

    @staticmethod
    def _was_here(tree: cKDTree, cluster: np.ndarray, matched: np.ndarray, tolerance: float) -> bool:
        """Whether most of an object's returns have a return of a baseline ago within `tolerance` (where
        a static surface's returns fall again) that is not of the earlier object it was matched to: then it is a wall's
        piece the segmentation cut otherwise then (a dropout, a jamb), matched to another piece, not an
        object that moved. An object sliding along its own face lies on its own earlier returns, the
        matched object's, and is still judged by its ends."""
        distance, nearest = tree.query(cluster, distance_upper_bound=tolerance)
        close = np.isfinite(distance)
        if close.mean() < STATIC_FRACTION:
            return False
        return bool(np.isin(nearest[close], matched).mean() < STATIC_FRACTION)

    def reach(self, points: np.ndarray, velocity: np.ndarray, our_stop_time: float = 0.0) -> np.ndarray:
        """The static points, and for each moving one the places it can be until it has stopped, or
        for `our_stop_time` (s, ours to come to rest) at its speed (docs/services/safety.md), on a
        grid of `moving_sample_step`: the points the swept footprint must not touch."""
        p, car = self.params, self.car
        speed = np.hypot(velocity[:, 0], velocity[:, 1])
        moving = speed > p.moving_min_speed
        if not moving.any():
            return points
        mp, mv, ms = points[moving], velocity[moving], speed[moving]
        # As ours would: its delay, and a scan's travel, for it is seen a scan at a time too.
        rest = np.array([car.braking_distance(u, car.command_delay + p.latency + self.scan_period) for u in ms])
        receding = mv[:, 0] > 0.0  # along our heading: only where it would come to rest
        if p.moving_may_hold_speed:
            rest = np.where(receding, rest, np.maximum(rest, ms * our_stop_time))
        direction = mv / ms[:, None]
        steps = np.ceil(rest / p.moving_sample_step).astype(int)
        k = np.arange(int(steps.max()) + 1)
        fraction = np.minimum(k[None, :] / np.maximum(steps, 1)[:, None], 1.0)  # (moving, samples) in [0, 1]
        fraction[receding] = 1.0
        sx = mp[:, 0:1] + direction[:, 0:1] * rest[:, None] * fraction
        sy = mp[:, 1:2] + direction[:, 1:2] * rest[:, None] * fraction
        grid = np.unique(np.round(np.column_stack([sx.ravel(), sy.ravel()]) / p.moving_sample_step), axis=0)
        return np.concatenate([points[~moving], grid * p.moving_sample_step])
