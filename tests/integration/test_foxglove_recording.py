"""`racecar record` of a short real run carries the live Foxglove view's topics beside the keys:
/scan, /tf, /map and the scene entities in Foxglove's well-known protobuf schemas (decoded here
with the FileDescriptorSets the file carries, as Foxglove decodes them), the scan's ranges and
the car's pose those of the keys logged at the same time, the map once, every topic the packaged
layout names; replay reads the file as before; --raw-only leaves the view's topics out."""
from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from racecar.recording import bags
from runtime import keys
from schemas import LaserScan, OccupancyMap, VehicleState, decode
from tests.integration.test_replay import paused_stack, recorded

pytest.importorskip("foxglove")
make_reader = pytest.importorskip("mcap.reader").make_reader
descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
from google.protobuf import descriptor_pool, message_factory  # noqa: E402 (after the skip)

from racecar.view import foxglove_topics as topics  # noqa: E402

RECORD_S = 2.0  # sim seconds: 80 scans
RUN_TIMEOUT_S = 60.0
MIN_SCANS = 40  # of the 80, those the recording must have (a loaded machine drops some)
LAYOUT = Path(topics.__file__).parent / "layout.json"
EXACT = 1e-9
SCENE_TOPICS = (topics.CAR_TOPIC, topics.WALLS_TOPIC, topics.PATH_TOPIC, topics.SWEEP_TOPIC)


class ProtobufDecoder:
    """Protobuf messages through the schema the file carries (a FileDescriptorSet), a class per schema."""

    def __init__(self) -> None:
        self._classes: dict[int, type] = {}

    def __call__(self, schema, data: bytes):
        if schema.id not in self._classes:
            pool = descriptor_pool.DescriptorPool()
            for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                pool.Add(file)
            self._classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
        return self._classes[schema.id].FromString(data)


