"""The Foxglove live view: a Foxglove WebSocket server (foxglove-sdk) fed by the
view's feed. The 3D panel's topics use Foxglove's well-known schemas:

    /map                 Grid, frame map (resent to every client that subscribes: the sdk has no latching)
    /scan                LaserScan, frame laser
    /tf                  FrameTransforms map -> base_link (the sim's ground truth) -> laser
    /car                 SceneUpdate: the footprint, the mux's active input, the follower's mode
    /walls               SceneUpdate: the seed's and the robust wall fits, laser frame
    /path                SceneUpdate: the pursuit's planned path, base_link
    /safety/sweep        SceneUpdate: the safety controller's swept footprint and its verdict

and every other key the feed draws goes out as it came, JSON with its JSON Schema, on
`/<key>` (/sim/state, /odom, /wall_follower/status, ...), with /view/errors
(the true distance error) for the plots. Log times are sim time, so the
plots and the 3D panel line up; a sim that restarts (time jumps back) starts a
new session, so the app drops the old timeline. Nothing is built for a topic
no client subscribes to."""
from __future__ import annotations

import ipaddress
import json
import logging
import threading
from typing import Callable

import foxglove
from foxglove import Channel, Context
from foxglove.channels import FrameTransformsChannel, GridChannel, LaserScanChannel, SceneUpdateChannel
from foxglove.messages import Grid
from foxglove.websocket import Capability, ChannelView, Client, ServerListener
from pydantic import BaseModel

from racecar.view import scene
from racecar.view.feed import VIEWED
from racecar.view.subprotocols import HandshakeFront
from runtime import keys
from runtime.params import CarParams, PerceptionParams, load
from runtime.sim_time import SimTime
from schemas import (
    DriveCommand,
    FollowerStatus,
    LaserScan,
    MuxStatus,
    OccupancyMap,
    SafetyStatus,
    VehicleState,
    WallEstimate,
)
from schemas.export import rendered
from schemas.wire import encode_json

log = logging.getLogger("racecar.view.foxglove")

SERVER_NAME = "racecar"
MAP_TOPIC, SCAN_TOPIC, TF_TOPIC = "/map", "/" + keys.SCAN, "/tf"
CAR_TOPIC, WALLS_TOPIC, PATH_TOPIC, SWEEP_TOPIC = "/car", "/walls", "/path", "/safety/sweep"
ERRORS_TOPIC = "/view/errors"
# Keys sent only as drawn (their topic is the well-known message's): the scan as JSON would be 1081
# numbers again at 40 Hz, beside the LaserScan of the same numbers.
DRAWN_ONLY = frozenset({keys.SCAN})
SDK_HOST = "127.0.0.1"  # the sdk's own server: reached only through the front (HandshakeFront), never directly
LATCH_JOIN_S = 2.0  # closing waits this long for the map resender (it only ever logs one message)


def ws_url(host: str, port: int) -> str:
    """Where clients connect: an IPv6 address in brackets, as URLs want it."""
    try:
        bracketed = ipaddress.ip_address(host).version == 6
    except ValueError:
        bracketed = False  # a name
    return f"ws://[{host}]:{port}" if bracketed else f"ws://{host}:{port}"


def topic(key: str) -> str:
    """A bus key as a Foxglove topic (ROS style: a leading slash)."""
    return "/" + key


def json_schemas() -> dict[str, dict]:
    """The keys sent as they came, each with its JSON Schema (schemas/json, as `racecar record` writes them)."""
    schemas = rendered()
    return {key: json.loads(schemas[f"{model.__name__}.schema.json"]) for key, model in VIEWED
            if key not in DRAWN_ONLY}


class _Listener(ServerListener):
    """The server's callbacks (its own thread): a subscription to /map asks the resender to send it again. The
    others are ServerListener's no-ops (the sdk calls every one: a missing one logs an error each time)."""

    def __init__(self, on_map_subscribe: Callable[[], None]) -> None:
        self.on_map_subscribe = on_map_subscribe

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:  # noqa: ARG002 (the protocol's signature)
        if channel.topic == MAP_TOPIC:
            self.on_map_subscribe()


