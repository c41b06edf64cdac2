"""The Zenoh router for running the stack: a Python session in router mode
(the role of `zenohd`, which this machine cannot install).

    python -m racecar.stack.router --listen tcp/127.0.0.1:7447
    python -m racecar.stack.router --listen tcp/0.0.0.0:7447 --credentials DIR
    python -m racecar.stack.router --credentials DIR/car1 --uplink tcp/BASE:7447   # a fleet car's own router

With credentials it admits only the users of DIR/users.txt and enforces the
roles of runtime/access.py (deny by default), and logs and counts every message
it refuses (racecar/security/acl_refusals.py). Listening beyond loopback without
credentials is refused. Its health report (NodeHealth, once a second) is on
`router/health`, not `health/router`: it is no node of the car.
"""
from __future__ import annotations

import argparse
import fcntl
import json
import logging
import os
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import zenoh

from racecar.security.acl_refusals import (
    ACL_DIRECTIVE,
    ACL_TARGET,
    LogFolding,
    Refusal,
    RefusalReader,
    refusal_counters,
)
from racecar.security.certificates import router_tls
from runtime import host_tuning
from runtime.access import (
    CredentialsError,
    check_exposure,
    fleet_acl,
    fleet_car,
    fleet_cars,
    router_acl,
    router_auth,
)
from runtime.bus import (
    DEFAULT_ENDPOINT,
    HEALTH_PERIOD_S,
    HOST,
    WARN_EVERY_S,
    Counters,
    Shutdown,
    add_host_arguments,
    setup_logging,
    zenoh_config,
)
from runtime.keys import ROUTER_HEALTH
from runtime.params import HostParams, ParamError, load
from runtime.session import zenoh_reason
from schemas import NodeHealth, encode
from schemas.wire import media_type

BAD_USAGE = 2
SERVICE_NAME = "router"  # its NodeHealth's service
LOOP_S = 0.1  # the main loop's sleep: how soon a signal is seen
RUST_LOG_ENV = "RUST_LOG"  # zenoh's log filter (tracing's EnvFilter directives), which ours is added to
PIPE_BYTES = 1 << 20  # the log pipe's capacity (Linux F_SETPIPE_SZ): zenoh's threads never wait on a burst
READ_BYTES = 1 << 16  # one read of the pipe
MAX_PARTIAL_BYTES = 1 << 16  # a line longer than this without its newline is passed on as it is
F_SETPIPE_SZ = getattr(fcntl, "F_SETPIPE_SZ", 1031)  # fcntl.h; Python has the name from 3.10 on Linux
ACL_TARGET_BYTES = ACL_TARGET.encode()
JOIN_TIMEOUT_S = 2.0  # the log reader's last lines after the session closed


