"""Run-time parameter changes (wall_follower/params), as `ros2 param set` does them."""
from __future__ import annotations

from runtime.params import WallFollowerParams, revised
from schemas import FollowerParamsUpdate


def updated(params: WallFollowerParams, update: FollowerParamsUpdate) -> WallFollowerParams:
    """`params` with the fields of `update` applied; ValueError (a ParamError) naming the field if the
    result is invalid. The typed form of a `<service>/params/set` revision."""
    return revised(params, update.model_dump(exclude_none=True))