def read(path: Path) -> tuple[dict[str, tuple[str, str, str]], dict[str, list[tuple[int, object]]]]:
    """The file's channels (topic -> schema name, schema encoding, message encoding) and messages
    (topic -> [(log time, decoded)]): protobuf decoded, JSON parsed, our keys as our messages."""
    decoded = ProtobufDecoder()
    channels, messages = {}, defaultdict(list)
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            channels[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            if channel.message_encoding == "protobuf":
                value = decoded(schema, message.data)
            elif channel.topic == keys.SIM_MAP:  # a query's reply, not a published key
                value = decode(OccupancyMap, message.data)
            elif bags.is_ours(channel.topic):
                value = decode(keys.message_type(channel.topic), message.data)
            else:
                value = json.loads(message.data)
            messages[channel.topic].append((message.log_time, value))
    return channels, messages


def layout_topics() -> set[str]:
    """Every topic the packaged Foxglove layout names: the 3D panel's and those its paths start with."""
    layout = json.loads(LAYOUT.read_text())
    named = set()
    for panel in layout["configById"].values():
        named |= set(panel.get("topics", {}))
        paths = [p["value"] for p in panel.get("paths", [])] + [panel.get("path"), panel.get("topicPath")]
        named |= {p.split(".")[0] for p in paths if p}
    return named


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> tuple[Path, Path]:
    """2 s of the real stack driving, recorded twice at once: as it comes, and --raw-only."""
    base = tmp_path_factory.mktemp("foxglove_recording")
    full, raw = base / "run.mcap", base / "raw.mcap"
    with paused_stack(base / "logs") as (stack, monitor):
        with recorded(full, stack.spec.endpoint), recorded(raw, stack.spec.endpoint, "--raw-only"):
            assert monitor.sim_control(keys.SIM_RESUME).ok
            monitor.wait_for(lambda: monitor.states and monitor.states[-1].stamp >= RECORD_S, RUN_TIMEOUT_S,
                             f"{RECORD_S} s of sim time")
    return full, raw


def test_the_recording_has_the_live_views_topics_with_foxglove_schemas(recordings):
    channels, messages = read(recordings[0])
    assert channels[topics.SCAN_TOPIC] == ("foxglove.LaserScan", "protobuf", "protobuf")
    assert channels[topics.TF_TOPIC] == ("foxglove.FrameTransforms", "protobuf", "protobuf")
    assert channels[topics.MAP_TOPIC] == ("foxglove.Grid", "protobuf", "protobuf")
    assert all(channels[t] == ("foxglove.SceneUpdate", "protobuf", "protobuf") for t in SCENE_TOPICS)
    assert channels[topics.ERRORS_TOPIC] == ("ViewErrors", "jsonschema", "json")
    assert len(messages[topics.MAP_TOPIC]) == len(messages[keys.SIM_MAP]) == 1  # latched: once, at the start
    assert messages[topics.MAP_TOPIC][0][0] == messages[keys.SIM_MAP][0][0]
    grid = messages[topics.MAP_TOPIC][0][1]
    occupancy = messages[keys.SIM_MAP][0][1]
    assert (grid.column_count, grid.frame_id, len(grid.data)) == (occupancy.width, "map",
                                                                 occupancy.width * occupancy.height * grid.cell_stride)
    assert set(topics.json_topic_schemas()) <= set(channels)
    assert layout_topics() <= set(channels), "the layout names a topic the recording lacks"
    assert {e.id for _, update in messages[topics.CAR_TOPIC] for e in update.entities} == {"car"}


def test_the_scan_and_the_pose_are_the_keys_at_the_same_log_time(recordings):
    _, messages = read(recordings[0])
    raw_scans: dict[int, LaserScan] = dict(messages[keys.SCAN])
    assert len(raw_scans) >= MIN_SCANS
    drawn = dict(messages[topics.SCAN_TOPIC])
    assert drawn.keys() == raw_scans.keys()  # each drawn scan logged when its key's was, none missing
    for log_time, scan in raw_scans.items():
        fox = drawn[log_time]
        np.testing.assert_array_equal(np.array(fox.ranges), scan.ranges_array())  # NaN where invalid, both
        assert (fox.frame_id, fox.start_angle, fox.end_angle) == (scan.frame_id, scan.angle_min, scan.angle_max)
        assert fox.timestamp.seconds + fox.timestamp.nanos * 1e-9 == pytest.approx(scan.stamp, abs=EXACT)
    states: dict[int, VehicleState] = dict(messages[keys.SIM_STATE])
    transforms = dict(messages[topics.TF_TOPIC])
    assert transforms.keys() == states.keys() and len(states) >= MIN_SCANS
    for log_time, state in states.items():
        base = {(t.parent_frame_id, t.child_frame_id): t for t in transforms[log_time].transforms}[("map", "base_link")]
        yaw = 2 * math.atan2(base.rotation.z, base.rotation.w)
        assert (base.translation.x, base.translation.y) == (state.x, state.y)
        assert math.remainder(yaw - state.yaw, math.tau) == pytest.approx(0.0, abs=EXACT)


def test_replay_reads_it_and_raw_only_leaves_the_view_out(recordings):
    full, raw = recordings
    summary = bags.inspect(full)
    assert summary.kind == bags.JSON and not any(t.startswith("/") for t in summary.topics)
    assert summary.counts[keys.SCAN] >= MIN_SCANS
    assert sum(e.message is not None for e in bags.messages(summary, [keys.SCAN, keys.ODOM])) > MIN_SCANS
    raw_channels, raw_messages = read(raw)
    assert raw_channels and not any(t.startswith("/") for t in raw_channels)
    full_scans, raw_scans = summary.counts[keys.SCAN], len(raw_messages[keys.SCAN])
    # Per recorded scan, as the two recorders started and stopped a little apart.
    overhead = (full.stat().st_size / full_scans) / (raw.stat().st_size / raw_scans) - 1
    print(f"\n{full.stat().st_size} bytes ({full_scans} scans) with the view's topics, {raw.stat().st_size} "
          f"({raw_scans}) raw only: +{overhead:.0%} per scan")
