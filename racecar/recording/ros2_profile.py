"""A recording's messages as the ROS 2 messages of a rosbag2 bag, pure (no files: racecar/recording/ros2_bag.py
writes them). The CDR encoder and the message conversions are the ROS 2 bridge's
(services/ros2_bridge: cdr.Codec, convert.*), so a bag holds what the bridge would have put on a
ROS 2 car's graph, on the topics the bridge names (ros2.yaml or a car file):

    scan                 sensor_msgs/msg/LaserScan             ros2.scan_topic (/scan)
    odom                 nav_msgs/msg/Odometry                 ros2.odom_topic (/vesc/odom); twist only, the
                                                               pose at the origin, as the bridge sends it
    drive/out            ackermann_msgs/msg/AckermannDriveStamped  ros2.drive_topic: what the bridge sends the car
    drive/nav_0, drive/safety, drive/teleop   the same type, under /racecar (our mux's inputs: no car topic)
    clock                rosgraph_msgs/msg/Clock               ros2.clock_topic, else /clock
    sim/state            tf2_msgs/msg/TFMessage                /tf: map -> odom (identity: the sim does not
                                                               drift) -> base_link (the sim's pose)
    (once)               tf2_msgs/msg/TFMessage                /tf_static: base_link -> the scan's frame

Every other key (perception/wall, the statuses, health, sim/map, ...) has no ROS 2 message here:
skipped, and counted by the caller."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import yaml
from pydantic import BaseModel

from runtime import keys
from runtime.params import Ros2Params
from schemas import Clock, DriveCommand, LaserScan, Odometry, VehicleState
from services.ros2_bridge import convert
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec

PROFILE = "ros2"  # the MCAP profile rosbag2 writes (mcap.dev/spec/registry, "ros2")
MESSAGE_ENCODING = "cdr"  # rosbag2's serialization_format and the channels' message_encoding
SCHEMA_ENCODING = "ros2msg"  # .msg text with its dependencies (mcap.dev/spec/registry)
STORAGE_ID = "mcap"  # metadata.yaml storage_identifier of rosbag2_storage_mcap
BAG_VERSION = 9  # metadata.yaml version of rosbag2 on Jazzy (QoS as lists, ros_distro, type hashes)
ROSBAG2_METADATA = "rosbag2"  # the MCAP metadata record rosbag2_storage_mcap writes
OURS_METADATA = "racecar"  # ours beside it: a bag whose stamps are already ours (replay keeps them)

TF_MESSAGE = "tf2_msgs/msg/TFMessage"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"  # tf2_ros's
DEFAULT_CLOCK_TOPIC = "/clock"  # ROS 2's sim-time topic, when the car file names none
OUR_NAMESPACE = "/racecar"  # our own keys that no car topic stands for: played back, they drive no car
MAP_FRAME = "map"  # REP 105

# RMW_DURATION_INFINITE (rmw/types.h, Jazzy: INT64_MAX ns) as rosbag2 writes it: "no deadline" and the like.
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}
DEFAULT_DEPTH = 10  # rclcpp's default QoS (rmw_qos_profile_default): keep last 10, reliable, volatile
TF_DEPTH = 100  # tf2_ros DynamicBroadcasterQoS
TF_STATIC_DEPTH = 1  # tf2_ros StaticBroadcasterQoS: keep last 1, transient local (a late subscriber gets it)


def qos_profile(depth: int = DEFAULT_DEPTH, durability: str = "volatile") -> dict[str, Any]:
    """One offered QoS profile as rosbag2 (v9) writes it, reliable: what ros2 bag play offers again."""
    return {"history": "keep_last", "depth": depth, "reliability": "reliable", "durability": durability,
            "deadline": dict(INFINITE_DURATION), "lifespan": dict(INFINITE_DURATION), "liveliness": "automatic",
            "liveliness_lease_duration": dict(INFINITE_DURATION), "avoid_ros_namespace_conventions": False}


class _PlainDumper(yaml.SafeDumper):
    """YAML without anchors and aliases (`&id001`, `*id001`): rosbag2 writes every value out."""

    def ignore_aliases(self, data: Any) -> bool:  # noqa: ARG002 - PyYAML's hook, asked of every value
        return True


def yaml_text(data: Any) -> str:
    """`data` as rosbag2's YAML: keys in order, block style, no aliases."""
    return yaml.dump(data, Dumper=_PlainDumper, sort_keys=False)


def qos_text(profiles: list[dict[str, Any]]) -> str:
    """The profiles as the `offered_qos_profiles` channel metadata holds them: YAML text."""
    return yaml_text(profiles).strip()


@dataclass(frozen=True)
class RosTopic:
    name: str
    typename: str
    qos: tuple[dict[str, Any], ...] = field(default_factory=lambda: (qos_profile(),), compare=False)


@dataclass(frozen=True)
class RosMessage:
    """One message for the bag: its topic and the rosbags message object (CDR-encoded by the writer)."""

    topic: RosTopic
    message: Any


def drive_topic(key: str) -> str:
    """Our mux's inputs under OUR_NAMESPACE: `drive/nav_0` -> `/racecar/drive/nav_0`."""
    return f"{OUR_NAMESPACE}/{key}"


def ros_topics(ros2: Ros2Params) -> dict[str, RosTopic]:
    """Our key -> its topic in the bag (sim/state's /tf aside: `RosProfile`)."""
    drive = {key: RosTopic(drive_topic(key), ACKERMANN_DRIVE_STAMPED)
             for key in (keys.DRIVE_NAV, keys.DRIVE_SAFETY, keys.DRIVE_TELEOP)}
    return {keys.SCAN: RosTopic(ros2.scan_topic, LASER_SCAN), keys.ODOM: RosTopic(ros2.odom_topic, ODOMETRY),
            keys.DRIVE_OUT: RosTopic(ros2.drive_topic, ACKERMANN_DRIVE_STAMPED),
            keys.CLOCK: RosTopic(ros2.clock_topic or DEFAULT_CLOCK_TOPIC, CLOCK), **drive}


