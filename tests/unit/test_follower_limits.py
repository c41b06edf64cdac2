"""The follower's speeds are held to the car's (services/wall_follower/limits.py): refused whole."""
from __future__ import annotations

import pytest

from runtime.params import CarParams, ParamError, WallFollowerParams, load, load_car, revised
from services.wall_follower.limits import check_speeds

CAR = load(CarParams)
PARAMS = load(WallFollowerParams)


def test_the_packaged_speeds_are_within_every_packaged_car():
    for name in ("mit_racecar", "f1tenth"):
        assert check_speeds(PARAMS, load_car(name).car) is PARAMS


@pytest.mark.parametrize("values, named", [({"velocity": 99.0}, "velocity=99 m/s is above the car limit"),
                                           ({"velocity": -1.0}, "velocity=-1 m/s is negative"),
                                           ({"recovery": {"speed": 4.5}}, "recovery.speed=4.5 m/s is above"),
                                           ({"pursuit": {"blind_speed": 5.0}}, "pursuit.blind_speed=5 m/s")])
def test_a_speed_beyond_the_car_is_refused_naming_the_limit(values, named):
    with pytest.raises(ParamError, match=named) as refused:
        check_speeds(revised(PARAMS, values), CAR)
    assert f"a follower's speeds are 0..{CAR.max_speed:g} m/s (car max_speed)" in str(refused.value)


def test_the_car_limit_itself_is_allowed():
    assert check_speeds(revised(PARAMS, {"velocity": CAR.max_speed}), CAR).velocity == CAR.max_speed
