"""The pure half of the ros2 profile (racecar/recording/ros2_profile.py): which key becomes which topic and
message, /tf from the sim's pose, QoS and metadata.yaml as rosbag2 writes them."""
from __future__ import annotations

import argparse
import contextlib
import math

import pytest
import yaml

from racecar.recording import record
from racecar.recording.ros2_bag import Ros2Recording
from racecar.recording.ros2_profile import (
    TF,
    TF_STATIC,
    RosProfile,
    RosTopic,
    TopicCount,
    bag_information,
    qos_profile,
    qos_text,
    ros_topics,
    static_tf_to_ros,
    tf_to_ros,
)
from runtime import keys
from runtime.params import Ros2Params, load, load_car
from schemas import Clock, DriveCommand, LaserScan, MuxStatus, Odometry, VehicleState
from services.ros2_bridge.cdr import Codec

CODEC = Codec("jazzy")
ROS2 = load(Ros2Params)
WHEELBASE, LIDAR_X = 0.325, 0.275


def profile() -> RosProfile:
    return RosProfile(CODEC, ROS2, WHEELBASE, LIDAR_X)


def state(**fields) -> VehicleState:
    values = {"stamp": 1.5, "x": 3.0, "y": -2.0, "yaw": 0.0, "speed": 1.0, "steering_angle": 0.0, "collided": False,
              "distance_driven": 0.0}
    return VehicleState(**{**values, **fields})


def test_the_bridges_topics_and_ours_under_racecar():
    topics = ros_topics(ROS2)
    assert topics[keys.SCAN] == RosTopic("/scan", "sensor_msgs/msg/LaserScan")
    assert topics[keys.ODOM] == RosTopic("/vesc/odom", "nav_msgs/msg/Odometry")
    assert topics[keys.DRIVE_OUT] == RosTopic(ROS2.drive_topic, "ackermann_msgs/msg/AckermannDriveStamped")
    assert topics[keys.DRIVE_NAV].name == "/racecar/drive/nav_0"  # not the car's own nav_0 input
    assert topics[keys.DRIVE_SAFETY].name == "/racecar/drive/safety"
    assert topics[keys.CLOCK] == RosTopic("/clock", "rosgraph_msgs/msg/Clock")
    f1tenth = ros_topics(load_car("f1tenth").ros2)
    assert (f1tenth[keys.SCAN].name, f1tenth[keys.ODOM].name, f1tenth[keys.DRIVE_OUT].name) == \
        ("/scan", "/odom", "/drive")


@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0, math.pi])
def test_tf_is_map_odom_base_link_at_the_sims_pose(yaw):
    message = tf_to_ros(CODEC, state(yaw=yaw))
    to_odom, to_car = message.transforms
    assert (to_odom.header.frame_id, to_odom.child_frame_id) == ("map", "odom")
    assert (to_odom.transform.translation.x, to_odom.transform.translation.y, to_odom.transform.rotation.w) == \
        (0.0, 0.0, 1.0)
    assert (to_car.header.frame_id, to_car.child_frame_id) == ("odom", "base_link")
    assert (to_car.header.stamp.sec, to_car.header.stamp.nanosec) == (1, 500_000_000)
    assert (to_car.transform.translation.x, to_car.transform.translation.y) == (3.0, -2.0)
    q = to_car.transform.rotation
    assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
    assert math.atan2(2 * q.w * q.z, 1 - 2 * q.z ** 2) == pytest.approx(math.atan2(math.sin(yaw), math.cos(yaw)))
    back = CODEC.decode(CODEC.encode(message, TF.typename), TF.typename)
    assert back.transforms[1].transform.translation.x == 3.0


def test_the_static_transform_places_the_lidar():
    laser, = static_tf_to_ros(CODEC, 0.0, "laser", LIDAR_X).transforms
    assert (laser.header.frame_id, laser.child_frame_id) == ("base_link", "laser")
    assert laser.transform.translation.x == LIDAR_X and laser.transform.rotation.w == 1.0


