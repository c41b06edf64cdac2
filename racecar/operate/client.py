"""What every operator tool (echo, monitor, param, teleop, record) shares: the
flags that reach a car's router, possibly remote and authenticated, the node
they open, and a tap of raw samples."""
from __future__ import annotations

import argparse
import dataclasses
import os
import queue
import sys
import time

import zenoh

from runtime.access import MONITOR, TOOL_ROLES, CredentialsError
from runtime.bus import BusConfig, Node, Shutdown, add_bus_arguments, setup_logging

CLIENT_OPEN_TIMEOUT_S = 10.0  # a person is waiting: fail sooner than a service would


def add_client_arguments(parser: argparse.ArgumentParser, role: str = MONITOR) -> None:
    add_bus_arguments(parser)
    parser.set_defaults(open_timeout=CLIENT_OPEN_TIMEOUT_S)
    parser.add_argument("--role", choices=TOOL_ROLES, default=os.environ.get("RACECAR_ROLE", role),
                        help="whose credential to use from a credentials directory (default %(default)s)")


def client_bus(args: argparse.Namespace) -> BusConfig:
    return dataclasses.replace(BusConfig.from_args(args), role=args.role)


def open_tool(args: argparse.Namespace, name: str) -> tuple[Node, Shutdown] | int:
    """The tool's node (reporting no health: a tool is no part of the car) and its installed
    shutdown; or, the reason printed, the exit code: 2 for bad credentials, 1 for no router."""
    setup_logging()
    shutdown = Shutdown().install()
    try:
        return Node(name, client_bus(args), shutdown, health=False), shutdown
    except (CredentialsError, ConnectionError) as exc:
        print(f"racecar {args.command}: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, CredentialsError) else 1


class RawTap:
    """The samples of `patterns` (keys relative to the namespace, wildcards allowed) as they came off
    the bus, handed from Zenoh's threads to the tool's: (relative key, payload, arrival ns). Beyond
    `depth` waiting, newer samples are dropped and counted in `dropped`."""

    def __init__(self, node: Node, patterns: list[str], depth: int) -> None:
        self._inbox: queue.Queue[tuple[str, bytes, int]] = queue.Queue(depth)
        self._prefix = len(node.key(""))
        self.dropped = 0
        self._subscribers = [node.session.declare_subscriber(node.key(p), self._on_sample) for p in patterns]

    def _on_sample(self, sample: zenoh.Sample) -> None:  # a Zenoh thread: hand over, never block
        try:
            self._inbox.put_nowait((str(sample.key_expr)[self._prefix:], sample.payload.to_bytes(), time.time_ns()))
        except queue.Full:
            self.dropped += 1

    def get(self, timeout: float) -> tuple[str, bytes, int] | None:
        try:
            return self._inbox.get(timeout=timeout)
        except queue.Empty:
            return None

    def close(self) -> list[tuple[str, bytes, int]]:
        """Stop listening; what arrived before that, still unread."""
        for subscriber in self._subscribers:
            subscriber.undeclare()
        rest = []
        while not self._inbox.empty():
            rest.append(self._inbox.get_nowait())
        return rest
