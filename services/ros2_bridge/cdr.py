"""CDR bytes, as ROS 2 puts them on the wire, to and from message objects, with rosbags'
serializers and type store (no byte packing here). ackermann_msgs is not in rosbags' stores:
it is registered from its own .msg text (ros-drivers/ackermann_msgs, ROS 2 branch)."""
from __future__ import annotations

from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
CLOCK = "rosgraph_msgs/msg/Clock"
ACKERMANN_DRIVE = "ackermann_msgs/msg/AckermannDrive"
ACKERMANN_DRIVE_STAMPED = "ackermann_msgs/msg/AckermannDriveStamped"
CONVERTED = (LASER_SCAN, ODOMETRY, CLOCK, ACKERMANN_DRIVE_STAMPED)

# ackermann_msgs/msg/*.msg (ros-drivers/ackermann_msgs, the ROS 2 `ros2` branch), comments left out.
ACKERMANN_MSGS = {
    ACKERMANN_DRIVE: "float32 steering_angle\nfloat32 steering_angle_velocity\nfloat32 speed\n"
                     "float32 acceleration\nfloat32 jerk\n",
    ACKERMANN_DRIVE_STAMPED: "std_msgs/Header header\nAckermannDrive drive\n",
}
STORES = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED}

# The encapsulation header ahead of every serialized message (DDS-XTYPES 7.6.3.1.2, as rmw and
# zenoh-bridge-ros2dds send it): a representation identifier, then two option bytes.
HEADER_BYTES = 4
REPRESENTATIONS = {b"\x00\x00": "CDR big-endian", b"\x00\x01": "CDR little-endian"}
MAX_PADDING = 3  # trailing bytes a serializer may add to align the end of a message to 4
MAX_PAYLOAD_BYTES = 512 * 1024  # a 16384-beam scan with intensities is 131 KB; beyond this, refused unread


class CdrError(ValueError):
    """Bytes that are not a valid CDR message of the expected type."""


def looks_like_cdr(payload: bytes) -> bool:
    """Whether a payload opens with a plain CDR encapsulation header (00 00 or 00 01): never true of
    JSON text, which opens with `{` (or whitespace)."""
    return len(payload) >= HEADER_BYTES and payload[:2] in REPRESENTATIONS


class Codec:
    """One ROS 2 distribution's message definitions: CDR bytes <-> rosbags message objects."""

    def __init__(self, distro: str = "jazzy") -> None:
        if distro not in STORES:
            raise ValueError(f"unknown ROS 2 distribution {distro!r} (known: {', '.join(STORES)})")
        self.distro = distro
        self.store = get_typestore(STORES[distro])
        types: dict = {}
        for name, text in ACKERMANN_MSGS.items():
            types.update(get_types_from_msg(text, name))
        self.store.register(types)
        self.types = self.store.types

    def new(self, typename: str, **fields: Any) -> Any:
        """A message object of type `typename` (e.g. `sensor_msgs/msg/LaserScan`) with `fields`."""
        return self.types[typename](**fields)

    def encode(self, message: Any, typename: str) -> bytes:
        """CDR little-endian with its encapsulation header, as ROS 2 on x86 and ARM publishes."""
        return bytes(self.store.serialize_cdr(message, typename, little_endian=True))

    def decode(self, payload: bytes, typename: str) -> Any:
        """The `typename` message in `payload`; CdrError if it is not one (too short or long, another
        encapsulation, truncated, or bytes of another type)."""
        if len(payload) > MAX_PAYLOAD_BYTES:
            raise CdrError(f"invalid {typename}: {len(payload)} bytes, more than {MAX_PAYLOAD_BYTES}")
        if not looks_like_cdr(payload):
            head = payload[:HEADER_BYTES].hex(" ") or "nothing"
            raise CdrError(f"invalid {typename}: not a CDR encapsulation header ({head})")
        try:
            message = self.store.deserialize_cdr(payload, typename)
            size = HEADER_BYTES + self.store.get_msgdef(typename).getsize_cdr(0, message, self.store)
        except Exception as exc:  # noqa: BLE001 - the library's errors for bad bytes are not all SerdeError
            raise CdrError(f"invalid {typename}: {type(exc).__name__}: {exc}") from None
        if not size <= len(payload) <= size + MAX_PADDING:  # what is left over belongs to another type
            raise CdrError(f"invalid {typename}: {len(payload)} bytes, a message of {size}")
        return message

    def type_hash(self, typename: str) -> str:
        """REP 2011's RIHS01 hash of the type's description, as rmw_zenoh keys it (computed by
        rosbags from the definitions, not copied); Humble predates type hashes."""
        return "TypeHashNotSupported" if self.distro == "humble" else self.store.hash_rihs01(typename)
