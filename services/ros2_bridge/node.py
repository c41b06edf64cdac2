"""The ROS 2 bridge as a service: the car's CDR topics (zenoh-bridge-ros2dds or rmw_zenoh keys,
`layout`) in, our JSON `scan`, `odom` and `clock` out; our `drive/out` in, the car's
AckermannDriveStamped out. Before it publishes anything it listens on our JSON keys and refuses to
run if CDR arrives on one: a ROS 2 bridge sharing our keys would feed perception CDR it counts as
invalid, and the car would never see our commands."""
from __future__ import annotations

import argparse
import os
import threading
import time
from dataclasses import dataclass
from functools import partial

import zenoh
import zenoh.ext

from runtime import keys
from runtime.bus import Node
from runtime.params import CarParams, ParamError, Ros2Params, load, load_car, revised
from schemas import Clock, DriveCommand, LaserScan, Odometry
from services.ros2_bridge import convert
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec, looks_like_cdr
from services.ros2_bridge.graph import bridge_graph_keys
from services.ros2_bridge.layout import RosKeys, collisions, ros_keys

DESCRIPTION = ("ROS 2 bridge: a ROS 2 car's topics over Zenoh (zenoh-bridge-ros2dds or rmw_zenoh) in place of the "
               "sim: its scan, odometry and clock in, our drive/out to its drive topic")
GUARDED = (keys.SCAN, keys.ODOM, keys.CLOCK, keys.DRIVE_OUT)  # our JSON keys the bridge publishes or reads
EXIT_COLLISION = 2  # as a bad configuration: nothing was driven
CDR_ENCODING = "application/cdr"
GID_BYTES = 16  # rmw's RMW_GID_STORAGE_SIZE: the publisher id in an rmw_zenoh attachment
DRIVE_DEPTH = 4  # commands kept while the node is busy: every one reaches the car, in order
LOOP_WAIT_S = 0.005  # longest wait for input between clock ticks (the clock period is 10 ms)


@dataclass(frozen=True)
class BridgeConfig:
    """The bridge's configuration: the car's figures and ROS 2 settings, the codec of its distribution, and its topics'
    keys."""

    car: CarParams
    ros2: Ros2Params
    codec: Codec
    ros: RosKeys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The bridge's own flags: --car, and overrides of its ROS 2 settings (--layout, --bridge-prefix, --domain-id,
    --distro, --clock-topic)."""
    parser.add_argument("--car", help="a car file or packaged car (runtime/params/cars: mit_racecar, f1tenth): "
                                      "its topics and figures (default: the packaged ros2.yaml and car.yaml)")
    parser.add_argument("--layout", choices=("bridge", "rmw_zenoh"), help="the car's ROS 2 keys: zenoh-bridge-ros2dds "
                                                                          "or rmw_zenoh (default from the car)")
    parser.add_argument("--bridge-prefix", help="zenoh-bridge-ros2dds's key prefix, its Zenoh namespace "
                                                "(default from ros2.yaml)")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID, for rmw_zenoh's keys")
    parser.add_argument("--distro", choices=("humble", "jazzy", "kilted"), help="the car's ROS 2 distribution")
    parser.add_argument("--clock-topic", help="the car's /clock topic, when its nodes run on sim time")


def configure(args: argparse.Namespace) -> BridgeConfig:
    """The car's figures and ROS 2 settings (from --car, or the packaged files) with the flags' overrides; ValueError if
    the car's keys would share ours."""
    if args.car:
        profile = load_car(args.car)
        car, ros2 = profile.car, profile.ros2
    else:
        car, ros2 = load(CarParams), load(Ros2Params)
    overrides = {"layout": args.layout, "bridge_prefix": args.bridge_prefix, "domain_id": args.domain_id,
                 "distro": args.distro, "clock_topic": args.clock_topic}
    try:
        ros2 = revised(ros2, {k: v for k, v in overrides.items() if v is not None})
    except ParamError as exc:
        raise ParamError(f"--{exc}") from None
    codec = Codec(ros2.distro)
    ros = ros_keys(ros2, codec)
    clash = collisions(ros)
    if clash:
        pairs = ", ".join(f"{r} on {ours}" for r, ours in clash)
        raise ValueError(f"the car's ROS 2 keys would share our keys ({pairs}): give zenoh-bridge-ros2dds a "
                         "namespace (ros2.yaml bridge_prefix, e.g. ros2) or run the stack under --namespace")
    return BridgeConfig(car, ros2, codec, ros)


