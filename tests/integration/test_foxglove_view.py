"""`racecar view`'s Foxglove server, end to end: the stack, the view as its own
process, and a client speaking the Foxglove WebSocket protocol (what the
Foxglove app does) that decodes what it receives with the schemas the server
advertises and checks it against the bus and the sim's ground truth."""
from __future__ import annotations

import base64
import json
import math
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from racecar.stack.launch import free_port, wait_for_port
from runtime import keys
from runtime.occupancy import decode_grid
from runtime.params import CarParams, LidarParams, load
from schemas import LaserScan, OccupancyMap
from tests.integration.view_process import interrupt

websockets_sync = pytest.importorskip("websockets.sync.client")
pytest.importorskip("foxglove")
descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
from google.protobuf import descriptor_pool, message_factory  # noqa: E402 (after the skip)

# The sdk's protocol is Foxglove's WebSocket protocol under its current name; the app offers both.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA, TIME = 0x01, 0x02  # binary opcodes, server to client
START_TIMEOUT_S = 30.0  # the view's process: Python, zenoh and the sdk imported, the session opened (a loaded machine)
RECEIVE_TIMEOUT_S = 20.0  # a message the stack sends at 40 Hz, through a loaded machine
DRIVE_CHECK_S = 1.0  # sim seconds between the two transforms compared
MIN_MOVE_M = 0.5  # at 1 m/s for DRIVE_CHECK_S, with a slow start
RANGE_TOLERANCE = 1e-9  # ranges go through JSON and protobuf doubles: equal but for float formatting
TF_TOLERANCE_M = 1e-6
SCENE_TOPICS = {"/car", "/walls", "/path", "/safety/sweep"}
JSON_TOPICS = {"/" + keys.SIM_STATE: "VehicleState", "/" + keys.ODOM: "Odometry",
               "/" + keys.FOLLOWER_STATUS: "FollowerStatus", "/" + keys.SAFETY_STATUS: "SafetyStatus",
               "/" + keys.MUX_STATUS: "MuxStatus", "/view/errors": "ViewErrors"}


