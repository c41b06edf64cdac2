"""The wall followers by name, as `controller` in wall_follower.yaml names them."""
from __future__ import annotations

from runtime.params import CarParams, WallFollowerParams
from services.wall_follower.controller import SeedPD
from services.wall_follower.plan import WallFollower
from services.wall_follower.pursuit import Pursuit

FOLLOWERS: dict[str, type] = {"seed": SeedPD, "pursuit": Pursuit}


def make_follower(params: WallFollowerParams, car: CarParams) -> WallFollower:
    """A fresh wall follower of the kind `params.controller` names."""
    return FOLLOWERS[params.controller](params, car)
