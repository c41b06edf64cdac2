"""A wall follower of your own: the steering law is `drive()` below; wire.py puts it on the bus.

    RACECAR_CONNECT=tcp/127.0.0.1:7447 python follower.py    # on a running stack without its own follower
    racecar grade --follower-cmd "python follower.py"         # graded: the grader starts it for every case
    python -m pytest test_follower.py                         # the law's unit test

It starts as the seed report's PD law (steer by the distance error and the wall's direction, at a
constant speed), on perception's robust wall fit (a cone beside the wall does not bend it), with one
addition: turn away from the followed wall when a wall across the path is close (a corner). It leaves a
cone or a post ahead to the safety controller. Change `drive()` (and `PARAMS`, `check()`)
as you like; keep the function's signature.

An estimate is a `perception/wall` message as JSON (WallEstimate, schemas/json/ in the racecar
repository); the fields used here:

    estimate["left_robust"], estimate["right_robust"]   the robust fit of each side wall, or None:
        ["distance"]                        perpendicular distance from the LiDAR, m
        ["angle"]                           the wall's direction relative to the car's heading, rad, left positive
                                            (laser frame: x ahead, y left)
    estimate["free_ahead"]                the free length of the car-wide lane straight ahead, m, or None
    estimate["front"]                     the wall ahead (a robust line fit), or None:
        ["along_min"], ["along_max"]        its extent along the line, m (a cone's is a few centimetres)
"""
from __future__ import annotations

import math

import wire

# The parameters a run may set (wall_follower/params: `racecar grade` sends each case's side, velocity and
# desired distance). The defaults are the stack's wall_follower.yaml, the MIT lab's own defaults.
PARAMS = {
    "side": -1,               # +1 follow the left wall, -1 the right
    "velocity": 1.0,          # m/s
    "desired_distance": 1.0,  # m from the wall
    "kp": 1.0,                # the seed's gain on the distance error
    "kd": 0.5,                # the seed's gain on the wall's slope; here on its direction (slope = tan(angle))
}
MAX_STEERING = 0.34  # rad, the car's (car.yaml max_steering_angle)
TURN_RADIUS = 0.92  # m, the car's tightest turn: wheelbase / tan(MAX_STEERING) = 0.325 / tan(0.34)
REACTION_S = 0.1  # s of driving between seeing a wall ahead and the wheels answering (a few scans at 40 Hz)
MIN_WALL_LENGTH = 0.6  # m, a shorter thing ahead (a cone, a post) is no corner (the stack's wall_follower.yaml)


def drive(estimate: dict, params: dict) -> tuple[float, float]:
    """(speed in m/s, steering angle in rad, left positive) for one wall estimate."""
    side, speed, desired = params["side"], params["velocity"], params["desired_distance"]
    wall = estimate.get("left_robust" if side > 0 else "right_robust")
    free, front = estimate.get("free_ahead"), estimate.get("front")
    # A wall across the path (a corner): turn away from the followed wall, early enough to end the turn
    # at the desired distance from the wall ahead.
    if (free is not None and free < desired + TURN_RADIUS + speed * REACTION_S
            and front is not None and front["along_max"] - front["along_min"] >= MIN_WALL_LENGTH):
        return speed, -side * MAX_STEERING
    if wall is None:  # nothing to follow: hold the wheel straight, keep going
        return speed, 0.0
    error = desired - wall["distance"]  # > 0: too close
    steering = -side * params["kp"] * error + params["kd"] * wall["angle"]
    return speed, max(-MAX_STEERING, min(MAX_STEERING, steering))


def check(params: dict) -> str | None:
    """What is wrong with a set of parameters, in one line, or None."""
    for name in ("kp", "kd"):
        value = params[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{name}: a number, not {value!r}"
    return wire.check(params)  # side, velocity, desired_distance


if __name__ == "__main__":
    raise SystemExit(wire.run(drive, PARAMS, check))
