"""The web page's server (racecar/view/web.py) on a real socket: the page over
HTTP, the WebSocket's messages, latest-wins at the browser's rate, bad input
ignored and counted, and a clean close."""
from __future__ import annotations

import json
import socket
import threading
import time
import urllib.error
import urllib.request
from typing import Any, Callable

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from racecar.view.web import MAX_CLIENT_MESSAGE_BYTES, WebView
from runtime import keys
from runtime.occupancy import encode_grid
from runtime.params import ViewParams, load
from schemas import LaserScan, Pose2D, VehicleState

WAIT_S = 10.0  # for anything the server does at once: generous on a loaded 2-core machine
BURST_S = 1.0  # s of scans handed over faster than any browser is sent them
SLACK_BATCHES = 3  # beyond rate * elapsed: the first batch, and one either side of the burst


class FakeDashboard:
    def __init__(self) -> None:
        self.speed = 1.0

    def snapshot(self) -> dict[str, Any]:
        return {"speed": self.speed, "ittc": float("inf"), "nodes": {}}


def _map(name: str):
    occupied = np.zeros((10, 20), dtype=bool)
    occupied[0, :] = True
    return encode_grid(name, occupied, 0.1, Pose2D(x=0.0, y=0.0))


def _scan(stamp: float) -> LaserScan:
    return LaserScan(stamp=stamp, angle_min=-1.0, angle_max=1.0, angle_increment=0.5, scan_time=0.025,
                     range_min=0.1, range_max=10.0, ranges=[1.0, 2.0, None, 3.0, 4.0])


def _state(stamp: float) -> VehicleState:
    return VehicleState(stamp=stamp, x=1.0, y=2.0, yaw=0.0, speed=1.0, steering_angle=0.0, collided=False,
                        distance_driven=0.0)


def _until(predicate: Callable[[], Any], what: str, timeout_s: float = WAIT_S) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def _next(ws: ClientConnection, kind: str) -> dict[str, Any]:
    """The next message of `kind`, skipping the others."""
    deadline = time.monotonic() + WAIT_S
    while True:
        message = json.loads(ws.recv(timeout=max(0.0, deadline - time.monotonic())))
        if message["type"] == kind:
            return message


@pytest.fixture
def view():
    web = WebView("127.0.0.1", 0, FakeDashboard())
    yield web
    web.close()


def _ws(view: WebView) -> ClientConnection:
    return connect(view.url.replace("http://", "ws://") + "ws", open_timeout=WAIT_S)


def _get(view: WebView, path: str):
    try:
        with urllib.request.urlopen(view.url.rstrip("/") + path, timeout=WAIT_S) as response:
            return response.status, response.headers, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers, exc.read()


def test_get_serves_the_page_and_its_script_and_style(view):
    status, headers, body = _get(view, "/")
    assert status == 200 and headers["Content-Type"].startswith("text/html")
    assert b'<canvas id="map"' in body and b'src="app.js"' in body and b'href="style.css"' in body
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    for path, kind in (("/app.js", "text/javascript"), ("/style.css", "text/css"), ("/?follow=1", "text/html")):
        status, headers, body = _get(view, path)
        assert status == 200 and headers["Content-Type"].startswith(kind) and body


@pytest.mark.parametrize("path", ["/nope", "/static/app.js", "/../pyproject.toml", "/web.py"])
def test_unknown_paths_are_404(view, path):
    status, _headers, body = _get(view, path)
    assert status == 404 and b"<canvas" not in body


def test_the_websocket_path_without_an_upgrade_is_refused_not_the_page(view):
    status, _headers, body = _get(view, "/ws")
    assert status == 426 and b"<canvas" not in body


