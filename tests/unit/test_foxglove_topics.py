"""Unit tests of racecar/view/foxglove_topics.py, the one conversion the live Foxglove view and
`racecar record` share: the same messages in make byte-identical Foxglove messages out of both
(the live view's captured by an MCAP sink on its own context, the recorder's read from its file);
the map is drawn once and again only when it changes; bad input is counted, never fatal; replay
and `racecar bag convert` read a recording with the view's channels as they read one without."""
from __future__ import annotations

import io
import math
from collections import defaultdict

import numpy as np
import pytest

from runtime import keys
from runtime.occupancy import encode_grid
from runtime.params import CarParams, PerceptionParams, load
from schemas import (
    DriveCommand,
    FollowerStatus,
    LaserScan,
    MuxStatus,
    Odometry,
    Pose2D,
    SafetyStatus,
    VehicleState,
    WallEstimate,
    WallLine,
    encode,
)

pytest.importorskip("foxglove")
make_reader = pytest.importorskip("mcap.reader").make_reader
import foxglove  # noqa: E402 (after the skip)

from racecar.recording import bags  # noqa: E402
from racecar.recording.record import Recording, view_topics  # noqa: E402
from racecar.view import foxglove_topics as topics  # noqa: E402
from racecar.view.foxglove_live import FoxgloveLive  # noqa: E402

CAR = load(CarParams)
SEED_REACH = load(PerceptionParams).max_fit_range
SCANS = 5
SCAN_PERIOD_S = 0.025
BEAMS = 9
RECEIVED_NS = 1_700_000_000_000_000_000  # a wall-clock arrival time, as the recorder's tap stamps it
ARRIVAL_GAP_NS = 1_000_000


def occupancy(name: str = "t"):
    occupied = np.zeros((4, 6), dtype=bool)
    occupied[0, :] = True
    return encode_grid(name, occupied, 0.5, Pose2D(x=-1.0, y=-1.0, yaw=0.0))


def run(n: int = SCANS) -> list[tuple[str, object]]:
    """A short drive's messages on their keys, in the order a stack publishes them."""
    out: list[tuple[str, object]] = [(keys.SIM_MAP, occupancy())]
    for i in range(n):
        t = (i + 1) * SCAN_PERIOD_S
        drive = DriveCommand(stamp=t, speed=1.0, steering_angle=0.05 * i, source="nav_0")
        out += [
            (keys.SCAN, LaserScan(stamp=t, angle_min=-1.0, angle_max=1.0, angle_increment=0.25, scan_time=0.025,
                                  range_min=0.1, range_max=10.0, ranges=[1.0 + i, None, 2.0, 20.0, 3.0, 1.5, 2.5,
                                                                         0.05, 4.0][:BEAMS])),
            (keys.SIM_STATE, VehicleState(stamp=t, x=0.1 * i, y=-0.2, yaw=0.01 * i, speed=1.0, steering_angle=0.0,
                                          collided=False, distance_driven=0.1 * i, wall_distance_left=1.2,
                                          wall_distance_right=0.8)),
            (keys.ODOM, Odometry(stamp=t, speed=1.0, steering_angle=0.0)),
            (keys.WALL, WallEstimate(stamp=t, right=WallLine(distance=0.8, slope=0.0, intercept=-0.8, angle=0.0,
                                                             points=40, rms_residual=0.01))),
            (keys.FOLLOWER_STATUS, FollowerStatus(stamp=t, controller="pursuit", side=-1, desired_distance=0.8,
                                                  estimated_distance=0.81, speed=1.0, steering_angle=0.0,
                                                  mode="follow", path=[(0.0, 0.0), (0.5, 0.02)])),
            (keys.DRIVE_NAV, drive),
            (keys.MUX_STATUS, MuxStatus(stamp=t, active="nav_0", output=drive, input_age={"nav_0": 0.01})),
            (keys.DRIVE_OUT, drive),
            (keys.SAFETY_STATUS, SafetyStatus(stamp=t, controller="predictive", engaged=False, reason="clear",
                                              stop_distance=0.4)),
        ]
    return out


def record(messages, topic_conversion=None) -> io.BytesIO:
    """The messages through `racecar record`'s Recording, as their payloads came off the bus."""
    out = io.BytesIO()
    recording = Recording(out, topic_conversion if topic_conversion is not None else view_topics())
    for i, (key, message) in enumerate(messages):
        model = type(message) if key == keys.SIM_MAP else None
        recording.add(key, encode(message), RECEIVED_NS + i * ARRIVAL_GAP_NS, model)
    recording.finish()
    out.seek(0)
    return out


def by_topic(stream) -> dict[str, list]:
    """topic -> [(schema name, schema encoding, message encoding, log time, data)]."""
    out = defaultdict(list)
    for schema, channel, message in make_reader(stream).iter_messages():
        out[channel.topic].append((schema.name, schema.encoding, channel.message_encoding, message.log_time,
                                   message.data))
    return out


