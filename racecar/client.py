"""What every operator tool (echo, monitor, param, teleop) shares: the flags
that reach a car's router, possibly remote and authenticated, and the bus
config they make."""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

from runtime.access import MONITOR, ROLES, CredentialsError
from runtime.bus import BusConfig, Node, Shutdown, add_bus_arguments, setup_logging

CLIENT_OPEN_TIMEOUT_S = 10.0  # a person is waiting: fail sooner than a service would


def add_client_arguments(parser: argparse.ArgumentParser, role: str = MONITOR) -> None:
    add_bus_arguments(parser)
    parser.set_defaults(open_timeout=CLIENT_OPEN_TIMEOUT_S)
    parser.add_argument("--role", choices=ROLES, default=os.environ.get("RACECAR_ROLE", role),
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
