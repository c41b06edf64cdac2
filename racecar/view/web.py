"""The built-in web page of `racecar view`: one port serves the page (GET /,
/app.js, /style.css, from static/) and a WebSocket (/ws) that streams JSON to
each browser: on connect a `hello` (the car's geometry, the trail length) and
the map; then the car's pose, the scan (thinned to `web_scan_beams`) and the
status panel (racecar/operate/monitor.py's snapshot).

Threads: `take` runs on the node's or the map thread and only stores the
message (latest of each key wins) and wakes the server's asyncio loop, which
builds each payload once and offers it to every browser's outbox (latest of
each kind wins again), sent at most `web_rate_hz` batches a second. A slow
browser therefore costs one pending payload of each kind, never a queue.
Browsers send nothing: whatever arrives is ignored and counted."""
from __future__ import annotations

import asyncio
import concurrent.futures
import email.utils
import ipaddress
import json
import logging
import math
import threading
from collections import Counter
from http import HTTPStatus
from importlib import resources
from typing import Any, Callable, Protocol
from urllib.parse import urlsplit

from pydantic import BaseModel
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed, ConnectionClosedError
from websockets.frames import CloseCode
from websockets.http11 import Request, Response

from racecar.view.event_loop import run_until_stopped
from runtime import keys
from runtime.params import CarParams, ViewParams, load
from schemas import LaserScan, OccupancyMap, SimStatus, VehicleState

WS_PATH = "/ws"
STATIC = {  # path -> (file in static/, content type)
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/style.css": ("style.css", "text/css; charset=utf-8"),
}
# The page loads only itself: its script, its style, the map PNG as a data: URL, its own WebSocket.
CONTENT_SECURITY_POLICY = "default-src 'self'; img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'"
# What the page draws; the rest of the feed (racecar/view/feed.py VIEWED) reaches it through the dashboard.
DRAWN = frozenset({keys.SIM_MAP, keys.SIM_STATE, keys.SCAN, keys.SIM_STATUS})
SEND_ORDER = ("hello", "map", "obstacles", "status", "pose", "scan")  # the map before anything drawn on it
START_TIMEOUT_S = 10.0  # binding a socket is immediate; this covers a loaded 2-core machine
CLOSE_TIMEOUT_S = 2.0  # a browser that does not answer the close handshake is cut off after this
MAX_CLIENT_MESSAGE_BYTES = 4096  # browsers send nothing; a bigger frame closes that connection (1009)
MAX_CLIENT_QUEUE = 4  # frames buffered from a browser before reading them pauses its TCP stream
# Close codes the server sends for a browser's bad frame: protocol error, not UTF-8, too big.
REJECTED = frozenset({CloseCode.PROTOCOL_ERROR, CloseCode.INVALID_DATA, CloseCode.MESSAGE_TOO_BIG})
RANGE_DIGITS = 3  # mm: finer than any LiDAR's accuracy; shortens the JSON
POSE_DIGITS = 4  # 0.1 mm and 0.1 mrad: a smooth trail at any zoom

log = logging.getLogger(__name__)
# websockets logs every HTTP request and connection at INFO (a page load is several): its warnings are enough.
server_log = logging.getLogger(f"{__name__}.server")
server_log.setLevel(logging.WARNING)


class StatusSource(Protocol):
    def snapshot(self) -> dict[str, Any]:
        """The status panel's data, plain JSON types (thread-safe)."""


