"""A handshake front for the Foxglove server: clients may offer either name of
Foxglove's WebSocket protocol. foxglove-sdk accepts only `foxglove.sdk.v1`, its
current name; Foxglove's reference client (@foxglove/ws-protocol), older
Lichtblick, roslibjs-foxglove and custom dashboards offer `foxglove.websocket.v1`,
the same protocol under its first name, and get a 400.

The front listens where the view should, reads each connection's HTTP request
head, renames an offer of the old name alone to the new one for the SDK's server
(on a loopback port of its own), and names the protocol the SDK then picks back
as the client offered it (a WebSocket client drops a server that picks a
protocol it did not offer). After the handshake it only relays bytes, both ways,
until either side closes. An offer that already has the new name, or neither,
goes through unchanged: the SDK answers it as it would anyway.

The rewrites are pure functions on the head's bytes (split_head, rewrite_request,
rewrite_response); HandshakeFront is the I/O: its own thread and asyncio loop.
The SDK's log names every client by the front's loopback address. The view serves
ws:// only (FoxgloveLive gives the SDK no tls_cert); a wss:// view would end TLS
here (asyncio's ssl=) and keep the loopback hop plain."""
from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import re
import socket
import threading
from collections import Counter
from dataclasses import dataclass
from http import HTTPStatus

from racecar.view.event_loop import run_until_stopped

SDK_SUBPROTOCOL = "foxglove.sdk.v1"  # the only name foxglove-sdk's server accepts
LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"  # the protocol's first name: FoxgloveClient.SUPPORTED_SUBPROTOCOL
PROTOCOL_FIELD = b"sec-websocket-protocol"
HEAD_END = b"\r\n\r\n"
BARE_LF_HEAD_END = b"\n\n"  # lines ended by LF alone: not HTTP/1.1 as this front reads it
# Node's default --max-http-header-size: no client of ours sends more (a browser's upgrade request is < 2 KiB).
MAX_HEAD_BYTES = 16 * 1024
HEAD_TIMEOUT_S = 10.0  # a client that connects and sends no full head in this time holds no connection
UPSTREAM_CONNECT_TIMEOUT_S = 5.0  # the SDK's server is on loopback: connecting is immediate unless it is gone
PIPE_CHUNK_BYTES = 64 * 1024  # per read; drain() holds the next read until the other side took it
START_TIMEOUT_S = 10.0  # starting the loop and listening: immediate, but a loaded 2-core machine
CLOSE_GRACE_S = 1.0  # on close, relays get this long to pass on what the SDK sent last (its close frames)
CLOSE_TIMEOUT_S = 5.0  # then the loop's thread must have ended
REJECTED_PREFIX = "rejected."  # counters of requests refused for the client's fault (malformed, too big, too slow)

# RFC 9110 tokens (a method, a field name); a request line; a response's status line.
_TOKEN = rb"[!#$%&'*+.^_`|~0-9A-Za-z-]+"
_REQUEST_LINE = re.compile(rb"(" + _TOKEN + rb") [\x21-\x7e]+ HTTP/1\.[01]")
_STATUS_LINE = re.compile(rb"HTTP/1\.[01] (\d{3})(?: [^\x00-\x08\x0a-\x1f\x7f]*)?")
_FIELD = re.compile(rb"(" + _TOKEN + rb"):[ \t]*([^\x00-\x08\x0a-\x1f\x7f]*?)[ \t]*")

log = logging.getLogger(__name__)


class MalformedHead(ValueError):
    """Not an HTTP/1.x head this front can read: the client gets a 400 (its request) or a 502 (the SDK's answer)."""


class HeadTooLarge(MalformedHead):
    """A head longer than this front reads (MAX_HEAD_BYTES)."""


@dataclass(frozen=True)
class Offer:
    """A request head as the SDK should see it."""

    head: bytes
    # The client's name for the protocol the SDK will pick, when it is not the SDK's own: the 101 response is
    # rewritten to say it. None: the response goes to the client unchanged.
    answer_as: str | None = None


def split_head(buffer: bytes, max_bytes: int = MAX_HEAD_BYTES) -> tuple[bytes, bytes] | None:
    """(the head, with its blank line; what came after it) once `buffer` holds a whole head; None while
    it may still arrive. MalformedHead when it can no longer: longer than `max_bytes`, or lines ended by LF alone."""
    end = buffer.find(HEAD_END)
    if end < 0:
        if len(buffer) > max_bytes:
            raise HeadTooLarge(f"no end of the head in its first {max_bytes} bytes")
        if BARE_LF_HEAD_END in buffer:
            raise MalformedHead("lines ended by LF alone (HTTP wants CRLF)")
        return None
    end += len(HEAD_END)
    if end > max_bytes:
        raise HeadTooLarge(f"a head of {end} bytes (at most {max_bytes})")
    return buffer[:end], buffer[end:]


def _fields(lines: list[bytes]) -> list[tuple[bytes, bytes]]:
    """Each header line's (lower-case name, value): MalformedHead on a line that is not a field
    (folded lines, obsolete since RFC 7230, included)."""
    fields = []
    for line in lines:
        match = _FIELD.fullmatch(line)
        if match is None:
            raise MalformedHead(f"not a header field: {line[:80]!r}")
        fields.append((match[1].lower(), match[2]))
    return fields


