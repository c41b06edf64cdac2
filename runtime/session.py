"""Opening a Zenoh session, and saying in one line why it did not open.

Zenoh gives one error for every failed connect ("Unable to connect to any of [...]", with the Rust
source path). A plain TCP connect to the same endpoint tells the two cases apart that a person
acts on differently: nothing listens there (the router is not up yet, or on another port: worth
retrying, as a service started before its router does), or something listens and refused the
session (credentials missing or wrong, or a tls/ router reached over tcp/: retrying changes
nothing, so it fails at once)."""
from __future__ import annotations

import json
import logging
import re
import socket
import time
from typing import Callable

import zenoh

from runtime.access import split_endpoint

# A lost router is retried from 0.1 s on, backing off to 0.5 s (Zenoh's default starts at 1 s and
# backs off to 4 s): a restarted router is back in use within half a second.
RECONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 1.5}
OPEN_RETRY_S = 0.2  # wait between attempts to reach the router
PROBE_TIMEOUT_S = 0.5  # a TCP connect on a LAN answers in milliseconds; a dropped SYN is "unreachable"
PROBED_PROTOCOLS = ("tcp", "tls")  # endpoints a TCP connect can probe
RUST_LOCATION = re.compile(r"\s+at /\S+?\.rs:\d+\.?")  # " at /root/.cargo/.../orchestrator.rs:447."

log = logging.getLogger("runtime.session")


class SessionRefused(ConnectionError):
    """Something listens at the endpoint and refused the session: credentials, not a network problem."""


def zenoh_config(mode: str, connect: tuple[str, ...] = (), listen: tuple[str, ...] = (),
                 base_file: str | None = None, auth: dict | None = None,
                 tls: dict[str, str] | None = None) -> zenoh.Config:
    """A Zenoh config in `mode`: `base_file`'s settings, then the credentials (`auth`, `tls`), the endpoints to connect
    to (with a fast reconnect retry) and listen on, and no multicast scouting."""
    config = zenoh.Config.from_file(base_file) if base_file else zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    if auth is not None:
        config.insert_json5("transport/auth/usrpwd", json.dumps(auth))
    for name, value in (tls or {}).items():
        config.insert_json5(f"transport/link/tls/{name}", json.dumps(value))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
        config.insert_json5("connect/retry", json.dumps(RECONNECT_RETRY))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    # Explicit endpoints only: no multicast chatter on the LAN, and tests on
    # loopback cannot find each other's routers by accident.
    config.insert_json5("scouting/multicast/enabled", json.dumps(False))
    return config


def zenoh_reason(exc: BaseException) -> str:
    """Zenoh's error text without the Rust source locations it carries."""
    return RUST_LOCATION.sub("", str(exc)).strip()


def listening(endpoint: str) -> bool | None:
    """Whether something accepts a TCP connection at `endpoint`; None if it can't be probed so."""
    if endpoint.split("/", 1)[0] not in PROBED_PROTOCOLS:
        return None
    host, port = split_endpoint(endpoint)
    try:
        with socket.create_connection((host, int(port)), timeout=PROBE_TIMEOUT_S):
            return True
    except (OSError, ValueError):
        return False


def refusal(connect: tuple[str, ...], user: str | None) -> SessionRefused | None:
    """The refusal to report if an endpoint listens but the session failed; None if none listens."""
    answering = [e for e in connect if listening(e)]
    if not answering:
        return None
    where = answering[0]
    if user is None:
        return SessionRefused(f"the router at {where} refused the session: it requires credentials "
                              "(--credentials DIR), or it is not a Zenoh router")
    return SessionRefused(f"the router at {where} refused the session of user {user!r}: a wrong password or "
                          "a user it does not know (see --credentials), a tls/ router reached over tcp/, "
                          "or not a Zenoh router")


def open_session(config: zenoh.Config, timeout_s: float, connect: tuple[str, ...] = (),
                 user: str | None = None, cancelled: Callable[[], bool] = lambda: False) -> zenoh.Session:
    """Open a session, retrying while nothing listens at `connect` (services may start before the
    router: docker compose starts them in any order); a refusal fails at once. ConnectionError
    (SessionRefused for a refusal) in one line."""
    deadline = time.monotonic() + timeout_s
    first_failure = True
    while True:
        try:
            return zenoh.open(config)
        except zenoh.ZError as exc:
            refused = refusal(connect, user)
            if refused is not None:
                raise refused from None
            if time.monotonic() >= deadline or cancelled():
                where = ", ".join(connect) or "the configured endpoints"
                raise ConnectionError(f"cannot reach a Zenoh router at {where} within {timeout_s:g} s: nothing is "
                                      f"listening there (is the stack up, on that port?) [{zenoh_reason(exc)}]") \
                    from None
            if first_failure:
                log.info("no router reachable yet, retrying for %.0f s", timeout_s)
                first_failure = False
            time.sleep(OPEN_RETRY_S)