class CollisionGuard:
    """Watches our JSON keys for CDR payloads (a ROS 2 publisher on our key), on Zenoh's threads."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.found = threading.Event()
        self.first: str | None = None
        for key in GUARDED:
            node.tap(key, partial(self.check, key))

    def check(self, key: str, payload: bytes) -> None:
        """If `payload` on our `key` is CDR: count and warn of it, and remember the first key it came on."""
        if not looks_like_cdr(payload):
            return
        self.first = self.first or key
        self.found.set()
        self.node.counters.add(f"{key}.cdr")
        self.node.warn(f"{key}.cdr", f"a CDR payload on our JSON key {self.node.key(key)}: a ROS 2 publisher "
                                     "shares it (perception counts it invalid)")


class BridgeService:
    """The bridge node: the car's CDR scan, odometry and clock in as our scan, odom and clock (a clock from the car's
    stamps when it has none), our drive/out to the car's drive topic as CDR."""

    def __init__(self, node: Node, config: BridgeConfig) -> None:
        self.node = node
        self.config = config
        self.codec = config.codec
        ros2 = config.ros2
        self.car_clock = convert.CarClock(ros2.clock_window)
        self.steering = convert.SteeringEstimate(ros2.odom_wheelbase, ros2.steering_min_speed,
                                                 config.car.max_steering_angle)
        self.scan_pub = node.publisher(keys.SCAN, LaserScan)
        self.odom_pub = node.publisher(keys.ODOM, Odometry)
        self.clock_pub = node.publisher(keys.CLOCK, Clock)
        self.drive_pub = node.raw_publisher(config.ros.drive, CDR_ENCODING)
        self.rmw_zenoh = ros2.layout == "rmw_zenoh"
        self.gid = os.urandom(GID_BYTES)  # this publisher's id, as rmw_zenoh's attachment carries one
        self.sequence = 0
        self.last_tick = 0.0
        ros = config.ros
        node.subscribe_decoded(ros.scan, self.decode_scan, self.on_scan)
        node.subscribe_decoded(ros.odom, self.decode_odometry, self.on_odometry)
        if ros.clock is not None:
            node.subscribe_decoded(ros.clock, self.decode_clock, self.on_clock)
        node.subscribe(keys.DRIVE_OUT, DriveCommand, self.on_drive, depth=DRIVE_DEPTH)
        # On rmw_zenoh, ROS 2's graph is liveliness tokens: without them `ros2 node list` and `ros2 topic
        # list` on the car do not show the bridge (services/ros2_bridge/graph.py).
        self.graph_tokens: list[zenoh.LivelinessToken] = []
        if self.rmw_zenoh:
            for key in bridge_graph_keys(ros2, self.codec, str(node.session.info.zid())):
                self.graph_tokens.append(node.session.liveliness().declare_token(node.key(key)))

    # ------------------------------------------- Zenoh's threads: decode and validate
    def decode_scan(self, payload: bytes) -> tuple[LaserScan, float]:
        """A CDR LaserScan payload as ours, with its arrival (monotonic s); on Zenoh's thread."""
        return convert.scan_from_ros(self.codec.decode(payload, LASER_SCAN)), time.monotonic()

    def decode_odometry(self, payload: bytes) -> tuple[convert.RosMotion, float]:
        """A CDR Odometry payload as a RosMotion (its steering estimated on the node's thread), with its arrival
        (monotonic s)."""
        return convert.motion_from_ros(self.codec.decode(payload, ODOMETRY)), time.monotonic()

    def decode_clock(self, payload: bytes) -> Clock:
        """A CDR Clock payload as ours."""
        return convert.clock_from_ros(self.codec.decode(payload, CLOCK))

    # ------------------------------------------------------- the node's thread
    def on_scan(self, item: tuple[LaserScan, float]) -> None:
        """Publish the scan on `scan`; its stamp and arrival tell the car's clock."""
        scan, arrival = item
        self.car_clock.observe(scan.stamp, arrival)
        self.scan_pub.put(scan)

    def on_odometry(self, item: tuple[convert.RosMotion, float]) -> None:
        """Publish the odometry on `odom`, its steering angle estimated from its yaw rate; its stamp and arrival tell
        the car's clock."""
        motion, arrival = item
        odometry = convert.with_steering(motion, self.steering)  # the estimate's state: the node's thread
        self.car_clock.observe(odometry.stamp, arrival)
        self.odom_pub.put(odometry)

    def on_clock(self, clock: Clock) -> None:
        """Forward the car's /clock on `clock`."""
        self.clock_pub.put(clock)

    def on_drive(self, command: DriveCommand) -> None:
        """Send `command` to the car's drive topic as a CDR AckermannDriveStamped (with rmw_zenoh's attachment in that
        layout)."""
        payload = self.codec.encode(convert.drive_to_ros(self.codec, command, self.config.ros2.drive_frame_id),
                                    ACKERMANN_DRIVE_STAMPED)
        self.sequence += 1
        self.drive_pub.put(payload, attachment=self.attachment() if self.rmw_zenoh else None)
        self.node.counters.add(f"{self.config.ros.drive}.sent")

    def attachment(self) -> zenoh.ZBytes:
        """rmw_zenoh's per-sample metadata, without which its subscriptions drop a sample
        (rmw_zenoh_cpp attachment_helpers.cpp: three named fields, zenoh-ext serialized)."""
        return zenoh.ext.z_serialize(("sequence_number", zenoh.ext.Int64(self.sequence),
                                      "source_timestamp", zenoh.ext.Int64(time.time_ns()), "source_gid", self.gid))

    def tick(self) -> None:
        """Without the car's /clock, our clock is the car's time as its stamps show it."""
        if self.config.ros.clock is not None:
            return
        now = time.monotonic()
        if now - self.last_tick < self.config.ros2.clock_period:
            return
        self.last_tick = now
        stamp = self.car_clock.tick(now)
        if stamp is not None:
            self.clock_pub.put(Clock(stamp=stamp))

    def run(self) -> None:
        """Announce the node, then handle input and tick the clock until shutdown; the graph tokens are undeclared on
        the way out."""
        self.node.announce()
        self.node.log.info("the car's keys: scan %s, odom %s, drive %s%s", self.config.ros.scan, self.config.ros.odom,
                           self.config.ros.drive, f", clock {self.config.ros.clock}" if self.config.ros.clock else "")
        try:
            while self.node.running:
                self.node.spin_once(LOOP_WAIT_S)
                self.tick()
        finally:
            self.undeclare_graph_tokens()

    def undeclare_graph_tokens(self) -> None:
        """Leave ROS 2's graph before the session closes (which would drop the tokens anyway): a refusal to
        undeclare is logged, never raised, so the session still closes."""
        for token in self.graph_tokens:
            try:
                token.undeclare()
            except Exception as exc:  # noqa: BLE001 - zenoh's errors here are not one type; the close must go on
                self.node.counters.add("graph_token.undeclare_failed")
                self.node.log.warning("a ROS 2 graph token refused to undeclare (%s)", exc)
        self.graph_tokens.clear()


def run(node: Node, config: BridgeConfig) -> None:
    """Refuse to run (exit 2) if CDR arrives on our keys within the guard window; else serve as the bridge until
    shutdown."""
    guard = CollisionGuard(node)
    node.log.info("listening %.1f s on %s for a ROS 2 publisher sharing our keys", config.ros2.guard_window,
                  ", ".join(node.key(k) for k in GUARDED))
    if guard.found.wait(config.ros2.guard_window):
        node.log.error("refusing to run: CDR (a ROS 2 publisher) on our JSON key %s. Give zenoh-bridge-ros2dds a "
                       "namespace (its Zenoh `namespace: \"%s\"`, ros2.yaml bridge_prefix) or run the stack under "
                       "--namespace", node.key(guard.first or "?"), config.ros2.bridge_prefix or "ros2")
        raise SystemExit(EXIT_COLLISION)
    BridgeService(node, config).run()
