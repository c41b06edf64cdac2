"""Where a ROS 2 topic is on Zenoh, in both layouts, and which of its keys may collide with ours.

- zenoh-bridge-ros2dds: the topic without its leading slash (`/scan` -> `scan`), under the
  bridge's Zenoh namespace (ros2.yaml `bridge_prefix`, `ros2/scan`);
- rmw_zenoh: `<domain id>/<topic>/<DDS type name>/<type hash>` (ros2/rmw_zenoh docs/design.md,
  "Topic and Service name mapping to Zenoh key expressions"), e.g.
  `0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c1...`.

Keys here are relative, like ours: the bus puts the namespace in front of both."""
from __future__ import annotations

from dataclasses import dataclass

from runtime import keys
from runtime.params import Ros2Params
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec


def dds_type_name(typename: str) -> str:
    """`sensor_msgs/msg/LaserScan` -> `sensor_msgs::msg::dds_::LaserScan_` (rmw's DDS type names)."""
    package, kind, name = typename.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def topic_key(params: Ros2Params, codec: Codec, topic: str, typename: str) -> str:
    """The relative Zenoh key of ROS 2 `topic` of type `typename` in the car's layout: under the bridge's prefix, or
    rmw_zenoh's domain, DDS type name and type hash."""
    name = topic.strip("/")
    if params.layout == "bridge":
        return f"{params.bridge_prefix}/{name}" if params.bridge_prefix else name
    return f"{params.domain_id}/{name}/{dds_type_name(typename)}/{codec.type_hash(typename)}"


@dataclass(frozen=True)
class RosKeys:
    """The relative Zenoh keys of the car's topics: scan, odometry, drive, and the clock when configured."""

    scan: str
    odom: str
    drive: str
    clock: str | None

    def all(self) -> tuple[str, ...]:
        """The keys there are, the clock's left out when there is none."""
        return tuple(k for k in (self.scan, self.odom, self.drive, self.clock) if k is not None)


def ros_keys(params: Ros2Params, codec: Codec) -> RosKeys:
    """The keys of the car's topics that `params` names, in its layout."""
    clock = topic_key(params, codec, params.clock_topic, CLOCK) if params.clock_topic else None
    return RosKeys(scan=topic_key(params, codec, params.scan_topic, LASER_SCAN),
                   odom=topic_key(params, codec, params.odom_topic, ODOMETRY),
                   drive=topic_key(params, codec, params.drive_topic, ACKERMANN_DRIVE_STAMPED), clock=clock)


def _chunks_intersect(a: str, b: str) -> bool:
    """Whether two keys, `*` standing for any one chunk and `**` for any number, share a key."""
    pa, pb = a.split("/"), b.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(pa) or j == len(pb):
            return pa[i:] in ([], ["**"]) and pb[j:] in ([], ["**"])
        if pa[i] == "**":
            return match(i + 1, j) or match(i, j + 1)
        if pb[j] == "**":
            return match(i, j + 1) or match(i + 1, j)
        return (pa[i] == pb[j] or "*" in (pa[i], pb[j])) and match(i + 1, j + 1)

    return match(0, 0)


def our_keys() -> tuple[str, ...]:
    """Every key of the stack (runtime/keys.py), `{service}` as any one chunk."""
    return tuple(info.key.replace("{service}", "*") for info in keys.KEYS)


def collisions(ros: RosKeys) -> list[tuple[str, str]]:
    """(ROS 2 key, our key) pairs that would share a key on the bus: each must be empty to run."""
    return [(r, ours) for r in ros.all() for ours in our_keys() if _chunks_intersect(r, ours)]
