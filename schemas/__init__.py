"""The wire contract: every message exchanged over Zenoh, as pydantic models.

`schemas.messages` defines the models, `schemas.wire` is the one encode/decode
path, and `python -m schemas.export` writes the JSON Schema files in
`schemas/json/` that a service written in another language is built against.
"""
from schemas.messages import (
    MESSAGE_TYPES,
    ArcClearance,
    Clock,
    DriveCommand,
    DriveInput,
    FollowerParamsUpdate,
    FollowerStatus,
    LaserScan,
    LineFeature,
    MuxStatus,
    NodeHealth,
    Obstacle,
    ObstacleId,
    Odometry,
    Opening,
    ParamsReply,
    PlacedObstacle,
    Pose2D,
    SafetyStatus,
    SimControlReply,
    SimStatus,
    VehicleState,
    WallEstimate,
    WallLine,
)
from schemas.wire import WireError, decode, encode

__all__ = [
    "MESSAGE_TYPES",
    "Clock",
    "DriveCommand",
    "DriveInput",
    "FollowerParamsUpdate",
    "FollowerStatus",
    "LaserScan",
    "ArcClearance",
    "LineFeature",
    "Opening",
    "MuxStatus",
    "NodeHealth",
    "Obstacle",
    "ObstacleId",
    "Odometry",
    "ParamsReply",
    "PlacedObstacle",
    "Pose2D",
    "SafetyStatus",
    "SimControlReply",
    "SimStatus",
    "VehicleState",
    "WallEstimate",
    "WallLine",
    "WireError",
    "decode",
    "encode",
]
