"""Reading recordings for `racecar replay` (racecar/recording/bags.py): ours and ROS 2 bags as our messages;
a damaged, truncated, foreign, missing or scan-less file refused with one line and exit 2."""
from __future__ import annotations

import math

import pytest

from racecar.cli import main
from racecar.recording import bags
from racecar.recording.record import Recording
from runtime import keys
from runtime.params import CarParams, load
from schemas import LaserScan, Odometry, decode, encode
from tests.replay_helpers import BAG_RATE_HZ, BAG_SPEED, BAG_YAW_RATE, write_core_recording, write_ros2_bag

pytest.importorskip("mcap_ros2")

CORE_S = 1.0  # sim seconds of the pure cores' recording: 40 scans
BAG_SCANS = 20


@pytest.fixture(scope="module")
def core_recording(tmp_path_factory):
    return write_core_recording(tmp_path_factory.mktemp("replay") / "core.mcap", CORE_S)


def test_our_recording_reads_back_as_recorded(core_recording):
    summary = bags.inspect(core_recording)
    assert summary.kind == bags.JSON and summary.has_clock
    assert summary.counts[keys.SCAN] == 40 and summary.counts[keys.ODOM] == 40
    assert summary.params("safety")["controller"] == "predictive"
    entries = list(bags.messages(summary, [keys.SCAN, keys.ODOM, keys.CLOCK]))
    assert all(e.message is not None for e in entries)
    assert [e.key for e in entries][:4] == [keys.CLOCK, keys.CLOCK, keys.SCAN, keys.ODOM]  # as written
    assert [e.log_time for e in entries] == sorted(e.log_time for e in entries)


def test_a_ros2_bag_reads_as_our_scans_odometry_and_clock(tmp_path):
    bag = write_ros2_bag(tmp_path / "car.mcap", BAG_SCANS)
    summary = bags.inspect(bag)
    assert summary.kind == bags.CDR and not summary.has_clock
    assert summary.topics == {keys.SCAN: "/scan", keys.ODOM: "/odom"}
    entries = list(bags.messages(summary, [keys.SCAN, keys.ODOM, keys.CLOCK], time_scale=2.0))
    scans = [e.message for e in entries if e.key == keys.SCAN]
    odometry = [e.message for e in entries if e.key == keys.ODOM]
    clocks = [e.message for e in entries if e.key == keys.CLOCK]
    assert len(scans) == len(odometry) == len(clocks) == BAG_SCANS
    assert [s.stamp for s in scans] == pytest.approx([i / BAG_RATE_HZ for i in range(BAG_SCANS)])
    assert [c.stamp for c in clocks] == [s.stamp for s in scans] and clocks[0].time_scale == 2.0
    scan = scans[0]
    assert isinstance(scan, LaserScan) and scan.stamp == 0.0 and scan.frame_id == "laser"
    assert len(scan.ranges) == LaserScan.beam_count(scan.angle_min, scan.angle_max, scan.angle_increment)
    assert None in scan.ranges  # inf and NaN: no return, as JSON carries it
    assert all(r is None or math.isfinite(r) for r in scan.ranges)
    decode(LaserScan, encode(scan))  # it goes on the wire as it is
    assert isinstance(odometry[0], Odometry) and odometry[0].speed == BAG_SPEED
    wheelbase = load(CarParams).wheelbase  # the yaw rate back to the steering angle
    assert math.tan(odometry[0].steering_angle) * BAG_SPEED / wheelbase == pytest.approx(BAG_YAW_RATE, rel=0.01)


def test_a_clockwise_scanner_and_vesc_odometry(tmp_path):
    plain = list(bags.messages(bags.inspect(write_ros2_bag(tmp_path / "a.mcap", 2)), [keys.SCAN]))
    summary = bags.inspect(write_ros2_bag(tmp_path / "b.mcap", 2, odom_topic="/vesc/odom", clockwise=True))
    assert summary.topics[keys.ODOM] == "/vesc/odom"
    turned = list(bags.messages(summary, [keys.SCAN]))
    assert turned[0].message.angle_increment > 0
    assert turned[0].message.ranges == plain[0].message.ranges
    assert turned[0].message.angle_min == pytest.approx(plain[0].message.angle_min, abs=1e-6)


def test_an_undecodable_message_is_counted_not_fatal(tmp_path):
    path = tmp_path / "bad_message.mcap"
    good = LaserScan(stamp=0.0, angle_min=-1.0, angle_max=1.0, angle_increment=1.0, scan_time=0.025,
                     range_min=0.1, range_max=10.0, ranges=[1.0, 2.0, 3.0])
    with open(path, "wb") as f:
        recording = Recording(f)
        recording.add(keys.SCAN, encode(good), 1)
        recording.add(keys.SCAN, b'{"stamp": -1}', 2)
        recording.add(keys.SCAN, encode(good.model_copy(update={"stamp": 0.025})), 3)
        recording.finish()
    entries = list(bags.messages(bags.inspect(path), [keys.SCAN]))
    assert [e.message is None for e in entries] == [False, True, False]
    assert "invalid LaserScan" in entries[1].error


def run_replay(capsys, *argv: str) -> tuple[int, str]:
    code = main(["replay", *argv])
    return code, capsys.readouterr().err


def test_a_corrupted_recording_is_refused_with_one_line(core_recording, tmp_path, capsys):
    data = bytearray(core_recording.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 16] = bytes(b ^ 0xFF for b in data[middle:middle + 16])
    bad = tmp_path / "corrupted.mcap"
    bad.write_bytes(bytes(data))
    code, err = run_replay(capsys, str(bad), "--compare")
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"racecar replay: {bad}: corrupted") and "Traceback" not in err


def test_a_truncated_recording_is_refused_with_one_line(core_recording, tmp_path, capsys):
    data = core_recording.read_bytes()
    cut = tmp_path / "truncated.mcap"
    cut.write_bytes(data[:len(data) // 2])
    code, err = run_replay(capsys, str(cut))
    assert code == 2 and err == f"racecar replay: {cut}: truncated: the file ends inside a record, before the MCAP " \
                                "footer\n"


@pytest.mark.parametrize("name, content, reason", [
    ("missing.mcap", None, "no such file"),
    ("notes.mcap", b"these are not the bytes you are looking for\n", "not an MCAP file"),
    ("empty.mcap", b"", "truncated"),
])
def test_a_file_that_is_not_a_recording_is_refused(tmp_path, capsys, name, content, reason):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    code, err = run_replay(capsys, str(path))
    assert code == 2 and err.startswith(f"racecar replay: {path}: {reason}") and err.count("\n") == 1, err


def test_a_bag_without_scans_is_refused(tmp_path, capsys):
    from mcap_ros2.writer import Writer

    from tests.replay_helpers import ODOMETRY_MSG

    path = tmp_path / "odom_only.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY_MSG)
        writer.write_message("/odom", schema, {"header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "odom"}},
                             log_time=1)
        writer.finish()
    code, err = run_replay(capsys, str(path))
    assert code == 2 and "without a sensor_msgs/msg/LaserScan channel" in err and err.count("\n") == 1, err
    ours = tmp_path / "no_scan.mcap"
    with open(ours, "wb") as f:
        recording = Recording(f)
        recording.add(keys.ODOM, encode(Odometry(stamp=0.0, speed=0.0, steering_angle=0.0)), 1)
        recording.finish()
    code, err = run_replay(capsys, str(ours))
    assert code == 2 and err == f"racecar replay: {ours}: no scan channel: nothing to replay\n"
