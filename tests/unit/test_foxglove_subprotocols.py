"""The Foxglove server's handshake front (racecar/view/subprotocols.py): the pure
rewrites of the request and the response, then the front on real sockets in
front of foxglove-sdk's own server (either protocol name connects, neither gets
the sdk's 400), in front of a plain HTTP server (passed through unchanged), bad
requests answered 400 and counted, and a close that leaves nothing behind."""
from __future__ import annotations

import json
import socket
import socketserver
import threading
import time
from typing import Iterator

import pytest

from racecar.view.subprotocols import (
    LEGACY_SUBPROTOCOL,
    MAX_HEAD_BYTES,
    SDK_SUBPROTOCOL,
    HandshakeFront,
    HeadTooLarge,
    MalformedHead,
    rewrite_request,
    rewrite_response,
    split_head,
)

foxglove = pytest.importorskip("foxglove")
websockets_sync = pytest.importorskip("websockets.sync.client")
from websockets.exceptions import ConnectionClosed, InvalidStatus  # noqa: E402 (after the skip)

WAIT_S = 10.0  # anything the front does at once, on a loaded 2-core machine
POLL_S = 0.01
LOOPBACK = "127.0.0.1"


def request(*fields: str, line: str = "GET / HTTP/1.1") -> bytes:
    return ("\r\n".join([line, "Host: 127.0.0.1:8765", "Upgrade: websocket", "Connection: Upgrade",
                         "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version: 13", *fields])
            + "\r\n\r\n").encode()


def switching(protocol: str = SDK_SUBPROTOCOL) -> bytes:
    """foxglove-sdk's 101, as it sends it (lower-case field names)."""
    return ("HTTP/1.1 101 Switching Protocols\r\nconnection: Upgrade\r\nupgrade: websocket\r\n"
            "sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"
            f"sec-websocket-protocol: {protocol}\r\n\r\n").encode()


def protocol_fields(head: bytes) -> list[str]:
    return [line.split(":", 1)[1].strip() for line in head.decode().split("\r\n")
            if line.lower().startswith("sec-websocket-protocol:")]


# -- the pure rewrites ------------------------------------------------------------------------------

def test_the_old_name_alone_is_offered_to_the_sdk_as_the_new_and_answered_as_the_old():
    offer = rewrite_request(request(f"Sec-WebSocket-Protocol: {LEGACY_SUBPROTOCOL}"))
    assert protocol_fields(offer.head) == [SDK_SUBPROTOCOL] and offer.answer_as == LEGACY_SUBPROTOCOL
    # Every other line as it was.
    assert offer.head.replace(SDK_SUBPROTOCOL.encode(), LEGACY_SUBPROTOCOL.encode()) == \
        request(f"Sec-WebSocket-Protocol: {LEGACY_SUBPROTOCOL}")
    answered = rewrite_response(switching(), offer.answer_as)
    assert protocol_fields(answered) == [LEGACY_SUBPROTOCOL]
    assert answered == switching(LEGACY_SUBPROTOCOL)


def test_the_new_name_goes_through_unchanged():
    head = request(f"Sec-WebSocket-Protocol: {SDK_SUBPROTOCOL}")
    offer = rewrite_request(head)
    assert offer.head == head and offer.answer_as is None
    assert rewrite_response(switching(), offer.answer_as) == switching()


@pytest.mark.parametrize("fields", [
    [f"Sec-WebSocket-Protocol: {LEGACY_SUBPROTOCOL}, {SDK_SUBPROTOCOL}"],
    [f"Sec-WebSocket-Protocol: {SDK_SUBPROTOCOL}, {LEGACY_SUBPROTOCOL}"],
    [f"Sec-WebSocket-Protocol: {LEGACY_SUBPROTOCOL}", f"sec-websocket-protocol: {SDK_SUBPROTOCOL}"],  # split
])
def test_both_names_go_through_unchanged_the_sdk_picks_the_new_one_the_client_offered(fields):
    head = request(*fields)
    assert rewrite_request(head).head == head and rewrite_request(head).answer_as is None


@pytest.mark.parametrize("fields", [[], ["Sec-WebSocket-Protocol: foxglove.websocket.v2, other"]])
def test_neither_name_goes_through_unchanged_for_the_sdk_to_answer_400(fields):
    head = request(*fields)
    assert rewrite_request(head).head == head and rewrite_request(head).answer_as is None