def test_each_key_its_message_the_static_transform_once():
    converting = profile()
    scan = LaserScan(stamp=0.025, frame_id="lidar", angle_min=-1.0, angle_max=1.0, angle_increment=1.0,
                     scan_time=0.025, range_min=0.1, range_max=10.0, ranges=[1.0, None, 2.0])
    first = converting.convert(keys.SCAN, scan)
    assert [m.topic for m in first] == [TF_STATIC, ros_topics(ROS2)[keys.SCAN]]
    assert first[0].message.transforms[0].child_frame_id == "lidar"  # the scan's own frame
    assert list(first[1].message.ranges) == [1.0, math.inf, 2.0]  # REP 117: no return is +inf
    odom, = converting.convert(keys.ODOM, Odometry(stamp=0.025, speed=2.0, steering_angle=0.2))
    assert odom.message.twist.twist.angular.z == pytest.approx(2.0 * math.tan(0.2) / WHEELBASE)
    drive, = converting.convert(keys.DRIVE_TELEOP, DriveCommand(stamp=0.5, speed=1.0, steering_angle=-0.1,
                                                                 source="teleop"))
    assert drive.topic.name == "/racecar/drive/teleop" and drive.message.header.frame_id == ROS2.drive_frame_id
    clock, = converting.convert(keys.CLOCK, Clock(stamp=2.25))
    assert (clock.message.clock.sec, clock.message.clock.nanosec) == (2, 250_000_000)
    tf, = converting.convert(keys.SIM_STATE, state())
    assert tf.topic == TF


def test_keys_without_a_ros2_message_convert_to_nothing():
    converting = profile()
    mux = MuxStatus(stamp=0.0, active=None, output=DriveCommand(stamp=0.0, speed=0.0, steering_angle=0.0, source="mux"),
                    input_age={})
    for key in (keys.MUX_STATUS, keys.WALL, keys.SAFETY_STATUS, keys.SIM_STATUS, "health/mux", keys.SIM_MAP):
        assert not converting.converts(key)
    assert converting.convert(keys.MUX_STATUS, mux) == []


def test_qos_as_rosbag2_v9_writes_it():
    text = qos_text([qos_profile(1, "transient_local")])
    loaded, = yaml.safe_load(text)
    assert loaded["history"] == "keep_last" and loaded["depth"] == 1 and loaded["durability"] == "transient_local"
    assert loaded["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
    assert list(loaded) == ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
                            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def test_bag_information_counts_and_times():
    scan = TopicCount(ros_topics(ROS2)[keys.SCAN], "RIHS01_x", 3)
    tf = TopicCount(TF, "RIHS01_y", 2)
    info = bag_information([scan, tf], "b_0.mcap", 100, 350, "jazzy")
    assert info["message_count"] == 5 and info["duration"] == {"nanoseconds": 250}
    assert info["starting_time"] == {"nanoseconds_since_epoch": 100} and info["files"][0]["path"] == "b_0.mcap"
    assert info["topics_with_message_count"][1]["topic_metadata"]["offered_qos_profiles"][0]["depth"] == 100
    empty = bag_information([], "e_0.mcap", 0, 0, "jazzy")
    assert empty["message_count"] == 0 and empty["duration"] == {"nanoseconds": 0}


def test_record_profile_ros2_opens_a_bag_and_refuses_an_existing_directory(tmp_path, capsys):
    args = argparse.Namespace(profile=record.ROS2_PROFILE, out=tmp_path / "live", car=None)
    with contextlib.ExitStack() as files:
        opened = record._open(args, files)
        assert isinstance(opened, Ros2Recording)
        opened.finish()
    assert (tmp_path / "live" / "metadata.yaml").is_file()
    with contextlib.ExitStack() as files:
        assert record._open(args, files) == 2
    assert "exists" in capsys.readouterr().err
