"""Perception's features of one scan from its one compiled call
(`kernels.scan_features`): the settings it takes, its row read back as lines
and messages, and (`fit_wall`, `fit_side`, `fit_front`) one of them at a time."""
from __future__ import annotations

import math

import numpy as np

from runtime.params import PerceptionParams
from schemas import LineFeature, Opening, WallLine
from services.perception import kernels
from services.perception.beams import Beams
from services.perception.openings import DEPTH_PERCENTILE, opening
from services.perception.robust_fit import Line, side_window
from services.perception.wall_fit import wall_line, window

K = kernels


def settings(params: PerceptionParams) -> np.ndarray:
    """The settings array `kernels.scan_features` takes, from `params`: the fits' windows, ranges and tolerances."""
    s = np.empty(K.SETTINGS)
    (s[K.S_SEED_LEFT_LO], s[K.S_SEED_LEFT_HI]), (s[K.S_SEED_RIGHT_LO], s[K.S_SEED_RIGHT_HI]) = window(1, params), \
        window(-1, params)
    (s[K.S_SIDE_LEFT_LO], s[K.S_SIDE_LEFT_HI]), (s[K.S_SIDE_RIGHT_LO], s[K.S_SIDE_RIGHT_HI]) = \
        side_window(1, params), side_window(-1, params)
    s[K.S_MAX_FIT_RANGE], s[K.S_MIN_POINTS] = params.max_fit_range, params.min_points
    s[K.S_ROBUST_MAX_RANGE], s[K.S_ROBUST_FRONT_HALF] = params.robust_max_range, params.robust_front_half_angle
    s[K.S_ROBUST_FRONT_RANGE], s[K.S_SIDE_SIN_LIMIT] = params.robust_front_range, math.sin(params.max_side_angle)
    s[K.S_INLIER_DISTANCE], s[K.S_SEGMENT_GAP] = params.inlier_distance, params.segment_gap
    s[K.S_PAIR_GAP], s[K.S_STRIDE] = params.ransac_pair_gap, params.ransac_stride
    s[K.S_OPENING_TOLERANCE], s[K.S_OPENING_STEP] = params.opening_tolerance, params.opening_step
    s[K.S_OPENING_CHECK_LENGTH], s[K.S_DEPTH_PERCENTILE] = params.opening_check_length, DEPTH_PERCENTILE
    s[K.S_FRONT_HALF], s[K.S_LANE_HALF_WIDTH] = params.front_half_angle, params.free_ahead_half_width
    return s


class Features:
    """One scan's row of features."""

    def __init__(self, beams: Beams, settings: np.ndarray) -> None:
        self.row = K.scan_features(beams.angles, beams.ranges, beams.x, beams.y, settings).tolist()

    def seed(self, side: int) -> WallLine | None:
        """The seed's least-squares wall on `side` (+1 left); None if it was not fitted."""
        at = K.F_SEED_LEFT if side > 0 else K.F_SEED_RIGHT
        ok, slope, intercept, rms, points = self.row[at:at + K.SEED_FIELDS]
        return wall_line(slope, intercept, rms, int(points)) if ok == 1.0 else None

    def line(self, at: int) -> Line | None:
        """The robust line whose fields start at index `at` of the row; None if none was fitted."""
        ok, nx, ny, c, inliers, along_min, along_max, rms = self.row[at:at + K.LINE_FIELDS]
        return Line(nx, ny, c, int(inliers), along_min, along_max, rms) if ok == 1.0 else None

    def opening(self, side: int) -> Opening | None:
        """The opening past the forward end of the robust side wall on `side` (+1 left); None if none."""
        at = (K.F_ROBUST_LEFT if side > 0 else K.F_ROBUST_RIGHT) + K.LINE_FIELDS
        seen, end, far_side, depth = self.row[at:at + K.OPENING_FIELDS]
        return opening(end, far_side, depth) if seen == 1.0 else None

    def side(self, side: int) -> tuple[Line | None, Opening | None]:
        """The robust side wall on `side` (+1 left) and the opening past its end, each None if not found."""
        return self.line(K.F_ROBUST_LEFT if side > 0 else K.F_ROBUST_RIGHT), self.opening(side)

    def front(self) -> Line | None:
        """The robust wall across the path ahead; None if none."""
        return self.line(K.F_FRONT)

    def nearest(self) -> tuple[float | None, float | None]:
        """The nearest return in the front sector and the free length of the lane ahead."""
        sector, lane = self.row[K.F_NEAREST:K.F_NEAREST + 2]
        return (None if math.isnan(sector) else sector), (None if math.isnan(lane) else lane)


def line_feature(line: Line | None, opening: Opening | None = None) -> LineFeature | None:
    """`line`, with the opening past it, as a WallEstimate carries it; None for no line."""
    if line is None:
        return None
    return LineFeature(normal=(line.nx, line.ny), distance=line.c, angle=line.angle, inliers=line.inliers,
                       along_min=line.along_min, along_max=line.along_max, rms_residual=line.rms, opening=opening)


def scan_features(angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> Features:
    """`Features` of one scan (`ranges` has NaN for invalid beams)."""
    return Features(Beams.of(angles, ranges), settings(params))


def fit_wall(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> WallLine | None:
    """The seed's least-squares wall on `side` (+1 left); None when too few beams are usable."""
    return scan_features(angles, ranges, params).seed(side)


def fit_side(angles: np.ndarray, ranges: np.ndarray, side: int, params: PerceptionParams) -> Line | None:
    """The robust side wall on `side`."""
    return scan_features(angles, ranges, params).side(side)[0]


def fit_front(angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> Line | None:
    """The robust wall ahead."""
    return scan_features(angles, ranges, params).front()