def test_the_old_name_among_others_is_renamed_in_place_in_any_field_case():
    offer = rewrite_request(request(f"SEC-WEBSOCKET-PROTOCOL:other ,  {LEGACY_SUBPROTOCOL}",
                                    "Sec-WebSocket-Protocol: x"))
    assert protocol_fields(offer.head) == [f"other, {SDK_SUBPROTOCOL}", "x"]
    assert offer.answer_as == LEGACY_SUBPROTOCOL


def test_a_response_other_than_101_is_passed_on_unchanged():
    refused = b"HTTP/1.1 400 Bad Request\r\n\r\n"
    assert rewrite_response(refused, LEGACY_SUBPROTOCOL) == refused


@pytest.mark.parametrize("head", [
    b"hello\r\n\r\n",  # no request line
    b"GET /\r\nHost: x\r\n\r\n",  # no HTTP version
    b"GET / HTTP/2.0\r\nHost: x\r\n\r\n",  # not HTTP/1.x
    b"GET / HTTP/1.1\r\nno colon here\r\n\r\n",
    b"GET / HTTP/1.1\r\nHost : x\r\n\r\n",  # whitespace before the colon (RFC 9112 5.1: rejected)
    b"GET / HTTP/1.1\r\nHost: x\r\n folded\r\n\r\n",  # obsolete line folding
    b"GET / HTTP/1.1\r\nHost: a\x00b\r\n\r\n",  # a control character in a value
    b"GET / HTTP/1.1\r\nHost: x\r\n",  # no blank line
])
def test_a_malformed_request_head_is_refused(head):
    with pytest.raises(MalformedHead):
        rewrite_request(head)


def test_a_malformed_response_head_is_refused_when_it_would_be_rewritten():
    with pytest.raises(MalformedHead):
        rewrite_response(b"SPDY/3 101\r\n\r\n", LEGACY_SUBPROTOCOL)


def test_split_head_waits_for_the_blank_line_and_keeps_what_follows():
    head = request()
    assert split_head(head[:-1]) is None
    assert split_head(head + b"\x81\x00") == (head, b"\x81\x00")


def test_split_head_refuses_a_head_too_large_or_with_bare_line_feeds():
    with pytest.raises(HeadTooLarge):
        split_head(b"GET / HTTP/1.1\r\nX: " + b"a" * MAX_HEAD_BYTES)
    with pytest.raises(HeadTooLarge):
        split_head(b"GET / HTTP/1.1\r\nX: " + b"a" * MAX_HEAD_BYTES + b"\r\n\r\n")
    with pytest.raises(MalformedHead):
        split_head(b"GET / HTTP/1.1\nHost: x\n\n")


# -- the front on real sockets ---------------------------------------------------------------------

