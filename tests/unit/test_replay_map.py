"""What `racecar replay` adds for the views, without a bus: the recording's map read back (the
first `sim/map` message; none in a ROS 2 bag; an undecodable one reported, never fatal), the
choice to answer `sim/map` with it or leave it to a live sim, the ground truth (sim/state)
replayed by default when recorded, and the replay role's grants for both."""
from __future__ import annotations

import numpy as np
import pytest

from racecar.recording import bags
from racecar.recording.record import Recording
from racecar.recording.replay import DEFAULT_KEYS, default_keys, map_to_answer
from runtime import keys
from runtime.access import REPLAY, grants
from runtime.occupancy import encode_grid
from schemas import LaserScan, OccupancyMap, Pose2D, VehicleState, encode
from tests.replay_helpers import write_ros2_bag

pytest.importorskip("mcap_ros2")

GRID_CELLS = (4, 6)  # rows, cols: a map small enough to read, not square (rows and columns not swapped)
RESOLUTION_M = 0.05
BAG_SCANS = 2
SCAN = LaserScan(stamp=0.0, frame_id="laser", angle_min=-1.0, angle_max=1.0, angle_increment=1.0, time_increment=0.0,
                 scan_time=0.025, range_min=0.06, range_max=30.0, ranges=[1.0, 2.0, 3.0])
STATE = VehicleState(stamp=0.0, x=1.0, y=2.0, yaw=0.5, speed=1.0, steering_angle=0.0, collided=False,
                     distance_driven=0.0)
NOT_A_MAP = b'{"name": 3}'  # JSON, as recordings carry the map, but no OccupancyMap


def a_map(name: str) -> OccupancyMap:
    occupied = np.zeros(GRID_CELLS, dtype=bool)
    occupied[0, :] = True  # a wall along the bottom
    return encode_grid(name, occupied, RESOLUTION_M, Pose2D(x=-1.0, y=-0.5))


def write(path, *maps: bytes, state: bool = True):
    """A recording as `racecar record` writes one: the maps first (as asked at its start and on a
    change), then a scan and, if `state`, the sim's ground truth."""
    with open(path, "wb") as f:
        recording = Recording(f)
        log_ns = 0
        for payload in maps:
            log_ns += 1
            recording.add(keys.SIM_MAP, payload, log_ns, OccupancyMap)
        recording.add(keys.SCAN, encode(SCAN), log_ns + 1)
        if state:
            recording.add(keys.SIM_STATE, encode(STATE), log_ns + 2)
        recording.finish()
    return bags.inspect(path)


def test_the_first_recorded_map_is_read_back_equal(tmp_path):
    first, later = a_map("builtin:loop"), a_map("builtin:corridor")
    summary = write(tmp_path / "run.mcap", encode(first), encode(later))
    assert summary.maps == 2 and keys.SIM_MAP not in summary.topics  # a query's reply: never published
    entry = bags.first_map(summary)
    assert entry is not None and entry.message == first


def test_no_map_in_a_recording_without_one_nor_in_a_ros2_bag(tmp_path):
    assert bags.first_map(write(tmp_path / "run.mcap")) is None
    assert bags.first_map(bags.inspect(write_ros2_bag(tmp_path / "car.mcap", BAG_SCANS))) is None


def test_an_undecodable_map_is_reported_not_fatal(tmp_path):
    entry = bags.first_map(write(tmp_path / "run.mcap", NOT_A_MAP))
    assert entry is not None and entry.message is None and entry.error
    occupancy, note = map_to_answer(entry, sim_answers=False)
    assert occupancy is None and "does not decode" in note


def test_the_recorded_map_is_answered_unless_a_sim_answers(tmp_path):
    recorded = bags.first_map(write(tmp_path / "run.mcap", encode(a_map("builtin:loop"))))
    occupancy, note = map_to_answer(recorded, sim_answers=False)
    assert occupancy == recorded.message and "answering sim/map" in note and "6x4 cells" in note
    occupancy, note = map_to_answer(recorded, sim_answers=True)
    assert occupancy is None and "leaves the map to it" in note
    occupancy, note = map_to_answer(None, sim_answers=False)
    assert occupancy is None and "no map in the file" in note


def test_the_ground_truth_is_replayed_by_default_when_recorded(tmp_path):
    assert default_keys(write(tmp_path / "with.mcap")) == [*DEFAULT_KEYS, keys.SIM_STATE]
    assert default_keys(write(tmp_path / "without.mcap", state=False)) == list(DEFAULT_KEYS)
    assert default_keys(bags.inspect(write_ros2_bag(tmp_path / "car.mcap", BAG_SCANS))) == list(DEFAULT_KEYS)


def test_the_replay_role_may_answer_and_ask_the_map_and_publish_the_ground_truth():
    table = grants()
    replay = table[REPLAY]
    assert keys.SIM_MAP in replay.answers and keys.SIM_MAP in replay.queries  # asks first whether a sim answers
    assert keys.SIM_STATE in replay.publishes
    assert {role for role, g in table.items() if keys.SIM_MAP in g.answers} == {"sim", REPLAY}
    assert not any(k.startswith("drive/") for k in replay.publishes)  # still never drives
