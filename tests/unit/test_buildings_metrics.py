"""The buildings experiment's measures (racecar/experiments/buildings.py)."""
from __future__ import annotations

import pytest

from racecar.evaluation.metrics import STUCK_WINDOW_S, corridor_errors, stuck_time
from schemas import VehicleState


def state(t: float, driven: float, left: float | None = 1.0, right: float | None = 1.0) -> VehicleState:
    return VehicleState(stamp=t, x=driven, y=0.0, yaw=0.0, speed=1.0, steering_angle=0.0, collided=False,
                        distance_driven=driven, wall_distance_left=left, wall_distance_right=right)


def test_moving_is_never_stuck_and_standing_counts_after_the_window():
    moving = [state(i * 0.1, i * 0.1) for i in range(200)]
    assert stuck_time(moving) == 0.0
    standing = [state(i * 0.1, 0.0) for i in range(200)]  # 20 s at rest
    assert stuck_time(standing) == pytest.approx(20.0 - STUCK_WINDOW_S, abs=0.11)


def test_corridor_error_is_against_what_the_corridor_allows():
    wide = state(0.0, 0.0, left=1.5, right=1.2)  # 2.7 m corridor: the desired 1 m is possible
    narrow = state(0.1, 0.0, left=0.9, right=0.9)  # 1.8 m: the centre, 0.9 m, is the best
    room = state(0.2, 0.0, left=3.0, right=1.0)  # not a corridor
    errors = corridor_errors([wide, narrow, room], -1, 1.0)
    assert errors.tolist() == pytest.approx([0.2, 0.0])


def test_a_follower_parameter_file_is_in_force_under_the_experiments_own_settings(tmp_path):
    from racecar.experiments.buildings import DESIRED_M, routes, scenario

    follower = tmp_path / "wall_follower.yaml"
    follower.write_text("pursuit: {lookahead_time: 0.25}\nvelocity: 9.0\n")  # a sweep's best set, say
    route = routes(tmp_path)["loop"][0]
    params = scenario(route, "pursuit", 3.0, follower).follower
    assert params.pursuit.lookahead_time == 0.25  # the file's
    assert (params.velocity, params.side, params.desired_distance) == (3.0, route.side, DESIRED_M)  # the row's
