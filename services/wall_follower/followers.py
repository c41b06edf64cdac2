"""The wall followers by name, as `controller` in wall_follower.yaml names them, each inside the
supervisor that gets the car out when it is stuck. A follower is one module (a class with the
`WallFollower` interface of plan.py, built from the parameters and the car) and one line here,
with its tuning model (runtime/params) if it has one: wall_follower.yaml's section of its name."""
from __future__ import annotations

from typing import Callable

from runtime.params import CarParams, PursuitParams, WallFollowerParams
from runtime.registry import Registry
from services.wall_follower.controller import SeedPD
from services.wall_follower.plan import WallFollower
from services.wall_follower.pursuit import Pursuit
from services.wall_follower.recovery import Recovering

FOLLOWERS: Registry[Callable[[WallFollowerParams, CarParams], WallFollower]] = Registry(WallFollowerParams)
FOLLOWERS.register("seed", SeedPD)  # the seed's gains, kp, kd, ki, are wall_follower.yaml's own
FOLLOWERS.register("pursuit", Pursuit, PursuitParams)


def make_follower(params: WallFollowerParams, car: CarParams) -> Recovering:
    """A fresh wall follower of the kind `params.controller` names; ParamError for an unregistered one."""
    inner = FOLLOWERS.factory(params.controller)(params, car)
    return Recovering(inner, params.recovery, car)