def _lines(head: bytes) -> list[bytes]:
    if not head.endswith(HEAD_END):
        raise MalformedHead("no blank line at the end of the head")
    return head[:-len(HEAD_END)].split(b"\r\n")


def offered_subprotocols(fields: list[tuple[bytes, bytes]]) -> list[str]:
    """The names a request offers, in order, over all its Sec-WebSocket-Protocol fields (a list may be split
    over several, RFC 6455 4.1)."""
    return [name.strip().decode("ascii", "replace") for key, value in fields if key == PROTOCOL_FIELD
            for name in value.split(b",") if name.strip()]


def _rename(value: bytes, old: str, new: str) -> bytes:
    return b", ".join(new.encode() if name.strip() == old.encode() else name.strip()
                      for name in value.split(b",") if name.strip())


def _rewrite_protocol_fields(lines: list[bytes], old: str, new: str) -> bytes:
    """The head of `lines` with `old` renamed `new` in its Sec-WebSocket-Protocol fields, every other line as it was."""
    out = [lines[0]]
    for line in lines[1:]:
        name, _, value = line.partition(b":")
        out.append(name + b": " + _rename(value, old, new) if name.lower() == PROTOCOL_FIELD else line)
    return b"\r\n".join(out) + HEAD_END


def rewrite_request(head: bytes) -> Offer:
    """The request as the SDK should see it: an offer of the old name without the new one names the new one
    instead (answered as the old). With the new name already offered, or neither, it is unchanged, and the SDK
    picks the new name or answers 400 as it would to the client itself. MalformedHead: not an HTTP/1.x request."""
    lines = _lines(head)
    if _REQUEST_LINE.fullmatch(lines[0]) is None:
        raise MalformedHead(f"not an HTTP/1.x request line: {lines[0][:80]!r}")
    offered = offered_subprotocols(_fields(lines[1:]))
    if SDK_SUBPROTOCOL in offered or LEGACY_SUBPROTOCOL not in offered:
        return Offer(head)
    return Offer(_rewrite_protocol_fields(lines, LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL), LEGACY_SUBPROTOCOL)


def rewrite_response(head: bytes, answer_as: str | None) -> bytes:
    """The SDK's response as the client should see it: a 101 that picked the SDK's name picks `answer_as`
    (the name the client offered) instead. Any other response, or `answer_as` None, is unchanged.
    MalformedHead: not an HTTP/1.x response."""
    if answer_as is None:
        return head
    lines = _lines(head)
    status = _STATUS_LINE.fullmatch(lines[0])
    if status is None:
        raise MalformedHead(f"not an HTTP/1.x status line: {lines[0][:80]!r}")
    _fields(lines[1:])
    if int(status[1]) != HTTPStatus.SWITCHING_PROTOCOLS:
        return head
    return _rewrite_protocol_fields(lines, SDK_SUBPROTOCOL, answer_as)


def error_response(status: HTTPStatus, reason: str) -> bytes:
    """A complete HTTP response that ends the connection: the status and why, as plain text."""
    body = f"{reason}\n".encode("utf-8", "replace")
    return (f"HTTP/1.1 {status.value} {status.phrase}\r\nConnection: close\r\n"
            f"Content-Type: text/plain; charset=utf-8\r\nContent-Length: {len(body)}\r\n\r\n").encode() + body


class _Rejected(Exception):
    """A connection this front answers itself, with `status`, and closes."""

    def __init__(self, status: HTTPStatus, counter: str, reason: str) -> None:
        super().__init__(reason)
        self.status, self.counter, self.reason = status, counter, reason


class _ClosedEarly(Exception):
    """The peer closed before a whole head came."""

    def __init__(self, received: int) -> None:
        super().__init__(f"closed after {received} bytes")
        self.received = received


async def _read_head(reader: asyncio.StreamReader) -> tuple[bytes, bytes]:
    buffer = b""
    while True:
        split = split_head(buffer)
        if split is not None:
            return split
        chunk = await reader.read(MAX_HEAD_BYTES)
        if not chunk:
            raise _ClosedEarly(len(buffer))
        buffer += chunk


async def _pipe(source: asyncio.StreamReader, sink: asyncio.StreamWriter) -> None:
    with contextlib.suppress(OSError):  # a reset: the relay ends as on a close
        while data := await source.read(PIPE_CHUNK_BYTES):
            sink.write(data)
            await sink.drain()


async def _close(writer: asyncio.StreamWriter) -> None:
    writer.close()  # what is buffered still goes out first
    with contextlib.suppress(OSError):
        await writer.wait_closed()


def _bind(host: str, port: int) -> socket.socket:
    """One listening socket on `host`'s first address, as the SDK binds (a name that resolves to two
    addresses would otherwise get two sockets, and with port 0 two ports)."""
    family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
    return socket.create_server(address, family=family)


