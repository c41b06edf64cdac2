"""The wall followers by name, as `controller` in wall_follower.yaml names them,
each inside the supervisor that gets the car out when it is stuck."""
from __future__ import annotations

from runtime.params import CarParams, WallFollowerParams
from services.wall_follower.controller import SeedPD
from services.wall_follower.plan import WallFollower
from services.wall_follower.pursuit import Pursuit
from services.wall_follower.recovery import Recovering

FOLLOWERS: dict[str, type] = {"seed": SeedPD, "pursuit": Pursuit}


def make_follower(params: WallFollowerParams, car: CarParams) -> Recovering:
    """A fresh wall follower of the kind `params.controller` names."""
    inner: WallFollower = FOLLOWERS[params.controller](params, car)
    return Recovering(inner, params.recovery, car)
