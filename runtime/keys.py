"""Every key expression of the stack, its message type and its publisher.
Keys are relative; `Node.key()` puts the optional namespace in front, so two
cars can share one router (`car1/scan`, `car2/scan`). The documentation's key table
(docs/concepts/keys.md) is generated from this list."""
from __future__ import annotations

import re
from dataclasses import dataclass

from schemas import (
    Clock,
    DriveCommand,
    FleetStatus,
    FollowerParamsUpdate,
    FollowerStatus,
    LaserScan,
    LoopAck,
    MuxStatus,
    NodeHealth,
    Obstacle,
    ObstacleId,
    OccupancyMap,
    Odometry,
    ParamsReply,
    ParamsUpdate,
    Pose2D,
    SafetyStatus,
    SimControlReply,
    SimStatus,
    VehicleState,
    WallEstimate,
)

SCAN = "scan"
CLOCK = "clock"
SIM_STATE = "sim/state"
ODOM = "odom"
SIM_STATUS = "sim/status"
SIM_PAUSE = "sim/pause"
SIM_RESUME = "sim/resume"
SIM_RESET = "sim/reset"
SIM_OBSTACLE_ADD = "sim/obstacles/add"
SIM_OBSTACLE_REMOVE = "sim/obstacles/remove"
SIM_MAP = "sim/map"
SIM_FLEET = "sim/fleet"  # a fleet sim's only key of its own: each car's are under its name
WALL = "perception/wall"
FOLLOWER_STATUS = "wall_follower/status"
FOLLOWER_PARAMS = "wall_follower/params"
DRIVE_NAV = "drive/nav_0"
DRIVE_SAFETY = "drive/safety"
DRIVE_TELEOP = "drive/teleop"
DRIVE_OUT = "drive/out"
SAFETY_STATUS = "safety/status"
MUX_STATUS = "mux/status"
PARAMS_GET = "{service}/params/get"
PARAMS_SET = "{service}/params/set"
PARAMETERISED = ("perception", "wall_follower", "safety", "mux")  # the services whose parameters change at run time
# A ROS 2 car's own keys, never ours (services/ros2_bridge): zenoh-bridge-ros2dds's under its
# Zenoh namespace `ros2` (ros2.yaml bridge_prefix), rmw_zenoh's under their domain id (ROS 2's default 0).
ROS2_BRIDGE_KEYS = "ros2/**"
RMW_ZENOH_KEYS = "0/**"
HEALTH = "health/{service}"
ROUTER_HEALTH = "router/health"  # the router's own report: not health/router, which `racecar nodes` lists as a node
LOOP_ACK = "lockstep/{service}"
LOCKSTEP_ACTIVE = "alive/lockstep"  # the lockstep sim's liveliness token: while it is there, loop nodes account
ALIVE = "alive/{service}"

# The keys the car's control loop runs on, from the scan to the wheels: published at Zenoh's
# interactive-high priority, so other traffic (ground truth, status, health, a flood from a
# misbehaving client) queues behind them in every transport, never in front.
CONTROL_LOOP = frozenset({SCAN, CLOCK, ODOM, WALL, DRIVE_NAV, DRIVE_SAFETY, DRIVE_TELEOP, DRIVE_OUT, SAFETY_STATUS})


def _matches(template: str, key: str) -> bool:
    """Whether `key` is `template` with its `{service}` filled in by one chunk."""
    return re.fullmatch(re.escape(template).replace(re.escape("{service}"), "[^/]+"), key) is not None


def message_type(key: str) -> type:
    """The schema of what is published on `key` (a relative key of this table)."""
    for info in KEYS:
        if info.message is not None and _matches(info.key, key):
            return info.message
    raise KeyError(f"{key!r} is not a published key of the stack (runtime/keys.py)")


@dataclass(frozen=True)
class KeyInfo:
    """One row of the key table: the relative key (maybe with `{service}`), its message, its publisher, what it means,
    and a queryable's reply."""

    key: str
    message: type | None  # what is published, or a query's payload (None: no payload)
    publisher: str
    meaning: str
    reply: type | None = None  # for queryables: what they answer


