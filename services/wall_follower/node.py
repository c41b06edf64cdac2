"""The wall follower as a service: perception/wall in, drive/nav_0 and
wall_follower/status out; parameters change at run time on wall_follower/params
and take effect on the next scan."""
from __future__ import annotations

import argparse
from dataclasses import dataclass

from runtime import keys
from runtime.bus import Node
from runtime.param_server import ParamServer
from runtime.params import CarParams, WallFollowerParams, load
from runtime.sim_time import SimTime
from schemas import DriveCommand, FollowerParamsUpdate, FollowerStatus, MuxStatus, ParamsReply, WallEstimate
from services.wall_follower import path_kernels
from services.wall_follower.followers import FOLLOWERS, make_follower
from services.wall_follower.limits import check_speeds
from services.wall_follower.updates import updated

DESCRIPTION = "Wall follower: steers along a wall from perception/wall, publishes drive/nav_0."
TELEOP = "teleop"  # the mux input a human drives on (mux.yaml)


@dataclass(frozen=True)
class FollowerConfig:
    """The wall follower's configuration: its parameters (wall_follower.yaml), held to the car's limits, and the
    car's (car.yaml)."""

    params: WallFollowerParams
    car: CarParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The follower's own flags: the controller, side, velocity and distance over the file's, and the files."""
    parser.add_argument("--controller", choices=FOLLOWERS.names(),
                        help="the wall follower (default: wall_follower.yaml's): pursuit (ours), seed (the report's "
                             "PD) or another registered in services/wall_follower/followers.py")
    parser.add_argument("--side", type=int, choices=(-1, 1), help="+1 follow the left wall, -1 the right")
    parser.add_argument("--velocity", type=float, help="m/s")
    parser.add_argument("--desired-distance", type=float, help="m from the wall")
    parser.add_argument("--params", help="parameter file (default: packaged wall_follower.yaml)")
    parser.add_argument("--car-params", help="car parameter file (default: packaged car.yaml)")


def configure(args: argparse.Namespace) -> FollowerConfig:
    """wall_follower.yaml with the flags on top, and car.yaml, validated before the bus is touched (ParamError:
    a bad value, or a speed beyond the car's)."""
    overrides = {"controller": args.controller, "side": args.side, "velocity": args.velocity,
                 "desired_distance": args.desired_distance}
    car = load(CarParams, args.car_params)
    return FollowerConfig(check_speeds(load(WallFollowerParams, args.params, overrides), car), car)


class FollowerService:
    """The wall follower node: each WallEstimate on perception/wall to a command on drive/nav_0 and a status on
    wall_follower/status; while teleop drives (mux/status) the car is not stuck; its parameters change at run
    time (wall_follower/params, wall_follower/params/set)."""

    def __init__(self, node: Node, config: FollowerConfig) -> None:
        self.node = node
        self.car = config.car
        path_kernels.warm_up()
        self.drive_pub = node.publisher(keys.DRIVE_NAV, DriveCommand)
        self.status_pub = node.publisher(keys.FOLLOWER_STATUS, FollowerStatus)
        self.params = config.params
        self.follower = make_follower(self.params, self.car)
        self.time = SimTime()
        node.subscribe(keys.WALL, WallEstimate, self.on_wall)
        node.subscribe(keys.MUX_STATUS, MuxStatus, self.on_mux)
        self.param_server = ParamServer(node, lambda: self.params, self.put_in_force)
        node.queryable(keys.FOLLOWER_PARAMS, FollowerParamsUpdate, self.on_params, self.param_server.refuse,
                       optional=True)

    def on_wall(self, estimate: WallEstimate) -> None:
        """Plan on this estimate and publish the command, then the status; sim time going back (a new sim)
        starts the follower over."""
        if self.time.update(estimate.stamp):
            self.node.log.warning("sim time jumped back to %.3f s: a new sim, starting over", estimate.stamp)
            self.follower = make_follower(self.params, self.car)
        plan = self.follower.update(estimate)
        self.drive_pub.put(DriveCommand(stamp=estimate.stamp, speed=plan.speed, steering_angle=plan.steering_angle,
                                        source="nav_0"))
        self.status_pub.put(plan.status(self.params, estimate.stamp))

    def on_mux(self, status: MuxStatus) -> None:
        """While teleop is the mux's active input, the follower is held: not stuck, and no manoeuvre of ours."""
        if status.active == TELEOP:
            self.follower.hold(status.stamp)

    def on_params(self, update: FollowerParamsUpdate | None) -> ParamsReply:
        """Read (empty payload) or change the parameters; a change takes effect on the next scan."""
        if update is None:
            return self.param_server.get()
        self.put_in_force(updated(self.params, update))
        changed = ", ".join(f"{k}={v}" for k, v in update.values.items())
        self.node.log.info("parameters changed: %s", changed)
        return ParamsReply(ok=True, message=f"changed {changed}", params=self.params.model_dump())

    def put_in_force(self, params: WallFollowerParams) -> None:
        """New parameters, from the next scan on; ParamError (refused, nothing changed) for a speed
        beyond the car's."""
        check_speeds(params, self.car)
        if (params.controller, params.sections(), params.recovery) != (self.params.controller, self.params.sections(),
                                                                         self.params.recovery):
            self.follower = make_follower(params, self.car)  # a new controller or tuning starts from a clean state
        else:
            self.follower.params = params  # same controller: it keeps its state (integral, last command)
        self.params = params


def run(node: Node, config: FollowerConfig) -> None:
    """Serve as the wall follower until shutdown."""
    FollowerService(node, config)
    node.announce()
    node.spin()
