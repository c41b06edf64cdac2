"""The Foxglove live view: a Foxglove WebSocket server (foxglove-sdk) fed by the
view's feed. What it sends is racecar/view/foxglove_topics.py's (the 3D panel's
topics in Foxglove's well-known schemas, /view/errors, and every key the feed
draws as it came on `/<key>`), the conversion `racecar record` writes too. The
map is resent to every client that subscribes to /map (the sdk has no
latching). Log times are sim time, so the plots and the 3D panel line up; a sim
that restarts (time jumps back) starts a new session, so the app drops the old
timeline. Nothing is built for a topic no client subscribes to."""
from __future__ import annotations

import ipaddress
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
from racecar.view.foxglove_topics import (  # noqa: F401 (the topics' names, re-exported for the view's users)
    CAR_TOPIC,
    DRAWN_ONLY,
    ERRORS_TOPIC,
    MAP_TOPIC,
    PATH_TOPIC,
    SCAN_TOPIC,
    SWEEP_TOPIC,
    TF_TOPIC,
    WALLS_TOPIC,
    FoxgloveTopics,
    json_schemas,
    json_topic_schemas,
    topic,
)
from racecar.view.subprotocols import HandshakeFront
from runtime.params import CarParams, PerceptionParams, load
from schemas import VehicleState

log = logging.getLogger("racecar.view.foxglove")

SERVER_NAME = "racecar"
SDK_HOST = "127.0.0.1"  # the sdk's own server: reached only through the front (HandshakeFront), never directly
LATCH_JOIN_S = 2.0  # closing waits this long for the map resender (it only ever logs one message)


def ws_url(host: str, port: int) -> str:
    """Where clients connect: an IPv6 address in brackets, as URLs want it."""
    try:
        bracketed = ipaddress.ip_address(host).version == 6
    except ValueError:
        bracketed = False  # a name
    return f"ws://[{host}]:{port}" if bracketed else f"ws://{host}:{port}"


class _Listener(ServerListener):
    """The server's callbacks (its own thread): a subscription to /map asks the resender to send it again. The
    others are ServerListener's no-ops (the sdk calls every one: a missing one logs an error each time)."""

    def __init__(self, on_map_subscribe: Callable[[], None]) -> None:
        self.on_map_subscribe = on_map_subscribe

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:  # noqa: ARG002 (the protocol's signature)
        if channel.topic == MAP_TOPIC:
            self.on_map_subscribe()


class FoxgloveLive:
    """A view sink (racecar.view.feed.Sink): `take` turns messages into Foxglove's (FoxgloveTopics) and logs them."""

    def __init__(self, host: str, port: int, car: CarParams | None = None,
                 perception: PerceptionParams | None = None) -> None:
        # The packaged parameters: a remote view draws the car the stack was built for.
        self.topics = FoxgloveTopics(car or load(CarParams), (perception or load(PerceptionParams)).max_fit_range)
        self.context = Context()  # our own channels and server, not the sdk's global ones
        self._lock = threading.Lock()  # the last map, between the feed's map thread and the resender
        self._map_wanted = threading.Event()
        self._stop = threading.Event()
        self.grid: Grid | None = None  # the last map, for clients that subscribe later
        c = self.context
        self.map_channel = GridChannel(MAP_TOPIC, context=c)
        self.channels: dict[str, Channel | GridChannel | LaserScanChannel | FrameTransformsChannel
                            | SceneUpdateChannel] = {
            SCAN_TOPIC: LaserScanChannel(SCAN_TOPIC, context=c),
            TF_TOPIC: FrameTransformsChannel(TF_TOPIC, context=c),
            **{name: SceneUpdateChannel(name, context=c) for name in (CAR_TOPIC, WALLS_TOPIC, PATH_TOPIC, SWEEP_TOPIC)},
            **{name: Channel(name, schema=schema, context=c) for name, schema in json_topic_schemas().items()},
        }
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

    def _wanted(self, name: str) -> bool:
        """The map always (kept for the clients that subscribe later), the others while someone listens."""
        channel = self.channels.get(name)
        return name == MAP_TOPIC or (channel is not None and channel.has_sinks())

    def _take(self, key: str, message: BaseModel) -> None:
        try:
            drawn = self.topics.messages(key, message, self._wanted)
        except ValueError as exc:
            log.warning("foxglove view: %s cannot be drawn: %s", key, exc)
            return
        if self.topics.restarted:
            self.server.clear_session()  # a new sim: the app drops the old timeline instead of mixing them
        stamp = getattr(message, "stamp", None)
        if isinstance(message, VehicleState):
            self.server.broadcast_time(scene.nanoseconds(stamp))  # the app's clock is the sim's
        for each in drawn:
            if each.topic == MAP_TOPIC:
                with self._lock:
                    self.grid = each.message
                self._map_wanted.set()
            else:
                self.channels[each.topic].log(each.message, log_time=scene.nanoseconds(stamp))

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
                self.map_channel.log(grid, log_time=scene.nanoseconds(self.topics.time.now or 0.0))

    def close(self) -> None:
        self._stop.set()
        self._map_wanted.set()
        self._latch.join(timeout=LATCH_JOIN_S)
        self.server.stop()  # first: the relays pass on its goodbyes, then end as it closes their connections
        self.front.close()