class ZenohLogTap:
    """Zenoh's log through a pipe this process reads: its Rust core writes it to fd 1, which becomes the pipe's
    writing end; lines of the access-control target go to `on_acl_line` (on this tap's thread), every other
    line on to where fd 1 went before (the router's log file), unchanged."""

    def __init__(self, on_acl_line: Callable[[str], None]) -> None:
        self.on_acl_line = on_acl_line
        self._saved = -1
        self._read = -1
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._read, write = os.pipe()
        try:
            fcntl.fcntl(write, F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:
            pass  # the default 64 KiB (or the system's cap, /proc/sys/fs/pipe-max-size): still correct, less slack
        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(write, 1)
        os.close(write)  # fd 1 is now the only writing end: restoring fd 1 ends the pipe
        self._thread = threading.Thread(target=self._run, name="zenoh-log", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        partial = b""
        while True:
            chunk = os.read(self._read, READ_BYTES)
            if not chunk:
                break
            *lines, partial = (partial + chunk).split(b"\n")
            passed = [line for line in lines if not self._took(line)]
            if passed:
                os.write(self._saved, b"\n".join(passed) + b"\n")
            if len(partial) > MAX_PARTIAL_BYTES:
                os.write(self._saved, partial)
                partial = b""
        if partial:
            os.write(self._saved, partial)
        os.close(self._read)

    def _took(self, line: bytes) -> bool:
        if ACL_TARGET_BYTES not in line:
            return False
        try:
            self.on_acl_line(line.decode(errors="replace"))
        except Exception:  # noqa: BLE001 - a bug in counting must not stop the router's log, nor the router
            logging.getLogger("router").exception("reading zenoh's access-control log failed")
        return True

    def stop(self) -> None:
        """fd 1 back to where it was (the pipe's end: the reader drains it and stops)."""
        if self._thread is None:
            return
        sys.stdout.flush()
        os.dup2(self._saved, 1)
        self._thread.join(JOIN_TIMEOUT_S)
        os.close(self._saved)
        self._thread = None


class RefusalLog:
    """Each refusal the router's access control makes: counted for its health report, logged in a clear line
    (folded when one client repeats one: LogFolding)."""

    def __init__(self, counters: Counters, log: logging.Logger) -> None:
        self.counters = counters
        self.log = log
        self.reader = RefusalReader()
        self.folding = LogFolding(WARN_EVERY_S)

    def on_line(self, line: str) -> None:
        refusal = self.reader.feed(line)
        if refusal is not None:
            self.refused(refusal, time.monotonic())

    def refused(self, refusal: Refusal, now: float) -> None:
        self.counters.add_all(*refusal_counters(refusal))
        count = self.folding.due(refusal, now)
        if count:
            self.log.warning("refused: user %s (role %s, session %s) may not %s %s%s", refusal.user, refusal.role,
                             refusal.session, refusal.action, refusal.key,
                             f" ({count} times since the last line)" if count > 1 else "")


def watch_refusals(counters: Counters, log: logging.Logger) -> ZenohLogTap | None:
    """Zenoh's access-control decisions into the log and the counters: its TRACE lines of that target only, on
    top of whatever RUST_LOG asks for. None (and a warning) if zenoh's log cannot be had."""
    existing = os.environ.get(RUST_LOG_ENV)
    directives = f"{existing},{ACL_DIRECTIVE}" if existing else ACL_DIRECTIVE
    os.environ[RUST_LOG_ENV] = directives
    tap = ZenohLogTap(RefusalLog(counters, log).on_line)
    tap.start()
    try:
        zenoh.init_log_from_env_or(directives)
    except Exception as exc:  # noqa: BLE001 - e.g. a logger already set in this process: route on, uncounted
        tap.stop()
        log.warning("cannot read zenoh's log (%s): refusals are enforced but not logged or counted", exc)
        return None
    counters.add("acl.watched")
    return tap


def health_report(counters: Counters) -> NodeHealth:
    return NodeHealth(service=SERVICE_NAME, wall_time=time.time(), counters=counters.snapshot(), host=HOST,
                      pid=os.getpid())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m racecar.stack.router", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", default=os.environ.get("RACECAR_LISTEN", DEFAULT_ENDPOINT),
                        help="endpoint(s) to listen on, comma-separated (env RACECAR_LISTEN, default %(default)s)")
    parser.add_argument("--credentials", default=os.environ.get("RACECAR_CREDENTIALS"),
                        help="credentials directory: authenticate every client and enforce the roles "
                             "(env RACECAR_CREDENTIALS)")
    parser.add_argument("--namespace", default=os.environ.get("RACECAR_NAMESPACE", ""),
                        help="the car's key prefix, which the roles' grants are scoped to (env RACECAR_NAMESPACE)")
    parser.add_argument("--uplink", default=os.environ.get("RACECAR_UPLINK"),
                        help="another router's endpoint(s) to link to, comma-separated: a fleet car's router on its "
                             "own host links to the base station's (env RACECAR_UPLINK)")
    parser.add_argument("--zenoh-config", default=os.environ.get("RACECAR_ZENOH_CONFIG"),
                        help="JSON5 Zenoh config file (e.g. TLS); --listen overrides its endpoints")
    add_host_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging()
    log = logging.getLogger("router")
    listen = tuple(e for e in args.listen.split(",") if e)
    try:
        check_exposure(listen, args.credentials)
        auth = router_auth(args.credentials) if args.credentials else None
        host = load(HostParams, args.host_params)
    except (CredentialsError, ParamError) as exc:
        log.error("%s", exc)
        return BAD_USAGE
    tls = router_tls(Path(args.credentials)) if args.credentials else None
    if any(e.startswith("tls/") for e in listen) and tls is None:
        log.error("a tls/ endpoint needs the router's certificate: racecar credentials init DIR --tls HOST")
        return BAD_USAGE
    uplink = tuple(e for e in (args.uplink or "").split(",") if e)
    config = zenoh_config("router", listen=listen, connect=uplink, base_file=args.zenoh_config, auth=auth, tls=tls)
    # A fleet's credentials scope each car's roles to its name, one car's to --namespace. A fleet car's own
    # router (DIR/CAR) authenticates its car's processes but enforces no roles: Zenoh's usrpwd names only
    # the connecting side of a link, so the base station's router, which this one links to, could not be
    # told apart from an intruder here; the base station's router confines this car's link to its keys.
    car = fleet_car(args.credentials) if auth is not None else None
    counters = Counters()
    tap = None
    if auth is not None and car is None:
        cars = fleet_cars(args.credentials)
        acl = fleet_acl(cars) if cars is not None else router_acl(args.namespace.strip("/"))
        config.insert_json5("access_control", json.dumps(acl))
        counters.add("acl.enforced")
        tap = watch_refusals(counters, log)
    shutdown = Shutdown().install()
    tuning = host_tuning.tune("router", host, log)  # before the session: its threads inherit the scheduling
    try:
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            log.error("cannot start the router on %s: %s", args.listen, zenoh_reason(exc))
            if tap is not None:
                tap.stop()
            return 1
        log.info("listening on %s%s", args.listen, (f", authenticated, {car}'s router: its roles enforced at "
                                                    f"the base station" if car else ", authenticated, roles enforced")
                 if auth else " (no authentication: loopback only)")
        namespace = args.namespace.strip("/")
        health = session.declare_publisher(f"{namespace}/{ROUTER_HEALTH}" if namespace else ROUTER_HEALTH,
                                           encoding=zenoh.Encoding(media_type(NodeHealth)))
        next_health = 0.0
        try:
            while not shutdown.requested:
                if time.monotonic() >= next_health:
                    next_health = time.monotonic() + HEALTH_PERIOD_S
                    health.put(encode(health_report(counters)))
                time.sleep(LOOP_S)  # nothing else to do but stay up; the signal handler sets the flag
        finally:
            try:
                health.undeclare()
            finally:
                session.close()
                if tap is not None:
                    tap.stop()
                log.info("closed (%s)", shutdown.signal_name or "done")
        return 0
    finally:
        tuning.release()


if __name__ == "__main__":
    raise SystemExit(main())