class HandshakeFront:
    """Listens on host:port and relays each connection to the server at upstream_host:upstream_port, renaming
    the old protocol name in the handshake (module doc). Its own thread and asyncio loop; `port` is where it
    listens (port 0: any free one), `counters` what it did (written by its loop, read as a snapshot)."""

    def __init__(self, host: str, port: int, upstream_host: str, upstream_port: int) -> None:
        self.upstream = (upstream_host, upstream_port)
        self.counters: Counter[str] = Counter()
        self._relays: set[asyncio.Task] = set()
        self._closed = False
        listening = _bind(host, port)  # here, so a port taken raises OSError in the caller's thread
        self.port: int = listening.getsockname()[1]
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, name="foxglove-front", daemon=True)
        self._thread.start()
        try:
            self._server = asyncio.run_coroutine_threadsafe(self._start(listening), self._loop).result(START_TIMEOUT_S)
        except BaseException:
            listening.close()
            self._stop_loop()
            raise

    def close(self) -> None:
        """Stop listening, give the relays CLOSE_GRACE_S to end (the SDK's server closing ends them), cut off
        the rest, end the thread. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(CLOSE_TIMEOUT_S)
        except (concurrent.futures.TimeoutError, RuntimeError) as exc:
            log.warning("foxglove front: closing took too long (%r); stopping anyway", exc)
        self._stop_loop()

    def _stop_loop(self) -> None:
        self._closed = True
        if not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(CLOSE_TIMEOUT_S)

    # -- the loop's thread -------------------------------------------------------------------------

    def _run(self) -> None:
        run_until_stopped(self._loop)

    async def _start(self, listening: socket.socket) -> asyncio.Server:
        return await asyncio.start_server(self._accept, sock=listening)

    async def _shutdown(self) -> None:
        self._server.close()
        if self._relays:
            _, cut = await asyncio.wait(set(self._relays), timeout=CLOSE_GRACE_S)
            for task in cut:
                task.cancel()
            await asyncio.gather(*cut, return_exceptions=True)
        await self._server.wait_closed()

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        self._relays.add(task)
        peer = writer.get_extra_info("peername")
        self.counters["connections"] += 1
        try:
            await self._relay(reader, writer)
        except _Rejected as rejected:
            self.counters[rejected.counter] += 1
            log.warning("foxglove front: answered %s with %d: %s (%d requests rejected so far)", peer,
                        rejected.status.value, rejected.reason,
                        sum(n for key, n in self.counters.items() if key.startswith(REJECTED_PREFIX)))
            with contextlib.suppress(OSError):
                writer.write(error_response(rejected.status, rejected.reason))
        except Exception:  # a bug here must cost one connection, never the front
            self.counters["errors"] += 1
            log.exception("foxglove front: relay from %s failed", peer)
        finally:
            await _close(writer)
            self._relays.discard(task)

    async def _relay(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head, early = await asyncio.wait_for(_read_head(reader), HEAD_TIMEOUT_S)
            offer = rewrite_request(head)
        except TimeoutError:
            raise _Rejected(HTTPStatus.REQUEST_TIMEOUT, REJECTED_PREFIX + "timeout",
                            f"no whole request head within {HEAD_TIMEOUT_S:g} s") from None
        except MalformedHead as exc:
            kind = "oversize" if isinstance(exc, HeadTooLarge) else "malformed"
            raise _Rejected(HTTPStatus.BAD_REQUEST, REJECTED_PREFIX + kind, str(exc)) from None
        except _ClosedEarly as exc:
            if exc.received:  # a partial head: counted like a malformed one, though nobody is left to answer
                raise _Rejected(HTTPStatus.BAD_REQUEST, REJECTED_PREFIX + "incomplete", str(exc)) from None
            self.counters["closed_before_request"] += 1  # a port probe (wait_for_port): nothing to say
            return
        try:
            upstream_reader, upstream_writer = await asyncio.wait_for(asyncio.open_connection(*self.upstream),
                                                                      UPSTREAM_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise _Rejected(HTTPStatus.BAD_GATEWAY, "upstream_unreachable",
                            f"the Foxglove server does not answer: {exc!r}") from None
        try:
            upstream_writer.write(offer.head + early)
            if offer.answer_as is not None:
                self.counters["renamed"] += 1
                try:
                    response, after = await asyncio.wait_for(_read_head(upstream_reader), HEAD_TIMEOUT_S)
                    writer.write(rewrite_response(response, offer.answer_as) + after)
                except (MalformedHead, _ClosedEarly, TimeoutError) as exc:
                    raise _Rejected(HTTPStatus.BAD_GATEWAY, "upstream_bad_response",
                                    f"the Foxglove server's answer cannot be read: {exc}") from None
            relays = {asyncio.create_task(_pipe(reader, upstream_writer)),
                      asyncio.create_task(_pipe(upstream_reader, writer))}
            try:
                await asyncio.wait(relays, return_when=asyncio.FIRST_COMPLETED)  # either side closed
            finally:
                for relay in relays:
                    relay.cancel()
                await asyncio.gather(*relays, return_exceptions=True)
        finally:
            await _close(upstream_writer)
