"""A ROS 2 racecar for the tests, standing in for a real one: the sim (under its own namespace, so
the stack never hears it) is the car's body; this process is its ROS 2 side. It publishes the sim's
scans, odometry (as vesc_to_odom: speed and yaw rate) and clock as CDR on the car's ROS 2 keys,
zenoh-bridge-ros2dds's or rmw_zenoh's (with rmw_zenoh's attachment), and applies the
AckermannDriveStamped it receives there to the sim as its drive/out. Everything ROS 2 here is done
with rosbags directly and the layouts' documented key formats, not with services/ros2_bridge, so
the bridge is checked against an independent rendering of the wire.

    python tests/integration/fake_car.py --connect tcp/127.0.0.1:7447 --sim-namespace simcar --layout bridge
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from runtime import keys
from runtime.bus import BusConfig, Node, Shutdown, setup_logging
from runtime.params import Ros2Params, load
from schemas import Clock, DriveCommand, LaserScan, Odometry

SCAN, ODOM, CLOCK = "sensor_msgs/msg/LaserScan", "nav_msgs/msg/Odometry", "rosgraph_msgs/msg/Clock"
DRIVE = "ackermann_msgs/msg/AckermannDriveStamped"
ACKERMANN = {  # ros-drivers/ackermann_msgs, the ROS 2 branch
    "ackermann_msgs/msg/AckermannDrive": "float32 steering_angle\nfloat32 steering_angle_velocity\nfloat32 speed\n"
                                         "float32 acceleration\nfloat32 jerk\n",
    DRIVE: "std_msgs/Header header\nAckermannDrive drive\n",
}
ATTACHMENT = tuple[str, zenoh.ext.Int64, str, zenoh.ext.Int64, str, bytes]  # rmw_zenoh's, as it parses it
GID_BYTES = 16


def ros_key(layout: str, store, domain: int, topic: str, typename: str) -> str:
    name = topic.strip("/")
    if layout == "bridge":  # zenoh-bridge-ros2dds run with the Zenoh namespace `ros2`
        return f"ros2/{name}"
    package, kind, short = typename.split("/")
    return f"{domain}/{name}/{package}::{kind}::dds_::{short}_/{store.hash_rihs01(typename)}"


class FakeCar:
    def __init__(self, node: Node, layout: str) -> None:
        self.node, self.layout = node, layout
        self.params = load(Ros2Params)
        self.store = get_typestore(Stores.ROS2_JAZZY)
        for name, text in ACKERMANN.items():
            self.store.register(get_types_from_msg(text, name))
        self.t = self.store.types
        self.gid = os.urandom(GID_BYTES)
        self.sequence = 0
        p = self.params
        key = lambda topic, typename: ros_key(layout, self.store, p.domain_id, topic, typename)  # noqa: E731
        self.pubs = {typename: node.session.declare_publisher(key(topic, typename))
                     for topic, typename in ((p.scan_topic, SCAN), (p.odom_topic, ODOM), ("/clock", CLOCK))}
        self.drive_out = node.publisher(keys.DRIVE_OUT, DriveCommand)
        node.subscribe(keys.SCAN, LaserScan, self.on_scan)
        node.subscribe(keys.ODOM, Odometry, self.on_odometry)
        node.subscribe(keys.CLOCK, Clock, self.on_clock)
        # The car's keys are not under the sim's namespace: declared on the session itself, and undeclared
        # (close) before the node undeclares the publisher its callback uses.
        self.raw = [node.session.declare_subscriber(key(p.drive_topic, DRIVE), self.on_drive)]

    def time(self, t: float):
        ns = round(t * 1e9)
        return self.t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def header(self, t: float, frame: str):
        return self.t["std_msgs/msg/Header"](stamp=self.time(t), frame_id=frame)

    def put(self, message, typename: str) -> None:
        self.sequence += 1
        attachment = None
        if self.layout == "rmw_zenoh":
            attachment = zenoh.ext.z_serialize(("sequence_number", zenoh.ext.Int64(self.sequence), "source_timestamp",
                                                zenoh.ext.Int64(time.time_ns()), "source_gid", self.gid))
        self.pubs[typename].put(bytes(self.store.serialize_cdr(message, typename)), attachment=attachment)

    def on_scan(self, scan: LaserScan) -> None:
        ranges = np.array([math.inf if r is None else r for r in scan.ranges], dtype=np.float32)
        self.put(self.t[SCAN](header=self.header(scan.stamp, scan.frame_id), angle_min=scan.angle_min,
                              angle_max=scan.angle_max, angle_increment=scan.angle_increment,
                              time_increment=scan.time_increment, scan_time=scan.scan_time,
                              range_min=scan.range_min, range_max=scan.range_max, ranges=ranges,
                              intensities=np.zeros(0, dtype=np.float32)), SCAN)

    def on_odometry(self, odom: Odometry) -> None:
        v3, t = self.t["geometry_msgs/msg/Vector3"], self.t
        yaw_rate = odom.speed * math.tan(odom.steering_angle) / self.params.odom_wheelbase  # vesc_to_odom's
        twist = t["geometry_msgs/msg/Twist"](linear=v3(x=odom.speed, y=0.0, z=0.0),
                                             angular=v3(x=0.0, y=0.0, z=yaw_rate))
        pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                           orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        self.put(t[ODOM](header=self.header(odom.stamp, "odom"), child_frame_id="base_link",
                         pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                         twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36))), ODOM)

    def on_clock(self, clock: Clock) -> None:
        self.put(self.t[CLOCK](clock=self.time(clock.stamp)), CLOCK)

    def close(self) -> None:
        for subscriber in self.raw:
            subscriber.undeclare()

    def on_drive(self, sample: zenoh.Sample) -> None:
        """The car's drive input, applied to the sim at once (a Zenoh thread; the publisher is thread-safe)."""
        try:
            msg = self.store.deserialize_cdr(sample.payload.to_bytes(), DRIVE)
        except Exception:  # noqa: BLE001 - a bad command is counted, never applied
            self.node.counters.add("drive.invalid")
            return
        self.drive_out.put(DriveCommand(stamp=msg.header.stamp.sec + msg.header.stamp.nanosec / 1e9,
                                        speed=float(msg.drive.speed), steering_angle=float(msg.drive.steering_angle),
                                        source="mux"))


def check_attachment(sample: zenoh.Sample) -> bool:
    if sample.attachment is None:
        return False
    try:
        fields = zenoh.ext.z_deserialize(ATTACHMENT, sample.attachment)
    except zenoh.ext.ZDeserializeError:
        return False
    return fields[0::2] == ("sequence_number", "source_timestamp", "source_gid") and len(fields[5]) == GID_BYTES


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--sim-namespace", required=True)
    parser.add_argument("--layout", choices=("bridge", "rmw_zenoh"), required=True)
    args = parser.parse_args()
    setup_logging()
    shutdown = Shutdown().install()
    with Node("fake_car", BusConfig(connect=(args.connect,), namespace=args.sim_namespace), shutdown,
              health=False) as node:
        car = FakeCar(node, args.layout)
        if args.layout == "rmw_zenoh":  # count what rmw_zenoh would drop: drive samples without its attachment
            drive_key = ros_key("rmw_zenoh", car.store, car.params.domain_id, car.params.drive_topic, DRIVE)
            car.raw.append(node.session.declare_subscriber(
                drive_key, lambda s: None if check_attachment(s) else node.counters.add("drive.no_attachment")))
        node.announce()
        node.spin()
        car.close()
        node.log.info("drive samples without rmw_zenoh's attachment: %d", node.counters["drive.no_attachment"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
