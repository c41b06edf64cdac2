"""`racecar bag convert` and `racecar record --profile ros2` (racecar/recording/ros2_bag.py): a recording as
`racecar record` writes it, converted, read back by two ROS 2 readers that are not ours (rosbags'
rosbag2 Reader and typestore, mcap-ros2-support's decoder) field by field, and played by our replay;
bad input refused with one line, nothing left behind."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from racecar.cli import main
from racecar.recording import bags
from racecar.recording.record import Recording
from racecar.recording.ros2_bag import Ros2Recording, convert, profile_for
from runtime import keys
from runtime.params import CarParams, LidarParams, Ros2Params, load
from schemas import Clock, DriveCommand, LaserScan, MuxStatus, Odometry, VehicleState, encode

pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")
# mcap_ros2.reader (read_ros2_messages, the reader ROS 2 users know) warns on import that it is deprecated
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:mcap_ros2.reader")

SCANS = 12
SCAN_PERIOD_S = 0.025  # lidar.yaml's 40 Hz
LOG_START_NS = 1_750_000_000 * 1_000_000_000  # wall clock when it was recorded: Unix time
SPEED = 1.5  # m/s
STEERING = 0.1  # rad
NS = 1_000_000_000
ROS2, CAR, LIDAR = load(Ros2Params), load(CarParams), load(LidarParams)
DRIVE_KEYS = (keys.DRIVE_NAV, keys.DRIVE_SAFETY, keys.DRIVE_TELEOP, keys.DRIVE_OUT)


def scan_at(i: int) -> LaserScan:
    """A scan of the packaged LiDAR with ranges that change along it, one beam with no return."""
    ranges: list[float | None] = [round(1.0 + 0.001 * b + 0.01 * i, 3) for b in range(LIDAR.beams)]
    ranges[7] = None
    return LaserScan(stamp=(i + 1) * SCAN_PERIOD_S, angle_min=LIDAR.angle_min,
                     angle_max=LIDAR.angle_min + LIDAR.angle_increment * (LIDAR.beams - 1),
                     angle_increment=LIDAR.angle_increment, scan_time=SCAN_PERIOD_S, range_min=LIDAR.range_min,
                     range_max=LIDAR.range_max, ranges=ranges)


def state_at(i: int) -> VehicleState:
    t = (i + 1) * SCAN_PERIOD_S
    return VehicleState(stamp=t, x=2.0 + SPEED * t, y=-1.0 + 0.1 * t, yaw=0.3 + 0.05 * i, speed=SPEED,
                        steering_angle=STEERING, collided=False, distance_driven=SPEED * t)


def drive_at(i: int, key: str) -> DriveCommand:
    source = "mux" if key == keys.DRIVE_OUT else key.split("/")[1]
    return DriveCommand(stamp=(i + 1) * SCAN_PERIOD_S, speed=SPEED - 0.01 * i, steering_angle=STEERING + 0.001 * i,
                        source=source)


def samples() -> list[tuple[str, bytes, int]]:
    """What the bus carries in a short run, as `racecar record` gets it (the scan in its binary form),
    with the wall-clock log times; a mux status (no ROS 2 message) with every output."""
    out = []
    for i in range(SCANS):
        log = LOG_START_NS + i * int(SCAN_PERIOD_S * NS)
        t = (i + 1) * SCAN_PERIOD_S
        messages = [(keys.CLOCK, Clock(stamp=t)), (keys.SCAN, scan_at(i)), (keys.SIM_STATE, state_at(i)),
                    (keys.ODOM, Odometry(stamp=t, speed=SPEED, steering_angle=STEERING)),
                    *[(key, drive_at(i, key)) for key in DRIVE_KEYS],
                    (keys.MUX_STATUS, MuxStatus(stamp=t, active="nav_0", output=drive_at(i, keys.DRIVE_OUT),
                                                input_age={"nav_0": 0.0}))]
        out += [(key, encode(message), log + n * 1000) for n, (key, message) in enumerate(messages)]
    return out


def write_recording(path):
    with open(path, "wb") as f:
        recording = Recording(f)
        recording.metadata("params/safety", {"controller": "predictive"})
        for key, payload, log in samples():
            recording.add(key, payload, log)
        recording.finish()
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp("ros2_bag") / "run.mcap")


@pytest.fixture(scope="module")
def bag(recording, tmp_path_factory):
    out = tmp_path_factory.mktemp("converted") / "run_ros2"
    assert main(["bag", "convert", str(recording), str(out), "--profile", "ros2"]) == 0
    return out


def log_times(key: str) -> list[int]:
    return [log for k, _, log in samples() if k == key]


def ros_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


def quaternion_yaw(q) -> float:
    return 2 * math.atan2(q.z, q.w)


# ---------------------------------------------------------------- layout
def test_the_bag_is_laid_out_as_ros2_bag_record_writes_one(bag):
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_ros2_0.mcap"]
    text = (bag / "metadata.yaml").read_text()
    assert "&id" not in text  # every value written out, as rosbag2 writes it: no YAML aliases
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == ROS2.distro
    assert info["relative_file_paths"] == ["run_ros2_0.mcap"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == LOG_START_NS  # the first log time (its clock)
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics[ROS2.scan_topic]["message_count"] == SCANS
    assert topics[ROS2.scan_topic]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    assert topics["/tf_static"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"


def test_the_mcap_has_rosbag2s_profile_schemas_channels_and_metadata(bag):
    from mcap.reader import make_reader

    with open(bag / "run_ros2_0.mcap", "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    scan_schema = next(s for s in summary.schemas.values() if s.name == "sensor_msgs/msg/LaserScan")
    text = scan_schema.data.decode()
    assert text.startswith("std_msgs/Header header\n")
    assert f"{'=' * 80}\nMSG: std_msgs/Header\n" in text and f"{'=' * 80}\nMSG: builtin_interfaces/Time\n" in text
    for channel in summary.channels.values():
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert qos[0]["reliability"] == "reliable", channel.topic
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    assert metadata["rosbag2"]["ROS_DISTRO"] == ROS2.distro
    serialized = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert serialized["message_count"] == summary.statistics.message_count
    assert json.loads(metadata["params/safety"]["controller"]) == "predictive"  # replay --compare's, kept


# --------------------------------------------------------------- rosbags
def test_rosbags_reads_every_field_back(bag):
    from rosbags.rosbag2 import Reader

    codec = profile_for().codec  # the bridge's typestore, ackermann_msgs registered
    with Reader(bag) as reader:
        assert reader.message_count == SCANS * 8 + 1  # 8 topics per scan, /tf_static once
        assert reader.ros_distro == ROS2.distro
        by_topic: dict[str, list] = {}
        for connection, log_time, raw in reader.messages():
            assert connection.msgdef.data, connection.topic  # the definition from the MCAP schema
            message = codec.store.deserialize_cdr(raw, connection.msgtype)
            by_topic.setdefault(connection.topic, []).append((log_time, message))
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {"/scan": "sensor_msgs/msg/LaserScan", "/vesc/odom": "nav_msgs/msg/Odometry",
                     "/clock": "rosgraph_msgs/msg/Clock", "/tf": "tf2_msgs/msg/TFMessage",
                     "/tf_static": "tf2_msgs/msg/TFMessage",
                     "/vesc/high_level/input/nav_0": "ackermann_msgs/msg/AckermannDriveStamped",
                     "/racecar/drive/nav_0": "ackermann_msgs/msg/AckermannDriveStamped",
                     "/racecar/drive/safety": "ackermann_msgs/msg/AckermannDriveStamped",
                     "/racecar/drive/teleop": "ackermann_msgs/msg/AckermannDriveStamped"}
    scans = by_topic[ROS2.scan_topic]
    assert [t for t, _ in scans] == log_times(keys.SCAN)  # log times the recording's
    for i, (_, scan) in enumerate(scans):
        source = scan_at(i)
        assert ros_ns(scan.header.stamp) == round(source.stamp * NS) and scan.header.frame_id == "laser"
        assert scan.angle_min == pytest.approx(source.angle_min, abs=1e-6)
        assert scan.angle_max == pytest.approx(source.angle_max, abs=1e-6)
        expected = np.array([math.inf if r is None else r for r in source.ranges], dtype=np.float32)
        np.testing.assert_array_equal(scan.ranges, expected)  # a beam with no return: +inf (REP 117)
    odometry = [m for _, m in by_topic[ROS2.odom_topic]]
    assert all(m.header.frame_id == "odom" and m.child_frame_id == "base_link" for m in odometry)
    assert odometry[0].twist.twist.linear.x == SPEED
    assert odometry[0].twist.twist.angular.z == pytest.approx(SPEED * math.tan(STEERING) / CAR.wheelbase)
    for topic, key in [(ROS2.drive_topic, keys.DRIVE_OUT), ("/racecar/drive/nav_0", keys.DRIVE_NAV),
                       ("/racecar/drive/safety", keys.DRIVE_SAFETY), ("/racecar/drive/teleop", keys.DRIVE_TELEOP)]:
        drives = by_topic[topic]
        assert [t for t, _ in drives] == log_times(key)
        for i, (_, drive) in enumerate(drives):
            source = drive_at(i, key)
            assert drive.header.frame_id == ROS2.drive_frame_id
            assert ros_ns(drive.header.stamp) == round(source.stamp * NS)
            assert drive.drive.speed == pytest.approx(source.speed, rel=1e-6)  # float32
            assert drive.drive.steering_angle == pytest.approx(source.steering_angle, rel=1e-6)
    for i, (_, tf) in enumerate(by_topic["/tf"]):
        to_odom, to_car = tf.transforms
        state = state_at(i)
        assert (to_odom.header.frame_id, to_odom.child_frame_id) == ("map", "odom")
        assert (to_car.header.frame_id, to_car.child_frame_id) == ("odom", "base_link")
        assert ros_ns(to_car.header.stamp) == round(state.stamp * NS)
        assert (to_car.transform.translation.x, to_car.transform.translation.y) == (state.x, state.y)
        assert quaternion_yaw(to_car.transform.rotation) == pytest.approx(state.yaw)
    (_, static), = by_topic["/tf_static"]
    laser, = static.transforms
    assert (laser.header.frame_id, laser.child_frame_id) == ("base_link", "laser")
    assert laser.transform.translation.x == CAR.lidar_x
    clocks = [m for _, m in by_topic["/clock"]]
    assert [ros_ns(c.clock) for c in clocks] == [round((i + 1) * SCAN_PERIOD_S * NS) for i in range(SCANS)]


# ------------------------------------------------------ mcap-ros2-support
def test_mcap_ros2_decodes_every_message_with_the_bags_own_definitions(bag):
    from mcap_ros2.reader import read_ros2_messages

    decoded = list(read_ros2_messages(str(bag / "run_ros2_0.mcap")))
    assert len(decoded) == SCANS * 8 + 1
    scans = [m for m in decoded if m.channel.topic == ROS2.scan_topic]
    assert [m.log_time_ns for m in scans] == log_times(keys.SCAN)
    first = scans[0].ros_msg
    assert first.header.frame_id == "laser" and first.header.stamp.nanosec == round(SCAN_PERIOD_S * NS)
    assert len(first.ranges) == LIDAR.beams and math.isinf(first.ranges[7])
    assert first.ranges[0] == pytest.approx(scan_at(0).ranges[0], rel=1e-6)
    assert first.angle_min == pytest.approx(LIDAR.angle_min, abs=1e-6)
    drive = next(m.ros_msg for m in decoded if m.channel.topic == ROS2.drive_topic)
    assert drive.drive.speed == pytest.approx(SPEED) and drive.drive.steering_angle == pytest.approx(STEERING)
    tf = next(m.ros_msg for m in decoded if m.channel.topic == "/tf")
    assert tf.transforms[1].transform.translation.x == state_at(0).x
    odom = next(m.ros_msg for m in decoded if m.channel.topic == ROS2.odom_topic)
    assert odom.twist.twist.linear.x == SPEED


# ----------------------------------------------------------------- replay
def no_return_as_nan(scan: LaserScan) -> np.ndarray:
    return np.array([math.nan if r is None else r for r in scan.ranges])


def test_replay_reads_the_bag_back_as_the_recording(bag, recording):
    summary = bags.inspect(bag)  # the directory: its metadata.yaml names the .mcap
    assert summary.kind == bags.CDR and summary.topics == {keys.SCAN: ROS2.scan_topic, keys.ODOM: ROS2.odom_topic}
    assert summary.origin_ns == 0  # our stamps kept, as replaying the recording keeps them
    entries = list(bags.messages(summary, [keys.SCAN, keys.ODOM]))
    original = list(bags.messages(bags.inspect(recording), [keys.SCAN, keys.ODOM]))
    assert [e.key for e in entries] == [e.key for e in original]
    for got, want in zip(entries, original):
        assert got.message.stamp == pytest.approx(want.message.stamp, abs=1e-9)
        if got.key == keys.SCAN:
            np.testing.assert_allclose(no_return_as_nan(got.message), no_return_as_nan(want.message), rtol=1e-6)
            assert got.message.angle_min == pytest.approx(want.message.angle_min, abs=1e-6)
        else:
            assert got.message.speed == want.message.speed
            assert got.message.steering_angle == pytest.approx(want.message.steering_angle)


# -------------------------------------------------------------- skipped
def test_keys_without_a_ros2_message_are_skipped_and_counted(recording, tmp_path, capsys):
    assert main(["bag", "convert", str(recording), str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"skipped {SCANS} messages on 1 keys with no ROS 2 message: mux/status {SCANS}" in out
    assert "/scan" in out and "sensor_msgs/msg/LaserScan" in out


def test_record_profile_ros2_writes_the_same_bag(bag, tmp_path):
    """`racecar record --profile ros2`'s side: the bus's samples straight into a bag, the converted
    recording's but for what JSON loses: a binary scan's NaN (no return) stays NaN, where the JSON
    recording's null is +inf."""

    recorded = Ros2Recording(tmp_path / "live", profile_for())
    recorded.metadata("params/safety", {"controller": "predictive"})
    for sample in samples():
        recorded.add(*sample)
    recorded.add("not/a/key", b"{}", LOG_START_NS)
    recorded.finish()
    assert recorded.skipped == {keys.MUX_STATUS: SCANS} and recorded.unknown == 1
    live, converted = raw_messages(tmp_path / "live" / "live_0.mcap"), raw_messages(bag / "run_ros2_0.mcap")
    assert [(topic, log) for topic, log, _ in live] == [(topic, log) for topic, log, _ in converted]
    codec = profile_for().codec
    for (topic, _, data), (_, _, expected) in zip(live, converted):
        if topic != ROS2.scan_topic:
            assert data == expected, topic
            continue
        got, want = codec.decode(data, "sensor_msgs/msg/LaserScan"), codec.decode(expected, "sensor_msgs/msg/LaserScan")
        assert np.isnan(got.ranges[7]) and np.isinf(want.ranges[7])
        np.testing.assert_array_equal(np.isfinite(got.ranges), np.isfinite(want.ranges))
        finite = np.isfinite(want.ranges)
        np.testing.assert_array_equal(got.ranges[finite], want.ranges[finite])