TF = RosTopic(TF_TOPIC, TF_MESSAGE, (qos_profile(TF_DEPTH),))
TF_STATIC = RosTopic(TF_STATIC_TOPIC, TF_MESSAGE, (qos_profile(TF_STATIC_DEPTH, "transient_local"),))


# ------------------------------------------------------------------- tf
def yaw_quaternion(codec: Codec, yaw: float) -> Any:
    return codec.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def transform(codec: Codec, stamp: float, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
    """geometry_msgs/TransformStamped: `child` at (x, y, yaw) in `parent`, in the plane."""
    offset = codec.new("geometry_msgs/msg/Vector3", x=x, y=y, z=0.0)
    moved = codec.new("geometry_msgs/msg/Transform", translation=offset, rotation=yaw_quaternion(codec, yaw))
    return codec.new("geometry_msgs/msg/TransformStamped", header=convert.header(codec, stamp, parent),
                     child_frame_id=child, transform=moved)


def tf_to_ros(codec: Codec, state: VehicleState) -> Any:
    """The sim's pose as /tf: map -> odom the identity (the sim's odometry does not drift, and REP 105
    wants the chain whole), odom -> base_link the rear axle's pose, both at the state's stamp."""
    return codec.new(TF_MESSAGE, transforms=[
        transform(codec, state.stamp, MAP_FRAME, convert.ODOM_FRAME, 0.0, 0.0, 0.0),
        transform(codec, state.stamp, convert.ODOM_FRAME, convert.CAR_FRAME, state.x, state.y, state.yaw)])


def static_tf_to_ros(codec: Codec, stamp: float, laser_frame: str, laser_x: float) -> Any:
    """base_link -> the LiDAR's frame (car.yaml lidar_x ahead of the rear axle), for /tf_static."""
    return codec.new(TF_MESSAGE, transforms=[transform(codec, stamp, convert.CAR_FRAME, laser_frame, laser_x, 0.0,
                                                       0.0)])


# ------------------------------------------------------------ dispatch
class RosProfile:
    """Our messages, key by key, to the bag's ROS 2 messages; no files. Keeps only whether
    /tf_static went out (once, with the first message converted)."""

    def __init__(self, codec: Codec, ros2: Ros2Params, wheelbase: float, laser_x: float,
                 laser_frame: str = "laser") -> None:
        self.codec, self.ros2 = codec, ros2
        self.wheelbase = wheelbase  # odometry's yaw rate = speed tan(steering) / wheelbase, as replay reads it
        self.laser_x, self.laser_frame = laser_x, laser_frame
        self.topics = ros_topics(ros2)
        self._static_sent = False

    def converts(self, key: str) -> bool:
        return key in self.topics or key == keys.SIM_STATE

    def convert(self, key: str, message: BaseModel) -> list[RosMessage]:
        """The ROS 2 messages for our `message` on `key`: none for a key without a ROS 2 equivalent."""
        if not self.converts(key):
            return []
        out = []
        if not self._static_sent:
            frame = message.frame_id if isinstance(message, LaserScan) else self.laser_frame
            out.append(RosMessage(TF_STATIC, static_tf_to_ros(self.codec, message.stamp, frame, self.laser_x)))
            self._static_sent = True
        out.append(self._one(key, message))
        return out

    def _one(self, key: str, message: BaseModel) -> RosMessage:
        codec = self.codec
        if isinstance(message, VehicleState):
            return RosMessage(TF, tf_to_ros(codec, message))
        topic = self.topics[key]
        if isinstance(message, LaserScan):
            return RosMessage(topic, convert.scan_to_ros(codec, message))
        if isinstance(message, Odometry):
            return RosMessage(topic, convert.odometry_to_ros(codec, message, self.wheelbase))
        if isinstance(message, DriveCommand):
            return RosMessage(topic, convert.drive_to_ros(codec, message, self.ros2.drive_frame_id))
        if isinstance(message, Clock):
            return RosMessage(topic, convert.clock_to_ros(codec, message))
        raise TypeError(f"{key}: a {type(message).__name__}, not the key's message")


# ------------------------------------------------------------- metadata
@dataclass
class TopicCount:
    topic: RosTopic
    type_hash: str
    messages: int = 0


def bag_information(topics: list[TopicCount], file_name: str, start_ns: int, end_ns: int,
                    distro: str) -> dict[str, Any]:
    """metadata.yaml's `rosbag2_bagfile_information` (version 9), which the MCAP's rosbag2 metadata
    record also carries as `serialized_metadata`. Times are the messages' log times."""
    count = sum(t.messages for t in topics)
    start = start_ns if count else 0
    duration = {"nanoseconds": max(end_ns - start_ns, 0) if count else 0}
    return {
        "version": BAG_VERSION, "storage_identifier": STORAGE_ID, "duration": duration,
        "starting_time": {"nanoseconds_since_epoch": start}, "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.topic.name, "type": t.topic.typename,
                                "serialization_format": MESSAGE_ENCODING, "offered_qos_profiles": list(t.topic.qos),
                                "type_description_hash": t.type_hash},
             "message_count": t.messages} for t in topics],
        "compression_format": "", "compression_mode": "", "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start}, "duration": duration,
                   "message_count": count}],
        "custom_data": None, "ros_distro": distro}