def finite(value: Any) -> Any:
    """`value` with every non-finite float replaced by None: JSON has no inf or NaN, and a browser's
    JSON.parse rejects Python's `Infinity`."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def encode(payload: dict[str, Any]) -> str:
    return json.dumps(finite(payload), separators=(",", ":"), allow_nan=False)


def hello_payload(car: CarParams, view: ViewParams) -> dict[str, Any]:
    """What the page needs before drawing: the footprint around the rear axle (the pose's point),
    where the LiDAR sits, how long a trail to keep."""
    return {"type": "hello",
            "car": {"length": car.length, "width": car.width, "rear_axle_to_back": car.rear_axle_to_back,
                    "wheelbase": car.wheelbase, "lidar_x": car.lidar_x},
            "trail_poses": view.web_trail_poses}


def map_payload(occupancy: OccupancyMap) -> dict[str, Any]:
    """The OccupancyMap as it is: the page draws its PNG (top row first) straight into the canvas."""
    return {"type": "map", **occupancy.model_dump(mode="json")}


def pose_payload(state: VehicleState) -> dict[str, Any]:
    """The rear axle's pose in the map frame, and what the car is doing there."""
    return {"type": "pose", "stamp": state.stamp, "x": round(state.x, POSE_DIGITS), "y": round(state.y, POSE_DIGITS),
            "yaw": round(state.yaw, POSE_DIGITS), "speed": state.speed, "steering_angle": state.steering_angle,
            "collided": state.collided, "collision_point": state.collision_point}


def scan_payload(scan: LaserScan, max_beams: int) -> dict[str, Any]:
    """The scan in the laser frame, every `stride`-th beam so at most `max_beams` are sent;
    a beam with no valid return (outside [range_min, range_max], or null) is null."""
    stride = max(1, math.ceil(len(scan.ranges) / max_beams))
    ranges = [None if math.isnan(r) else round(r, RANGE_DIGITS)  # ranges_array: every invalid return NaN
              for r in scan.ranges_array()[::stride].tolist()]
    return {"type": "scan", "stamp": scan.stamp, "angle_min": scan.angle_min,
            "angle_increment": scan.angle_increment * stride, "range_max": scan.range_max, "ranges": ranges}


def obstacles_payload(status: SimStatus) -> dict[str, Any]:
    return {"type": "obstacles", "map": status.map,
            "obstacles": [{"x": o.x, "y": o.y, "radius": o.radius} for o in status.obstacles]}


def status_payload(snapshot: dict[str, Any], web: dict[str, Any]) -> dict[str, Any]:
    return {"type": "status", **snapshot, "web": web}


class LatestHandover:
    """Messages from any thread to the loop's thread, the latest of each key winning, with at most one
    wake-up pending: `put` is a dict store under a lock, so the node's thread never waits on the loop."""

    def __init__(self, schedule: Callable[[Callable[[], None]], None]) -> None:
        self._schedule = schedule  # e.g. loop.call_soon_threadsafe
        self._lock = threading.Lock()
        self._latest: dict[str, BaseModel] = {}
        self._pending = False

    def put(self, key: str, message: BaseModel, wake: Callable[[], None]) -> None:
        with self._lock:
            self._latest[key] = message
            if self._pending:
                return
            self._pending = True
        self._schedule(wake)

    def take_all(self) -> dict[str, BaseModel]:
        with self._lock:
            latest, self._latest, self._pending = self._latest, {}, False
        return latest


class Outbox:
    """One browser's pending payloads (loop thread only): the latest of each kind wins."""

    def __init__(self) -> None:
        self.pending: dict[str, str] = {}
        self.ready = asyncio.Event()
        self.replaced = 0  # payloads dropped for a newer one before they were sent

    def offer(self, kind: str, text: str) -> None:
        if kind in self.pending:
            self.replaced += 1
        self.pending[kind] = text
        self.ready.set()

    def take(self) -> list[str]:
        batch, self.pending = self.pending, {}
        self.ready.clear()
        return [batch[kind] for kind in SEND_ORDER if kind in batch]


def _static_pages() -> dict[str, tuple[bytes, str]]:
    folder = resources.files(__package__) / "static"
    return {path: ((folder / name).read_bytes(), ctype) for path, (name, ctype) in STATIC.items()}


def _url(host: str, port: int) -> str:
    try:
        bracketed = ipaddress.ip_address(host).version == 6
    except ValueError:
        bracketed = False  # a name
    return f"http://[{host}]:{port}/" if bracketed else f"http://{host}:{port}/"


class WebView:
    """The web page's server (a view sink, racecar/view/feed.py): its own thread and asyncio loop.
    `port` 0 takes any free one (the tests); `url` says which."""

    def __init__(self, host: str, port: int, dashboard: StatusSource,
                 params: ViewParams | None = None, car: CarParams | None = None) -> None:
        self.params = params or load(ViewParams)
        self.dashboard = dashboard
        self.counters: Counter[str] = Counter()  # loop thread writes; read as a snapshot
        self._pages = _static_pages()
        self._hello = encode(hello_payload(car or load(CarParams), self.params))
        self._last: dict[str, str] = {}  # kind -> the latest payload, for a browser that connects later
        self._clients: set[Outbox] = set()
        self._closed = False
        self._loop = asyncio.new_event_loop()
        self._handover = LatestHandover(self._loop.call_soon_threadsafe)
        self._thread = threading.Thread(target=self._run, name="view-web", daemon=True)
        self._thread.start()
        try:
            self._server, self._ticker = asyncio.run_coroutine_threadsafe(
                self._start(host, port), self._loop).result(START_TIMEOUT_S)
        except BaseException:
            self._stop_loop()
            raise
        self.port = self._server.sockets[0].getsockname()[1]
        self.url = _url(host, self.port)

    # -- any thread ---------------------------------------------------------------------------------

    def take(self, key: str, message: BaseModel) -> None:
        """A message from the feed: stored, the loop woken; short, never blocks on the loop."""
        if key not in DRAWN or self._closed:
            return
        try:
            self._handover.put(key, message, self._drain)
        except RuntimeError:  # the loop closed between the check and the call: nobody to show it to
            pass

    def stats(self) -> dict[str, Any]:
        return {"clients": len(self._clients), **dict(self.counters)}

    def close(self) -> None:
        """Close every browser's connection (1001, going away), stop listening, end the thread."""
        if self._closed:
            return
        self._closed = True
        try:
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(CLOSE_TIMEOUT_S * 2)
        except (concurrent.futures.TimeoutError, RuntimeError) as exc:
            log.warning("web view: closing its server took too long (%s); stopping anyway", exc)
        self._stop_loop()

    def _stop_loop(self) -> None:
        self._closed = True
        if not self._loop.is_closed():  # running, or about to: stop() is then its first callback
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(CLOSE_TIMEOUT_S * 2)

    # -- the loop's thread -------------------------------------------------------------------------

    def _run(self) -> None:
        run_until_stopped(self._loop)

    async def _start(self, host: str, port: int) -> tuple[Server, asyncio.Task]:
        server = await serve(self._serve, host, port, process_request=self._http,
                             max_size=MAX_CLIENT_MESSAGE_BYTES, max_queue=MAX_CLIENT_QUEUE,
                             close_timeout=CLOSE_TIMEOUT_S, logger=server_log)
        return server, asyncio.get_running_loop().create_task(self._tick_status())

    async def _shutdown(self) -> None:
        self._ticker.cancel()
        self._server.close()  # close_connections: each browser gets 1001 and its handler returns
        await self._server.wait_closed()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        path = urlsplit(request.path).path
        if path == WS_PATH:
            return None  # the WebSocket handshake goes on
        page = self._pages.get(path)
        if page is None:
            self.counters["http.not_found"] += 1
            return connection.respond(HTTPStatus.NOT_FOUND, f"no {path} here: the page is at /\n")
        body, content_type = page
        headers = Headers([
            ("Date", email.utils.formatdate(usegmt=True)),
            ("Connection", "close"),  # the server answers one request per connection, then closes it
            ("Content-Type", content_type),
            ("Content-Length", str(len(body))),
            ("Cache-Control", "no-cache"),  # a newer racecar's page is fetched, not a stale one
            ("X-Content-Type-Options", "nosniff"),
            ("Content-Security-Policy", CONTENT_SECURITY_POLICY),
        ])
        return Response(HTTPStatus.OK.value, HTTPStatus.OK.phrase, headers, body)

    def _drain(self) -> None:
        for key, message in self._handover.take_all().items():
            if key == keys.SIM_MAP:
                self._publish("map", map_payload(message))
            elif key == keys.SIM_STATE:
                self._publish("pose", pose_payload(message))
            elif key == keys.SCAN:
                self._publish("scan", scan_payload(message, self.params.web_scan_beams))
            elif key == keys.SIM_STATUS:
                self._publish("obstacles", obstacles_payload(message))

    def _publish(self, kind: str, payload: dict[str, Any]) -> None:
        text = encode(payload)
        self._last[kind] = text
        for outbox in self._clients:
            outbox.offer(kind, text)

    async def _tick_status(self) -> None:
        period = 1.0 / self.params.web_status_hz
        while True:
            if self._clients:  # the snapshot is only worth taking for someone
                self._publish("status", status_payload(self.dashboard.snapshot(), self.stats()))
            await asyncio.sleep(period)

    async def _serve(self, ws: ServerConnection) -> None:
        outbox = Outbox()
        outbox.offer("hello", self._hello)
        for kind, text in self._last.items():
            outbox.offer(kind, text)
        self._clients.add(outbox)
        self.counters["ws.connections"] += 1
        sender = asyncio.get_running_loop().create_task(self._send(ws, outbox))
        try:
            async for _message in ws:  # browsers send nothing: count it, never act on it
                self.counters["ws.ignored"] += 1
        except ConnectionClosedError as exc:  # not a clean close: a frame too big or not UTF-8, or a lost link
            self.counters["ws.rejected" if exc.sent is not None and exc.sent.code in REJECTED else "ws.lost"] += 1
        finally:
            self._clients.discard(outbox)
            self.counters["ws.replaced"] += outbox.replaced
            sender.cancel()

    async def _send(self, ws: ServerConnection, outbox: Outbox) -> None:
        period = 1.0 / self.params.web_rate_hz
        try:
            while True:
                await outbox.ready.wait()
                for text in outbox.take():
                    await ws.send(text)  # waits while this browser's socket is full; its outbox keeps the latest
                await asyncio.sleep(period)  # the per-browser rate: what arrives meanwhile replaces, not queues
        except ConnectionClosed:
            pass