def raw_messages(path) -> list[tuple[str, int, bytes]]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [(channel.topic, message.log_time, message.data) for _, channel, message in
                make_reader(f).iter_messages(log_time_order=False)]


def test_a_car_files_topics(recording, tmp_path):
    from rosbags.rosbag2 import Reader

    convert(recording, tmp_path / "f1tenth", profile_for("f1tenth"))
    with Reader(tmp_path / "f1tenth") as reader:
        assert {"/scan", "/odom", "/drive"} <= {c.topic for c in reader.connections}


# ------------------------------------------------------------- bad input
def run_convert(capsys, *argv: str) -> tuple[int, str]:
    code = main(["bag", "convert", *argv])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("name, content, reason", [
    ("missing.mcap", None, "no such file"),
    ("notes.mcap", b"these are not the bytes you are looking for\n", "not an MCAP file"),
    ("empty.mcap", b"", "truncated"),
])
def test_a_file_that_is_not_a_recording_is_refused_leaving_nothing(tmp_path, capsys, name, content, reason):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    code, err = run_convert(capsys, str(path), str(tmp_path / "out"))
    assert code == 2 and err.startswith(f"racecar bag convert: {path}: {reason}") and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_a_truncated_recording_is_refused_leaving_nothing(recording, tmp_path, capsys):
    cut = tmp_path / "truncated.mcap"
    data = recording.read_bytes()
    cut.write_bytes(data[:len(data) * 2 // 3])
    code, err = run_convert(capsys, str(cut), str(tmp_path / "out"))
    assert code == 2 and err.startswith(f"racecar bag convert: {cut}: truncated") and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_ros2_bag_is_not_converted_again(bag, tmp_path, capsys):
    code, err = run_convert(capsys, str(bag / "run_ros2_0.mcap"), str(tmp_path / "again"))
    assert code == 2 and "'cdr' messages, not racecar record's JSON" in err and err.count("\n") == 1, err


def test_an_existing_output_is_never_overwritten(recording, bag, capsys):
    before = (bag / "metadata.yaml").read_text()
    code, err = run_convert(capsys, str(recording), str(bag))
    assert code == 2 and "exists" in err and (bag / "metadata.yaml").read_text() == before


def test_a_message_that_does_not_decode_is_counted_naming_its_channel(tmp_path, capsys):
    path = tmp_path / "bad_message.mcap"
    with open(path, "wb") as f:
        recording = Recording(f)
        recording.add(keys.SCAN, encode(scan_at(0)), LOG_START_NS)
        recording.add(keys.SCAN, b'{"stamp": -1}', LOG_START_NS + 1)
        recording.add(keys.ODOM, b'{"stamp": 1.0, "speed": "fast"}', LOG_START_NS + 2)
        recording.add(keys.SCAN, encode(scan_at(1)), LOG_START_NS + 3)
        recording.finish()
    code = main(["bag", "convert", str(path), str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 0 and "Traceback" not in captured.err
    problems = captured.err.splitlines()
    assert len(problems) == 2
    assert problems[0].startswith(f"racecar bag convert: {path}: channel odom: 1 message did not decode")
    assert problems[1].startswith(f"racecar bag convert: {path}: channel scan: 1 message did not decode, left out "
                                  "(first: invalid LaserScan")
    info = yaml.safe_load((tmp_path / "out" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]} == {
        "/tf_static": 1, ROS2.scan_topic: 2}