KEYS: tuple[KeyInfo, ...] = (
    KeyInfo(SCAN, LaserScan, "sim", "LiDAR scan, 40 Hz"),
    KeyInfo(CLOCK, Clock, "sim",
            "simulated time, every 10 ms of sim time (lockstep: with every scan); all services compute with it"),
    KeyInfo(SIM_STATE, VehicleState, "sim",
            "ground truth: pose, speed, collision, true wall distances; with every scan"),
    KeyInfo(ODOM, Odometry, "sim (the car)", "measured speed and steering angle, with every scan (like VESC odometry)"),
    KeyInfo(SIM_STATUS, SimStatus, "sim", "real-time factor, late commands, obstacles; twice a second"),
    KeyInfo(SIM_FLEET, FleetStatus, "sim (a fleet)", "the cars of a fleet together: closest approach of each pair, "
            "contacts; with every sim/status (each car's keys are under its name: car1/scan, ...)"),
    KeyInfo(SIM_PAUSE, None, "sim (queryable)", "pause the simulation", SimControlReply),
    KeyInfo(SIM_RESUME, None, "sim (queryable)", "resume the simulation", SimControlReply),
    KeyInfo(SIM_RESET, Pose2D, "sim (queryable)", "place the car at rest at a pose (like /initialpose)",
            SimControlReply),
    KeyInfo(SIM_OBSTACLE_ADD, Obstacle, "sim (queryable)", "add a round obstacle; the reply carries its id",
            SimControlReply),
    KeyInfo(SIM_OBSTACLE_REMOVE, ObstacleId, "sim (queryable)", "remove an obstacle by id", SimControlReply),
    KeyInfo(SIM_MAP, None, "sim (queryable)", "the map as an occupancy grid (like map_server's /map)", OccupancyMap),
    KeyInfo(WALL, WallEstimate, "perception", "fitted left and right walls and the front-cone minimum range, per scan"),
    KeyInfo(FOLLOWER_STATUS, FollowerStatus, "wall_follower", "estimate, command and mode, per scan"),
    KeyInfo(FOLLOWER_PARAMS, FollowerParamsUpdate, "wall_follower (queryable)",
            "change any of its parameters at run time (names as in wall_follower.yaml, nested or dotted: side, "
            "velocity, the controller, pursuit.lookahead_min); empty payload: read them",
            ParamsReply),
    KeyInfo(PARAMS_GET, None, "wall_follower, safety, mux (queryable)",
            "read the service's parameters (like ros2 param get; the monitor role may)", ParamsReply),
    KeyInfo(PARAMS_SET, ParamsUpdate, "wall_follower, safety, mux (queryable)",
            "change some of them at run time, validated as a whole (like ros2 param set; the operator role)",
            ParamsReply),
    KeyInfo(DRIVE_NAV, DriveCommand, "wall_follower", "navigation command, lowest priority mux input"),
    KeyInfo(DRIVE_SAFETY, DriveCommand, "safety", "stop command while an obstacle is too close"),
    KeyInfo(DRIVE_TELEOP, DriveCommand, "teleop (any operator tool)", "manual command, highest priority mux input"),
    KeyInfo(DRIVE_OUT, DriveCommand, "mux", "the command the car executes"),
    KeyInfo(SAFETY_STATUS, SafetyStatus, "safety", "engaged or not, why, per scan"),
    KeyInfo(MUX_STATUS, MuxStatus, "mux", "active input and input ages, with every output"),
    KeyInfo(HEALTH, NodeHealth, "every node", "message, error and drop counters, 1 Hz"),
    KeyInfo(ROUTER_HEALTH, NodeHealth, "router (with credentials)",
            "its access control's refusals, counted by user and action (acl.refused...), 1 Hz"),
    KeyInfo(LOOP_ACK, LoopAck, "every control-loop node",
            "what it has published and consumed, after each input, while a lockstep sim runs"),
    KeyInfo(ALIVE, None, "every node", "present while the node runs"),
    KeyInfo(LOCKSTEP_ACTIVE, None, "sim", "present while it runs on the lockstep clock: the loop's nodes account "
            "for their traffic on lockstep/{service} and send reliably"),
)
