"""Run-time parameter changes (wall_follower/params), as `ros2 param set` does them."""
from __future__ import annotations

from pydantic import ValidationError

from runtime.params import WallFollowerParams
from schemas import FollowerParamsUpdate
from schemas.validation import first_error


def updated(params: WallFollowerParams, update: FollowerParamsUpdate) -> WallFollowerParams:
    """`params` with the fields of `update` applied; ValueError naming the field if the result is invalid."""
    values = params.model_dump()
    changes = update.model_dump(exclude_none=True)
    if "pursuit" in changes:
        values["pursuit"] = {**values["pursuit"], **changes.pop("pursuit")}
    values.update(changes)
    try:
        return WallFollowerParams.model_validate(values)
    except ValidationError as exc:
        raise ValueError(first_error(exc)) from None