class FoxgloveLive:
    """A view sink (racecar.view.feed.Sink): `take` turns messages into Foxglove's and logs them."""

    def __init__(self, host: str, port: int, car: CarParams | None = None,
                 perception: PerceptionParams | None = None) -> None:
        # The packaged parameters: a remote view draws the car the stack was built for.
        self.car = car or load(CarParams)
        self.seed_reach = (perception or load(PerceptionParams)).max_fit_range
        self.context = Context()  # our own channels and server, not the sdk's global ones
        self._lock = threading.Lock()  # the last map, between the feed's map thread and the resender
        self._map_wanted = threading.Event()
        self._stop = threading.Event()
        self.time = SimTime()
        self.grid: Grid | None = None  # the last map, for clients that subscribe later
        self.follower: FollowerStatus | None = None
        self.mux: MuxStatus | None = None
        self.steering = 0.0  # the command the car executes (drive/out), for the safety sweep
        c = self.context
        self.map_channel = GridChannel(MAP_TOPIC, context=c)
        self.scan_channel = LaserScanChannel(SCAN_TOPIC, context=c)
        self.tf_channel = FrameTransformsChannel(TF_TOPIC, context=c)
        self.car_channel = SceneUpdateChannel(CAR_TOPIC, context=c)
        self.walls_channel = SceneUpdateChannel(WALLS_TOPIC, context=c)
        self.path_channel = SceneUpdateChannel(PATH_TOPIC, context=c)
        self.sweep_channel = SceneUpdateChannel(SWEEP_TOPIC, context=c)
        self.json_channels = {key: Channel(topic(key), schema=schema, context=c)
                              for key, schema in json_schemas().items()}
        self.errors_channel = Channel(ERRORS_TOPIC, schema=scene.ERRORS_SCHEMA, context=c)
        # The sdk's server on a loopback port of its own, behind the front on host:port, which lets clients
        # offer the protocol's first name too (racecar/view/subprotocols.py).
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=SDK_HOST, port=0, context=c,
                                                capabilities=[Capability.Time],
                                                server_listener=_Listener(self._map_wanted.set))
        except RuntimeError as exc:  # the sdk's FoxgloveError
            raise OSError(f"Foxglove server on {SDK_HOST}: {exc}") from exc
        try:
            self.front = HandshakeFront(host, port, SDK_HOST, self.server.port)
        except OSError as exc:  # a port taken, an address not ours
            self.server.stop()
            raise OSError(f"Foxglove server on port {port}: {exc}") from exc
        self.url = ws_url(host, self.front.port)
        self._latch = threading.Thread(target=self._resend_map, name="foxglove-map", daemon=True)
        self._latch.start()

    def take(self, key: str, message: BaseModel) -> None:
        try:
            self._take(key, message)
        except Exception:  # a drawing bug must not take the feed (and the other view) down with it
            log.exception("foxglove view: cannot draw %s", key)

    def _take(self, key: str, message: BaseModel) -> None:
        stamp = getattr(message, "stamp", None)
        if stamp is not None and self.time.update(stamp):
            self.server.clear_session()  # a new sim: the app drops the old timeline instead of mixing them
        if key == keys.SIM_MAP:
            self._new_map(message)
            return
        ns = scene.nanoseconds(stamp)
        raw = self.json_channels.get(key)
        if raw is not None and raw.has_sinks():
            raw.log(encode_json(message), log_time=ns)
        if isinstance(message, VehicleState):
            self._on_state(message, ns)
        elif isinstance(message, LaserScan) and self.scan_channel.has_sinks():
            self.scan_channel.log(scene.laser_scan(message), log_time=ns)
        elif isinstance(message, WallEstimate) and self.walls_channel.has_sinks():
            self.walls_channel.log(scene.walls_scene(message, self.seed_reach), log_time=ns)
        elif isinstance(message, FollowerStatus):
            self.follower = message
            if self.path_channel.has_sinks():
                self.path_channel.log(scene.path_scene(message), log_time=ns)
        elif isinstance(message, SafetyStatus) and self.sweep_channel.has_sinks():
            self.sweep_channel.log(scene.sweep_scene(message, self.steering, self.car), log_time=ns)
        elif isinstance(message, MuxStatus):
            self.mux = message
        elif isinstance(message, DriveCommand) and key == keys.DRIVE_OUT:
            self.steering = message.steering_angle

    def _on_state(self, state: VehicleState, ns: int) -> None:
        self.server.broadcast_time(ns)  # the app's clock is the sim's
        if self.tf_channel.has_sinks():
            self.tf_channel.log(scene.transforms(state, self.car), log_time=ns)
        if self.car_channel.has_sinks():
            self.car_channel.log(scene.car_scene(state, self.car, self.mux, self.follower), log_time=ns)
        if self.follower is not None and self.errors_channel.has_sinks():
            self.errors_channel.log(json.dumps(scene.errors(state, self.follower)).encode(), log_time=ns)

    def _new_map(self, occupancy: OccupancyMap) -> None:
        now = self.time.now or 0.0
        try:
            grid = scene.grid(occupancy, now)
        except ValueError as exc:
            log.warning("foxglove view: the sim's map cannot be drawn: %s", exc)
            return
        with self._lock:
            self.grid = grid
        self._map_wanted.set()

    def _resend_map(self) -> None:
        """Log the map whenever a client subscribes to it or it changes (the server's callback
        only sets the event: logging from inside it could wait on the server's own thread)."""
        while True:
            self._map_wanted.wait()
            if self._stop.is_set():
                return
            self._map_wanted.clear()
            with self._lock:
                grid = self.grid
            if grid is not None:
                self.map_channel.log(grid, log_time=scene.nanoseconds(self.time.now or 0.0))

    def close(self) -> None:
        self._stop.set()
        self._map_wanted.set()
        self._latch.join(timeout=LATCH_JOIN_S)
        self.server.stop()  # first: the relays pass on its goodbyes, then end as it closes their connections
        self.front.close()