class FoxgloveClient:
    """The client side of Foxglove's WebSocket protocol: serverInfo and advertise in, subscribe
    out, binary messageData frames in, each decoded with its channel's advertised schema."""

    def __init__(self, url: str) -> None:
        # Entered at once (a context manager, as websockets asks): closed by close().
        self.ws = websockets_sync.connect(url, subprotocols=SUBPROTOCOLS, max_size=None,
                                          open_timeout=RECEIVE_TIMEOUT_S).__enter__()
        self.server_info = json.loads(self.ws.recv(timeout=RECEIVE_TIMEOUT_S))
        assert self.server_info["op"] == "serverInfo"
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.subscriptions: dict[int, str] = {}  # subscription id -> topic
        self.received: dict[str, list[tuple[int, object]]] = {}  # topic -> [(log time ns, decoded)]
        self._decoders: dict[str, object] = {}

    def _pump(self, deadline: float) -> None:
        frame = self.ws.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(frame, str):
            message = json.loads(frame)
            if message["op"] == "advertise":
                for channel in message["channels"]:
                    self.channels[channel["topic"]] = channel
            return
        if frame[0] == MESSAGE_DATA:
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = self.subscriptions[sub]
            self.received.setdefault(topic, []).append((log_time, self.decode(topic, frame[13:])))

    def wait(self, condition, what: str, timeout_s: float = RECEIVE_TIMEOUT_S):
        deadline = time.monotonic() + timeout_s
        while not (result := condition()):
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
            try:
                self._pump(deadline)
            except TimeoutError:
                pass
        return result

    def subscribe(self, *topics: str) -> None:
        subscriptions = []
        for topic in topics:
            sub = len(self.subscriptions) + 1
            self.subscriptions[sub] = topic
            subscriptions.append({"id": sub, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def decode(self, topic: str, payload: bytes):
        """JSON channels: the dict; protobuf ones: the message (Foxglove's field names as attributes)."""
        channel = self.channels[topic]
        if channel["encoding"] == "json":
            return json.loads(payload)
        assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
        if topic not in self._decoders:
            files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
            pool = descriptor_pool.DescriptorPool()
            for file in files.file:  # dependencies first, as the server sends them
                pool.Add(file)
            self._decoders[topic] = message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
        return self._decoders[topic].FromString(payload)

    def close(self) -> None:
        self.ws.close()


def stamp_of(ts) -> float:
    """A google.protobuf.Timestamp (how Foxglove's protobuf schemas carry time) in seconds."""
    return ts.seconds + ts.nanos / 1e9


def test_foxglove_client_sees_the_scan_the_map_and_the_car_moving(stack_factory):
    lidar, car = load(LidarParams), load(CarParams)
    port = free_port()
    with stack_factory() as (stack, mon):
        bus_scans: dict[float, LaserScan] = {}
        lock = threading.Lock()

        def keep(scan: LaserScan) -> None:
            with lock:
                bus_scans[round(scan.stamp, 6)] = scan
        mon.node.subscribe(keys.SCAN, LaserScan, keep, depth=64)
        occupancy = mon.query(keys.SIM_MAP, None, OccupancyMap)
        view = subprocess.Popen([sys.executable, "-m", "racecar.cli", "view", f"--connect={stack.spec.endpoint}",
                                 f"--foxglove-port={port}", "--no-web"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        client = None
        try:
            wait_for_port(f"tcp/127.0.0.1:{port}", START_TIMEOUT_S, view)
            client = FoxgloveClient(f"ws://127.0.0.1:{port}")
            wanted = {"/scan", "/map", "/tf", *SCENE_TOPICS, *JSON_TOPICS}
            client.wait(lambda: wanted <= set(client.channels), f"{wanted} advertised")
            for topic, name in JSON_TOPICS.items():
                channel = client.channels[topic]
                assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
                assert json.loads(channel["schema"])["title"] == name
            assert client.channels["/scan"]["schemaName"] == "foxglove.LaserScan"
            assert client.channels["/map"]["schemaName"] == "foxglove.Grid"
            assert client.channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
            assert all(client.channels[t]["schemaName"] == "foxglove.SceneUpdate" for t in SCENE_TOPICS)
            mon.wait_for(lambda: mon.states and mon.states[-1].speed > 0.5, RECEIVE_TIMEOUT_S, "the car driving")
            client.subscribe("/scan", "/map", "/tf", "/path", "/safety/sweep", "/view/errors")

            # The scan: Foxglove's LaserScan of the very scan on the bus, in the laser frame.
            log_time, fox = client.wait(lambda: client.received.get("/scan", [None])[0], "a scan")
            stamp = stamp_of(fox.timestamp)
            assert log_time == round(stamp * 1e9)  # log time is sim time
            bus = mon.wait_for(lambda: bus_scans.get(round(stamp, 6)), RECEIVE_TIMEOUT_S, "the same scan on the bus")
            ranges = np.array(fox.ranges, dtype=float)
            assert fox.frame_id == "laser" and len(ranges) == lidar.beams == len(bus.ranges)
            assert math.isclose(fox.start_angle, bus.angle_min) and math.isclose(fox.end_angle, bus.angle_max)
            assert math.isclose(fox.end_angle - fox.start_angle, lidar.field_of_view, rel_tol=1e-6)
            np.testing.assert_allclose(ranges, bus.ranges_array(), atol=RANGE_TOLERANCE)  # NaN where invalid
            valid = ranges[~np.isnan(ranges)]
            assert len(valid) > lidar.beams / 2 and valid.min() >= lidar.range_min and valid.max() <= lidar.range_max

            # The map: the sim's grid, cell (0, 0) at its origin, row 0 at the bottom, RGBA cells.
            _, grid = client.wait(lambda: client.received.get("/map", [None])[0], "the map")
            assert grid.frame_id == "map" and grid.column_count == occupancy.width
            assert (grid.pose.position.x, grid.pose.position.y) == pytest.approx((occupancy.origin.x,
                                                                                  occupancy.origin.y))
            assert grid.cell_size.x == pytest.approx(occupancy.resolution)
            assert grid.row_stride == occupancy.width * grid.cell_stride
            cells = np.frombuffer(grid.data, np.uint8).reshape(occupancy.height, occupancy.width, grid.cell_stride)
            red = next(f.offset for f in grid.fields if f.name == "red")
            np.testing.assert_array_equal(cells[..., red] < 128, decode_grid(occupancy))

            # The transforms: map -> base_link is the sim's pose at that time, and it moves as the car drives.
            def frames_of(entry):
                return {(t.parent_frame_id, t.child_frame_id): t for t in entry[1].transforms}

            def car_pose(entry):
                frames = frames_of(entry)
                laser = frames[("base_link", "laser")].translation
                assert (laser.x, laser.y) == pytest.approx((car.lidar_x, 0.0))
                base = frames[("map", "base_link")]
                return stamp_of(base.timestamp), base.translation.x, base.translation.y

            first = client.wait(lambda: client.received.get("/tf", [None])[0], "a transform")
            t0, x0, y0 = car_pose(first)
            state = mon.wait_for(lambda: next((s for s in mon.states if abs(s.stamp - t0) < 1e-6), None),
                                 RECEIVE_TIMEOUT_S, "the sim state of that transform")
            assert (x0, y0) == pytest.approx((state.x, state.y), abs=TF_TOLERANCE_M)
            rotation = frames_of(first)[("map", "base_link")].rotation  # about z only: (0, 0, sin yaw/2, cos yaw/2)
            assert abs(math.remainder(2 * math.atan2(rotation.z, rotation.w) - state.yaw, 2 * math.pi)) < TF_TOLERANCE_M
            later = client.wait(lambda: next((e for e in client.received["/tf"]
                                              if car_pose(e)[0] >= t0 + DRIVE_CHECK_S), None),
                                f"a transform {DRIVE_CHECK_S} s of sim time later")
            _, x1, y1 = car_pose(later)
            assert math.hypot(x1 - x0, y1 - y0) > MIN_MOVE_M

            # The scene and the plots arrive too.
            client.wait(lambda: client.received.get("/path") and client.received.get("/safety/sweep")
                        and client.received.get("/view/errors"), "the path, the sweep and the errors")
            errors = client.received["/view/errors"][-1][1]
            assert errors["distance_error"] is not None and abs(errors["distance_error"]) < 1.0
        finally:
            if client is not None:
                client.close()
            code, out, err = interrupt(view)
        assert code == 0, f"racecar view exited {code} on SIGINT:\n{err}"
        assert f"ws://127.0.0.1:{port}" in out