def test_a_browser_gets_hello_and_the_map_on_connect_then_the_car_live(view):
    view.take(keys.SIM_MAP, _map("first"))
    view.take(keys.DRIVE_OUT, object())  # not drawn: ignored, not an error
    with _ws(view) as ws:
        assert json.loads(ws.recv(timeout=WAIT_S))["type"] == "hello"
        assert _next(ws, "map")["name"] == "first"
        view.take(keys.SIM_STATE, _state(1.0))
        view.take(keys.SCAN, _scan(1.0))
        assert _next(ws, "pose")["x"] == 1.0
        assert _next(ws, "scan")["ranges"] == [1.0, 2.0, None, 3.0, 4.0]
        status = _next(ws, "status")
        assert status["speed"] == 1.0 and status["ittc"] is None and status["web"]["clients"] == 1
        view.take(keys.SIM_MAP, _map("second"))  # a restarted sim on another map
        assert _next(ws, "map")["name"] == "second"


def test_the_latest_scan_wins_at_the_browsers_rate(view):
    rate = load(ViewParams).web_rate_hz
    with _ws(view) as ws:
        _next(ws, "hello")
        started = time.monotonic()
        taken = 0
        while time.monotonic() - started < BURST_S:  # scans as fast as this thread makes them
            view.take(keys.SCAN, _scan(float(taken)))
            taken += 1
        stamps = []
        while not stamps or stamps[-1] != taken - 1:
            stamps.append(_next(ws, "scan")["stamp"])
        elapsed = time.monotonic() - started
    print(f"\n{len(stamps)} of {taken} scans sent in {elapsed:.2f} s")
    assert stamps == sorted(stamps) and taken > 10 * len(stamps)
    assert len(stamps) <= rate * elapsed + SLACK_BATCHES


def test_garbage_from_a_browser_is_ignored_and_counted_and_the_stream_goes_on(view):
    with _ws(view) as ws:
        _next(ws, "hello")
        for garbage in ("not json", b"\x00\xff\xfe binary", json.dumps({"type": "drive", "speed": 9})):
            ws.send(garbage)
        _until(lambda: view.counters["ws.ignored"] == 3, "three frames counted")
        view.take(keys.SIM_STATE, _state(5.0))
        assert _next(ws, "pose")["stamp"] == 5.0
        ws.send("x" * (MAX_CLIENT_MESSAGE_BYTES + 1))  # too big: that connection is closed, 1009
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                ws.recv(timeout=WAIT_S)
        assert closed.value.rcvd.code == 1009
    _until(lambda: view.counters["ws.rejected"] == 1, "the oversized frame counted")
    with _ws(view) as ws:  # and the server serves the next browser
        assert _next(ws, "pose")["stamp"] == 5.0  # the latest pose, at once


def test_garbage_that_is_not_http_leaves_the_server_serving(view):
    with socket.create_connection(("127.0.0.1", view.port), timeout=WAIT_S) as raw:
        raw.sendall(b"\x16\x03\x01\x02\x00 not an HTTP request\r\n\r\n")
        raw.recv(1024)  # whatever the server answers, it then closes this connection
    assert _get(view, "/")[0] == 200


def test_close_says_going_away_to_every_browser_and_frees_the_port():
    web = WebView("127.0.0.1", 0, FakeDashboard())
    port = web.port
    with _ws(web) as ws:
        _next(ws, "hello")
        started = time.monotonic()
        web.close()
        took = time.monotonic() - started
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                ws.recv(timeout=WAIT_S)
    assert closed.value.rcvd.code == 1001
    assert took < WAIT_S
    assert not any(t.name == "view-web" and t.is_alive() for t in threading.enumerate())
    web.take(keys.SCAN, _scan(1.0))  # the feed may still hand over a message: dropped, no error
    web.close()  # idempotent
    with socket.socket() as again:
        again.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        again.bind(("127.0.0.1", port))


def test_a_port_in_use_is_an_oserror_and_leaves_no_thread():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        with pytest.raises(OSError):
            WebView("127.0.0.1", busy.getsockname()[1], FakeDashboard())
    assert not any(t.name == "view-web" and t.is_alive() for t in threading.enumerate())
