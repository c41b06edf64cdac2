"""`python -m racecar.stack.healthcheck SERVICE`: is a service up on the bus? Healthy when
its liveliness token (`alive/SERVICE`) is declared and a health report of its own
(`health/SERVICE`) arrives: the process runs, reached the router, and its loop
turns. A container's HEALTHCHECK (docker-compose.yml); it signs in with the
service's own credential, which may read exactly these two keys.

`python -m racecar.stack.healthcheck router` checks the router's port instead.
Exit 0 healthy, 1 not (the reason on stderr)."""
from __future__ import annotations

import argparse
import dataclasses
import sys
import threading

from racecar.stack.launch import local_endpoint, wait_for_port
from runtime import keys
from runtime.access import SERVICES, CredentialsError
from runtime.bus import DEFAULT_ENDPOINT, BusConfig, Node, add_bus_arguments

HEALTH_WAIT_S = 3.0  # health reports come at 1 Hz (runtime/bus/node.py): three periods
ROUTER = "router"


def check_service(node: Node, service: str, timeout_s: float) -> str | None:
    """None if healthy, else what is missing."""
    reported = threading.Event()
    subscriber = node.session.declare_subscriber(node.key(keys.HEALTH.format(service=service)),
                                                 lambda _sample: reported.set())
    try:
        alive = list(node.session.liveliness().get(node.key(keys.ALIVE.format(service=service)), timeout=timeout_s))
        if not any(reply.ok is not None for reply in alive):
            return f"no liveliness token {keys.ALIVE.format(service=service)}"
        if not reported.wait(timeout_s):
            return f"no {keys.HEALTH.format(service=service)} report within {timeout_s:g} s"
        return None
    finally:
        subscriber.undeclare()


def check_router(listen: str, timeout_s: float) -> str | None:
    try:
        wait_for_port(local_endpoint(listen), timeout_s)
    except TimeoutError as exc:
        return str(exc)
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m racecar.stack.healthcheck", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("service", choices=(*SERVICES, ROUTER))
    parser.add_argument("--timeout", type=float, default=HEALTH_WAIT_S, help="seconds to wait (default %(default)s)")
    parser.add_argument("--listen", default=DEFAULT_ENDPOINT, help="the router's endpoint, for `router`")
    add_bus_arguments(parser)
    parser.set_defaults(open_timeout=HEALTH_WAIT_S)
    args = parser.parse_args(argv)
    if args.service == ROUTER:
        problem = check_router(args.listen, args.timeout)
    else:
        try:
            bus = dataclasses.replace(BusConfig.from_args(args), role=args.service)  # the service's own credential
            with Node(f"healthcheck_{args.service}", bus, health=False) as node:
                problem = check_service(node, args.service, args.timeout)
        except (CredentialsError, ConnectionError) as exc:
            problem = str(exc)
    if problem is not None:
        print(f"{args.service} unhealthy: {problem}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
