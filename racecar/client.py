"""What every operator tool (echo, monitor, param, teleop) shares: the flags
that reach a car's router, possibly remote and authenticated, and the bus
config they make."""
from __future__ import annotations

import argparse
import os

from runtime.access import MONITOR, ROLES
from runtime.bus import BusConfig, add_bus_arguments

CLIENT_OPEN_TIMEOUT_S = 10.0  # a person is waiting: fail sooner than a service would


def add_client_arguments(parser: argparse.ArgumentParser, role: str = MONITOR) -> None:
    add_bus_arguments(parser)
    parser.set_defaults(open_timeout=CLIENT_OPEN_TIMEOUT_S)
    parser.add_argument("--role", choices=ROLES, default=os.environ.get("RACECAR_ROLE", role),
                        help="whose credential to use from a credentials directory (default %(default)s)")


def client_bus(args: argparse.Namespace) -> BusConfig:
    bus = BusConfig.from_args(args)
    return BusConfig(bus.connect, bus.namespace, bus.mode, bus.zenoh_config, bus.open_timeout_s, bus.credentials,
                     args.role)