def test_the_live_view_and_the_recorder_make_identical_foxglove_messages(tmp_path):
    messages = run()
    captured = tmp_path / "live.mcap"
    live = FoxgloveLive("127.0.0.1", 0)
    try:
        with foxglove.open_mcap(captured, context=live.context):  # a sink on every channel: everything is built
            for key, message in messages:
                live.take(key, message)
        grid = live.grid
    finally:
        live.close()
    with open(captured, "rb") as f:
        sent = by_topic(f)
    written = by_topic(record(messages))
    view_topics_written = {t for t in written if t.startswith("/")}
    # The map goes out through the live view's latch (whenever a client subscribes): compared apart.
    assert set(sent) - {topics.MAP_TOPIC} == view_topics_written - {topics.MAP_TOPIC}
    assert [data for *_, data in written[topics.MAP_TOPIC]] == [grid.encode()]
    for name in view_topics_written - {topics.MAP_TOPIC}:
        assert [data for *_, data in sent[name]] == [data for *_, data in written[name]], name
        assert {(s, e, m) for s, e, m, *_ in sent[name]} == {(s, e, m) for s, e, m, *_ in written[name]}, name
    assert {t: written[t][0][0] for t in topics.DRAWN_TOPICS} == {
        topics.MAP_TOPIC: "foxglove.Grid", topics.SCAN_TOPIC: "foxglove.LaserScan",
        topics.TF_TOPIC: "foxglove.FrameTransforms", **{t: "foxglove.SceneUpdate" for t in (
            topics.CAR_TOPIC, topics.WALLS_TOPIC, topics.PATH_TOPIC, topics.SWEEP_TOPIC)}}


def test_the_recorders_foxglove_messages_are_logged_when_their_key_was():
    written = by_topic(record(run()))
    raw_scans = [log_time for *_, log_time, _ in written[keys.SCAN]]
    assert [log_time for *_, log_time, _ in written[topics.SCAN_TOPIC]] == raw_scans
    states = [log_time for *_, log_time, _ in written[keys.SIM_STATE]]
    assert [log_time for *_, log_time, _ in written[topics.TF_TOPIC]] == states
    assert [log_time for *_, log_time, _ in written[topics.topic(keys.SIM_STATE)]] == states
    # The scan goes as drawn only: /scan is the LaserScan alone, no JSON copy beside it.
    assert {name for name, *_ in written[topics.SCAN_TOPIC]} == {"foxglove.LaserScan"}
    assert all(encoding == "protobuf" for name in topics.DRAWN_TOPICS for _, _, encoding, *_ in written[name])


def test_the_map_is_drawn_once_and_again_when_it_changes():
    conversion = view_topics()
    first = conversion.messages(keys.SIM_MAP, occupancy("a"))
    assert [m.topic for m in first] == [topics.MAP_TOPIC]
    assert conversion.messages(keys.SIM_MAP, occupancy("a")) == []
    assert [m.topic for m in conversion.messages(keys.SIM_MAP, occupancy("b"))] == [topics.MAP_TOPIC]


def test_a_topic_not_wanted_is_not_built():
    conversion = view_topics()
    state = dict(run(1))[keys.SIM_STATE]
    assert [m.topic for m in conversion.messages(keys.SIM_STATE, state, lambda t: t == topics.TF_TOPIC)] == [
        topics.TF_TOPIC]


def test_bad_input_is_counted_and_the_key_still_recorded():
    out = io.BytesIO()
    recording = Recording(out, view_topics())
    bad_map = occupancy().model_copy(update={"width": 7})  # not the PNG's size: cannot be drawn
    recording.add(keys.SIM_MAP, encode(bad_map), RECEIVED_NS, type(bad_map))
    recording.add(keys.SIM_STATE, b'{"stamp": "soon"}', RECEIVED_NS + ARRIVAL_GAP_NS)  # not a VehicleState
    recording.finish()
    assert (recording.messages, recording.undrawn, recording.drawn) == (2, 2, 0)


def test_raw_only_has_the_keys_alone():
    out = io.BytesIO()
    recording = Recording(out)
    for i, (key, message) in enumerate(run(2)):
        recording.add(key, encode(message), RECEIVED_NS + i, type(message) if key == keys.SIM_MAP else None)
    recording.finish()
    out.seek(0)
    assert not any(t.startswith("/") for t in by_topic(out))


def test_replay_and_bag_convert_ignore_the_view_channels(tmp_path):
    from racecar.recording.ros2_bag import convert, profile_for

    path = tmp_path / "run.mcap"
    path.write_bytes(record(run()).getvalue())
    summary = bags.inspect(path)
    assert summary.kind == bags.JSON and keys.SCAN in summary.topics
    assert not any(t.startswith("/") for t in summary.topics)
    scans = [e.message for e in bags.messages(summary, [keys.SCAN])]
    assert len(scans) == SCANS and all(s is not None for s in scans)
    assert math.isclose(scans[-1].stamp, SCANS * SCAN_PERIOD_S)
    done = convert(path, tmp_path / "bag", profile_for())
    assert not done.undecodable and not any(t.startswith("/") for t in done.skipped)
    assert done.written[load_scan_topic()] == SCANS


def load_scan_topic() -> str:
    from runtime.params import Ros2Params

    return load(Ros2Params).scan_topic
