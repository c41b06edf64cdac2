"""The Foxglove topics of our messages, one conversion for the live view
(racecar/view/foxglove_live.py, which sends them) and `racecar record` (which
writes them beside the raw keys), so a recording opened in Foxglove draws what
the live view draws, on the same topics. Pure: no server, no bus, no file.

    /map                 Grid, frame map (from sim/map, again only when it changes)
    /scan                LaserScan, frame laser
    /tf                  FrameTransforms map -> base_link (the sim's ground truth) -> laser
    /car                 SceneUpdate: the footprint, the mux's active input, the follower's mode
    /walls               SceneUpdate: the seed's and the robust wall fits, laser frame
    /path                SceneUpdate: the pursuit's planned path, base_link
    /safety/sweep        SceneUpdate: the safety controller's swept footprint and its verdict
    /view/errors         JSON: the true distance error, for the plots
    /<key>               JSON as it came, with its JSON Schema (/sim/state, /odom, ...), but the scan

A message is either a foxglove.messages object (its schema and protobuf encoding are the sdk's:
`type(message).get_schema()`, `message.encode()`) or JSON bytes (`json_schemas()`). Stamps inside
the messages are the messages' own (sim time); the log time is the caller's to choose."""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable, Union

from foxglove.messages import FrameTransforms, Grid, SceneUpdate
from foxglove.messages import LaserScan as FoxgloveScan
from pydantic import BaseModel

from racecar.view import scene
from racecar.view.feed import VIEWED
from runtime import keys
from runtime.params import CarParams
from runtime.sim_time import SimTime
from schemas import (
    DriveCommand,
    FollowerStatus,
    LaserScan,
    MuxStatus,
    OccupancyMap,
    SafetyStatus,
    VehicleState,
    WallEstimate,
)
from schemas.export import rendered
from schemas.wire import encode_json

MAP_TOPIC, SCAN_TOPIC, TF_TOPIC = "/map", "/" + keys.SCAN, "/tf"
CAR_TOPIC, WALLS_TOPIC, PATH_TOPIC, SWEEP_TOPIC = "/car", "/walls", "/path", "/safety/sweep"
ERRORS_TOPIC = "/view/errors"
# The topics of Foxglove's well-known messages, with the message each carries.
DRAWN_TOPICS: dict[str, type] = {
    MAP_TOPIC: Grid, SCAN_TOPIC: FoxgloveScan, TF_TOPIC: FrameTransforms, CAR_TOPIC: SceneUpdate,
    WALLS_TOPIC: SceneUpdate, PATH_TOPIC: SceneUpdate, SWEEP_TOPIC: SceneUpdate}
# Keys sent only as drawn (their topic is the well-known message's): the scan as JSON would be 1081
# numbers again at 40 Hz, beside the LaserScan of the same numbers.
DRAWN_ONLY = frozenset({keys.SCAN})
COPIED_KEYS = frozenset(key for key, _ in VIEWED) - DRAWN_ONLY  # the keys also sent as they came, on /<key>

FoxgloveMessage = Union[Grid, FoxgloveScan, FrameTransforms, SceneUpdate, bytes]


def topic(key: str) -> str:
    """A bus key as a Foxglove topic (ROS style: a leading slash)."""
    return "/" + key


def json_schemas() -> dict[str, dict]:
    """The keys sent as they came, each with its JSON Schema (schemas/json, as `racecar record` writes them)."""
    schemas = rendered()
    return {key: json.loads(schemas[f"{model.__name__}.schema.json"]) for key, model in VIEWED
            if key in COPIED_KEYS}


def json_topic_schemas() -> dict[str, dict]:
    """Every JSON topic with its JSON Schema: the keys' copies and the errors."""
    return {**{topic(key): schema for key, schema in json_schemas().items()}, ERRORS_TOPIC: scene.ERRORS_SCHEMA}


@dataclass(frozen=True)
class TopicMessage:
    topic: str
    message: FoxgloveMessage


def every_topic(_topic: str) -> bool:
    return True


class FoxgloveTopics:
    """Our messages, in the order they came, as the Foxglove topics' messages. It keeps what a
    drawing needs from other keys: the follower's and the mux's last status (for the car's label
    and the errors), the executed steering (for the sweep), the time (for the map's stamp) and the
    last map (drawn again only when it changes)."""

    def __init__(self, car: CarParams, seed_reach: float) -> None:
        self.car = car
        self.seed_reach = seed_reach  # the seed's fit range: how far its wall lines are drawn
        self.time = SimTime()
        self.follower: FollowerStatus | None = None
        self.mux: MuxStatus | None = None
        self.steering = 0.0  # the command the car executes (drive/out), for the safety sweep
        self.map: OccupancyMap | None = None
        self.restarted = False  # the last message's time jumped back: a new sim, a new timeline

    def messages(self, key: str, message: BaseModel,
                 wanted: Callable[[str], bool] = every_topic) -> list[TopicMessage]:
        """What `message` on `key` becomes; `wanted(topic)` False skips building a topic's message
        (the live view: nobody subscribes). ValueError for a map that cannot be drawn."""
        stamp = getattr(message, "stamp", None)
        self.restarted = stamp is not None and self.time.update(stamp)
        if key == keys.SIM_MAP:
            return self._map(message) if isinstance(message, OccupancyMap) else []
        out: list[TopicMessage] = []

        def add(name: str, build: Callable[[], FoxgloveMessage]) -> None:
            if wanted(name):
                out.append(TopicMessage(name, build()))

        if key in COPIED_KEYS:
            add(topic(key), lambda: encode_json(message))
        if isinstance(message, VehicleState):
            add(TF_TOPIC, lambda: scene.transforms(message, self.car))
            add(CAR_TOPIC, lambda: scene.car_scene(message, self.car, self.mux, self.follower))
            if self.follower is not None:
                add(ERRORS_TOPIC, lambda: json.dumps(scene.errors(message, self.follower)).encode())
        elif isinstance(message, LaserScan):
            add(SCAN_TOPIC, lambda: scene.laser_scan(message))
        elif isinstance(message, WallEstimate):
            add(WALLS_TOPIC, lambda: scene.walls_scene(message, self.seed_reach))
        elif isinstance(message, FollowerStatus):
            self.follower = message
            add(PATH_TOPIC, lambda: scene.path_scene(message))
        elif isinstance(message, SafetyStatus):
            add(SWEEP_TOPIC, lambda: scene.sweep_scene(message, self.steering, self.car))
        elif isinstance(message, MuxStatus):
            self.mux = message
        elif isinstance(message, DriveCommand) and key == keys.DRIVE_OUT:
            self.steering = message.steering_angle
        return out

    def _map(self, occupancy: OccupancyMap) -> list[TopicMessage]:
        if occupancy == self.map:
            return []  # latched: the same map again draws nothing new
        grid = scene.grid(occupancy, self.time.now or 0.0)  # ValueError before it counts as drawn
        self.map = occupancy
        return [TopicMessage(MAP_TOPIC, grid)]
