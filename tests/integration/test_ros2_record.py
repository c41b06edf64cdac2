"""`racecar record --profile ros2` on the real stack, beside `racecar record` of the same run: the
bag rosbags reads has every topic, the scans the JSON recording (converted by `racecar bag
convert`) has, beam for beam, and a /tf that follows the sim's pose."""
from __future__ import annotations

import math

import numpy as np
import pytest

from racecar.recording import bags
from racecar.recording.ros2_bag import convert, profile_for
from runtime import keys
from runtime.params import Ros2Params, load
from tests.integration.test_replay import paused_stack, recorded

pytest.importorskip("rosbags")

RECORD_S = 2.0  # sim seconds: 80 scans
RUN_TIMEOUT_S = 60.0
ROS2 = load(Ros2Params)
MIN_COMMON = 0.9  # of the live bag's scans, those the JSON recording has too


def by_topic(path) -> dict[str, list]:
    from rosbags.rosbag2 import Reader

    codec = profile_for().codec
    out: dict[str, list] = {}
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(codec.store.deserialize_cdr(raw, connection.msgtype))
    return out


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def test_a_live_ros2_recording_matches_the_converted_json_one(tmp_path):
    live, json_file = tmp_path / "live_ros2", tmp_path / "run.mcap"
    with paused_stack(tmp_path / "logs") as (stack, monitor):
        with recorded(json_file, stack.spec.endpoint), recorded(live, stack.spec.endpoint, "--profile", "ros2"):
            assert monitor.sim_control(keys.SIM_RESUME).ok
            monitor.wait_for(lambda: monitor.states and monitor.states[-1].stamp >= RECORD_S, RUN_TIMEOUT_S,
                             f"{RECORD_S} s of sim time")
    done = convert(json_file, tmp_path / "converted", profile_for())
    assert done.skipped[keys.WALL] > 0 and not done.undecodable  # perception's answers: no ROS 2 message
    recorded_live, converted = by_topic(live), by_topic(tmp_path / "converted")
    expected = {ROS2.scan_topic, ROS2.odom_topic, ROS2.drive_topic, "/racecar/drive/nav_0", "/clock", "/tf",
                "/tf_static"}
    assert expected <= set(recorded_live) and expected <= set(converted)
    # The JSON recorder stops last (so has more), and Zenoh may drop a message to one recorder on a
    # loaded machine: the scans both have must agree
    live_scans = {stamp_ns(s.header): s for s in recorded_live[ROS2.scan_topic]}
    common = [s for s in converted[ROS2.scan_topic] if stamp_ns(s.header) in live_scans]
    assert len(common) >= MIN_COMMON * len(live_scans) > 0
    for scan in common:
        other = live_scans[stamp_ns(scan.header)]
        finite = np.isfinite(scan.ranges)
        np.testing.assert_array_equal(finite, np.isfinite(other.ranges))  # no return: +inf or NaN, never a range
        np.testing.assert_array_equal(scan.ranges[finite], other.ranges[finite])
        assert (scan.angle_min, scan.angle_max) == (other.angle_min, other.angle_max)
    poses = [(t.transforms[1].transform.translation.x, t.transforms[1].transform.translation.y)
             for t in recorded_live["/tf"]]
    driven = sum(math.dist(a, b) for a, b in zip(poses, poses[1:]))
    assert driven > 0.5  # the car drove, and /tf followed it
    summary = bags.inspect(live)  # replay reads it back: our stamps kept
    assert summary.kind == bags.CDR and summary.origin_ns == 0 and summary.counts[keys.SCAN] == len(live_scans)
