"""Run-time parameter changes (wall_follower/params), as `ros2 param set` does them."""
from __future__ import annotations

from runtime.params import WallFollowerParams, revised
from schemas import FollowerParamsUpdate


def updated(params: WallFollowerParams, update: FollowerParamsUpdate) -> WallFollowerParams:
    """`params` with the names of `update` (nested or dotted) applied; ValueError (a ParamError)
    naming the name if it is unknown or the result is invalid: each section validated by its
    follower's tuning model. The typed form of a `<service>/params/set` revision."""
    return revised(params, update.values)