def until(predicate, what: str, timeout_s: float = WAIT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if value := predicate():
            return value
        time.sleep(POLL_S)  # poll interval: the front's counters have nothing to block on
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture
def sdk_front() -> Iterator[HandshakeFront]:
    """foxglove-sdk's server on a free loopback port, the front on another."""
    server = foxglove.start_server(name="front-test", host=LOOPBACK, port=0, context=foxglove.Context())
    front = HandshakeFront(LOOPBACK, 0, LOOPBACK, server.port)
    try:
        yield front
    finally:
        server.stop()
        front.close()


def server_info(front: HandshakeFront, subprotocols: list[str]) -> tuple[str | None, dict]:
    with websockets_sync.connect(f"ws://{LOOPBACK}:{front.port}", subprotocols=subprotocols,
                                 open_timeout=WAIT_S) as ws:
        return ws.subprotocol, json.loads(ws.recv(timeout=WAIT_S))


@pytest.mark.parametrize("offered, picked", [
    ([LEGACY_SUBPROTOCOL], LEGACY_SUBPROTOCOL),
    ([SDK_SUBPROTOCOL], SDK_SUBPROTOCOL),
    ([LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL], SDK_SUBPROTOCOL),
])
def test_either_name_connects_through_the_front_and_is_answered_as_offered(sdk_front, offered, picked):
    subprotocol, info = server_info(sdk_front, offered)
    assert subprotocol == picked and info["op"] == "serverInfo" and info["name"] == "front-test"
    assert sdk_front.counters["renamed"] == (offered == [LEGACY_SUBPROTOCOL])


def test_neither_name_gets_the_sdks_own_400(sdk_front):
    with pytest.raises(InvalidStatus) as refused:
        server_info(sdk_front, ["foxglove.websocket.v2"])
    assert refused.value.response.status_code == 400


def raw_exchange(port: int, data: bytes) -> bytes:
    """What the front answers to `data` on a fresh connection, up to its close."""
    with socket.create_connection((LOOPBACK, port), timeout=WAIT_S) as sock:
        sock.sendall(data)
        answer = b""
        while chunk := sock.recv(4096):
            answer += chunk
    return answer


@pytest.mark.parametrize("data, counter", [
    (b"hello\r\n\r\n", "rejected.malformed"),
    (b"GET / HTTP/1.1\r\nX: " + b"a" * (MAX_HEAD_BYTES + 1), "rejected.oversize"),
])
def test_a_bad_request_is_answered_400_counted_and_the_front_carries_on(sdk_front, data, counter, caplog):
    answer = raw_exchange(sdk_front.port, data)
    assert answer.startswith(b"HTTP/1.1 400 Bad Request\r\n") and b"Connection: close" in answer
    until(lambda: sdk_front.counters[counter] == 1, f"{counter} counted")
    assert any("answered" in r.getMessage() and "400" in r.getMessage() for r in caplog.records)
    assert server_info(sdk_front, [LEGACY_SUBPROTOCOL])[0] == LEGACY_SUBPROTOCOL


def test_a_port_probe_is_neither_refused_nor_passed_on(sdk_front, caplog):
    socket.create_connection((LOOPBACK, sdk_front.port), timeout=WAIT_S).close()
    until(lambda: sdk_front.counters["closed_before_request"] == 1, "the probe counted")
    assert not [r for r in caplog.records if r.levelname in ("WARNING", "ERROR")]


class _EchoHead(socketserver.BaseRequestHandler):
    """A plain HTTP server: answers 200 with the request head it got, then closes."""

    def handle(self) -> None:
        head = b""
        while b"\r\n\r\n" not in head and (chunk := self.request.recv(4096)):
            head += chunk
        self.request.sendall(b"HTTP/1.1 200 OK\r\nConnection: close\r\nContent-Length: %d\r\n\r\n" % len(head) + head)


def test_a_plain_http_request_passes_through_unchanged_both_ways():
    with socketserver.ThreadingTCPServer((LOOPBACK, 0), _EchoHead) as upstream:
        serving = threading.Thread(target=upstream.serve_forever, name="echo-head")
        serving.start()
        front = HandshakeFront(LOOPBACK, 0, LOOPBACK, upstream.server_address[1])
        try:
            plain = b"GET /index.html HTTP/1.1\r\nHost: x\r\nAccept: */*\r\n\r\n"
            answer = raw_exchange(front.port, plain)
            assert answer.startswith(b"HTTP/1.1 200 OK\r\n") and answer.endswith(b"\r\n\r\n" + plain)
        finally:
            front.close()
            upstream.shutdown()
            serving.join(WAIT_S)


def test_close_ends_the_open_connections_stops_listening_and_ends_its_thread():
    server = foxglove.start_server(name="front-test", host=LOOPBACK, port=0, context=foxglove.Context())
    front = HandshakeFront(LOOPBACK, 0, LOOPBACK, server.port)
    threads = {t for t in threading.enumerate() if t.name == "foxglove-front"}
    assert threads
    ws = websockets_sync.connect(f"ws://{LOOPBACK}:{front.port}", subprotocols=[LEGACY_SUBPROTOCOL],
                                 open_timeout=WAIT_S).__enter__()
    try:
        ws.recv(timeout=WAIT_S)  # serverInfo: the relay is up
        server.stop()
        front.close()
        front.close()  # idempotent
        with pytest.raises(ConnectionClosed):  # the relay ended with the sdk's connection
            ws.recv(timeout=WAIT_S)
    finally:
        ws.close()
    assert not any(t.is_alive() for t in threads)
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((LOOPBACK, front.port), timeout=WAIT_S).close()


def test_a_port_taken_raises_oserror_in_the_callers_thread():
    with socket.create_server((LOOPBACK, 0)) as taken:
        with pytest.raises(OSError):
            HandshakeFront(LOOPBACK, taken.getsockname()[1], LOOPBACK, 1)
    assert not [t for t in threading.enumerate() if t.name == "foxglove-front"]
