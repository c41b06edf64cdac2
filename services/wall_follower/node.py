"""The wall follower as a service: perception/wall in, drive/nav_0 and
wall_follower/status out; parameters change at run time on wall_follower/params
and take effect on the next scan."""
from __future__ import annotations

import argparse
from dataclasses import dataclass

from runtime import keys
from runtime.bus import Node
from pydantic import ValidationError

from runtime.params import CarParams, WallFollowerParams, load
from schemas import DriveCommand, FollowerParamsUpdate, FollowerStatus, ParamsReply, WallEstimate
from services.wall_follower.controller import SeedPD, Steer
from services.wall_follower.pursuit import Pursuit

DESCRIPTION = "Wall follower: steers along a wall from perception/wall, publishes drive/nav_0."


@dataclass(frozen=True)
class FollowerConfig:
    params: WallFollowerParams
    car: CarParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--controller", choices=("pursuit", "seed"), help="pursuit (ours) or seed (the report's PD)")
    parser.add_argument("--side", type=int, choices=(-1, 1), help="+1 follow the left wall, -1 the right")
    parser.add_argument("--velocity", type=float, help="m/s")
    parser.add_argument("--desired-distance", type=float, help="m from the wall")
    parser.add_argument("--params", help="parameter file (default: packaged wall_follower.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")


def configure(args: argparse.Namespace) -> FollowerConfig:
    overrides = {"controller": args.controller, "side": args.side, "velocity": args.velocity,
                 "desired_distance": args.desired_distance}
    return FollowerConfig(load(WallFollowerParams, args.params, overrides), load(CarParams, args.car_params))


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
        err = exc.errors()[0]
        raise ValueError(f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}") from None


class FollowerService:
    def __init__(self, node: Node, config: FollowerConfig) -> None:
        self.node = node
        self.car = config.car
        self.drive_pub = node.publisher(keys.DRIVE_NAV, DriveCommand)
        self.status_pub = node.publisher(keys.FOLLOWER_STATUS, FollowerStatus)
        self.configure(config.params)
        node.subscribe(keys.WALL, WallEstimate, self.on_wall)
        node.queryable(keys.FOLLOWER_PARAMS, FollowerParamsUpdate, self.on_params, self.refuse, optional=True)
        node.announce()

    def configure(self, params: WallFollowerParams) -> None:
        self.params = params
        self.seed = SeedPD(params, self.car.max_steering_angle)
        self.pursuit = Pursuit(params, params.pursuit, self.car)

    def on_wall(self, estimate: WallEstimate) -> None:
        p = self.params
        if p.controller == "seed":
            steer: Steer = self.seed.update(estimate.stamp, estimate.wall(p.side))
            mode = "seed"
            wall = estimate.wall(p.side)
        else:
            plan = self.pursuit.update(estimate.stamp, estimate)
            steer, mode = plan.steer, plan.mode
            wall = estimate.robust(p.side)
        self.drive_pub.put(DriveCommand(stamp=estimate.stamp, speed=steer.speed, steering_angle=steer.steering_angle,
                                        source="nav_0"))
        self.status_pub.put(FollowerStatus(
            stamp=estimate.stamp, controller=p.controller, side=p.side, desired_distance=p.desired_distance,
            estimated_distance=wall.distance if wall is not None else None, speed=steer.speed,
            steering_angle=steer.steering_angle, mode=mode))

    def on_params(self, update: FollowerParamsUpdate | None) -> ParamsReply:
        """Read (empty payload) or change the parameters; a change takes effect on the next scan."""
        if update is None:
            return ParamsReply(ok=True, message="current parameters", params=self.params.model_dump())
        params = updated(self.params, update)
        if params.controller != self.params.controller or params.pursuit != self.params.pursuit:
            self.configure(params)  # a new controller starts from a clean state
        else:
            self.params = self.seed.params = self.pursuit.params = params
        changed = ", ".join(f"{k}={v}" for k, v in update.model_dump(exclude_none=True).items())
        self.node.log.info("parameters changed: %s", changed)
        return ParamsReply(ok=True, message=f"changed {changed}", params=params.model_dump())

    def refuse(self, reason: str) -> ParamsReply:
        return ParamsReply(ok=False, message=reason, params=self.params.model_dump())


def run(node: Node, config: FollowerConfig) -> None:
    FollowerService(node, config)
    node.spin()
