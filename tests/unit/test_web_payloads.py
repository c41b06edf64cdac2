"""The web page's payloads (racecar/view/web.py) as the browser gets them, and
the two latest-wins handovers: from the feed's threads to the server's loop,
and from the loop to each browser."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from racecar.view.web import (
    SEND_ORDER,
    LatestHandover,
    Outbox,
    encode,
    hello_payload,
    map_payload,
    obstacles_payload,
    pose_payload,
    scan_payload,
)
from runtime.occupancy import decode_grid, encode_grid
from runtime.params import CarParams, ViewParams, load
from schemas import LaserScan, OccupancyMap, Pose2D, SimStatus, VehicleState

BEAMS = 1081  # the packaged LiDAR's: 270 degrees at 0.25
FIELD_OF_VIEW = math.radians(270)


def _scan(ranges: list[float | None], stamp: float = 1.0) -> LaserScan:
    increment = FIELD_OF_VIEW / (len(ranges) - 1)
    return LaserScan(stamp=stamp, angle_min=-FIELD_OF_VIEW / 2, angle_max=FIELD_OF_VIEW / 2,
                     angle_increment=increment, scan_time=0.025, range_min=0.06, range_max=10.0, ranges=ranges)


def _state(x: float = 1.23456789, y: float = -2.5, yaw: float = 0.7853981634, stamp: float = 2.0) -> VehicleState:
    return VehicleState(stamp=stamp, x=x, y=y, yaw=yaw, speed=1.0, steering_angle=-0.1, collided=False,
                        distance_driven=3.0)


def test_the_map_goes_as_it_is_and_its_png_decodes_to_the_grid():
    occupied = np.zeros((4, 6), dtype=bool)
    occupied[0, :] = True  # the bottom row: a wall
    occupancy = encode_grid("box", occupied, 0.05, Pose2D(x=-1.0, y=-2.0, yaw=0.0))
    payload = json.loads(encode(map_payload(occupancy)))
    assert payload.pop("type") == "map"
    again = OccupancyMap.model_validate(payload)
    assert again == occupancy
    assert (decode_grid(again) == occupied).all()


def test_the_pose_is_the_rear_axle_rounded_and_what_the_car_is_doing():
    payload = pose_payload(_state())
    assert payload["type"] == "pose"
    assert payload["x"] == pytest.approx(1.2346) and payload["y"] == -2.5 and payload["yaw"] == pytest.approx(0.7854)
    assert payload["speed"] == 1.0 and payload["steering_angle"] == -0.1
    assert payload["collided"] is False and payload["stamp"] == 2.0


def test_the_scan_is_thinned_to_at_most_its_beams_each_at_its_own_angle():
    ranges = [1.0 + i / 1000 for i in range(BEAMS)]
    ranges[4] = None  # no return
    ranges[8] = 0.01  # under range_min
    ranges[12] = 30.0  # over range_max
    scan = _scan(ranges)
    max_beams = 360
    payload = scan_payload(scan, max_beams)
    stride = 4  # ceil(1081 / 360)
    assert len(payload["ranges"]) == math.ceil(BEAMS / stride) <= max_beams
    assert payload["ranges"][1:4] == [None, None, None]
    assert payload["angle_increment"] == pytest.approx(scan.angle_increment * stride)
    angles = scan.angles()
    for i in (0, 5, len(payload["ranges"]) - 1):
        assert payload["angle_min"] + i * payload["angle_increment"] == pytest.approx(angles[i * stride])
        assert payload["ranges"][i] == pytest.approx(ranges[i * stride], abs=1e-3)
    assert payload["range_max"] == 10.0


def test_a_small_scan_goes_whole():
    ranges = [2.0] * 91
    assert len(scan_payload(_scan(ranges), 360)["ranges"]) == len(ranges)


def test_hello_carries_the_footprint_round_the_rear_axle_and_the_lidar():
    car, view = load(CarParams), load(ViewParams)
    payload = hello_payload(car, view)
    assert payload["car"]["lidar_x"] == car.lidar_x
    assert payload["car"]["length"] == car.length and payload["car"]["rear_axle_to_back"] == car.rear_axle_to_back
    assert payload["trail_poses"] == view.web_trail_poses


def test_obstacles_come_from_the_sims_status():
    status = SimStatus(stamp=1.0, map="straight_wall", paused=False, time_scale=1.0, realtime_factor=1.0, scans=40,
                       late_commands=0, overruns=0, obstacles=[{"id": 1, "x": 10.0, "y": 1.0, "radius": 0.15}])
    assert obstacles_payload(status)["obstacles"] == [{"x": 10.0, "y": 1.0, "radius": 0.15}]


def test_json_has_no_infinity_a_browser_would_reject():
    text = encode({"ittc": float("inf"), "nested": {"a": [float("nan"), 1.5]}})
    assert json.loads(text) == {"ittc": None, "nested": {"a": [None, 1.5]}}
    assert "Infinity" not in text and "NaN" not in text


def test_the_handover_keeps_the_latest_of_each_key_and_wakes_the_loop_once():
    scheduled = []
    handover = LatestHandover(scheduled.append)
    wake = object()
    for stamp in range(100):
        handover.put("scan", _scan([1.0] * 11, stamp=float(stamp)), wake)
        handover.put("sim/state", _state(stamp=float(stamp)), wake)
    assert scheduled == [wake]  # one wake-up for 200 messages: the node's thread never floods the loop
    latest = handover.take_all()
    assert set(latest) == {"scan", "sim/state"}
    assert latest["scan"].stamp == 99.0 and latest["sim/state"].stamp == 99.0
    assert handover.take_all() == {}
    handover.put("scan", _scan([1.0] * 11, stamp=100.0), wake)
    assert scheduled == [wake, wake]  # taken: the next message wakes it again


def test_a_browsers_outbox_keeps_one_of_each_kind_and_sends_the_map_first():
    outbox = Outbox()
    for i in range(1000):  # a browser that reads nothing while 1000 scans arrive
        outbox.offer("scan", f"scan {i}")
        outbox.offer("pose", f"pose {i}")
    outbox.offer("map", "the map")
    outbox.offer("hello", "hello")
    assert outbox.ready.is_set()
    assert len(outbox.pending) == 4
    assert outbox.replaced == 2 * 999
    assert outbox.take() == ["hello", "the map", "pose 999", "scan 999"]
    assert not outbox.ready.is_set() and outbox.take() == []
    assert SEND_ORDER.index("map") < SEND_ORDER.index("pose")
