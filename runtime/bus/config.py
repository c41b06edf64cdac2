"""How a process reaches the bus: its endpoints, namespace, mode and credentials, from flags or the
environment (RACECAR_CONNECT, RACECAR_NAMESPACE, ...), and the flag of what it asks of the host."""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

from runtime import host_tuning

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass(frozen=True)
class BusConfig:
    """How a process reaches the bus: the endpoints, namespace and Zenoh mode, a Zenoh config file, the open timeout,
    and the credentials and role to present."""

    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    namespace: str = ""
    mode: str = "client"
    zenoh_config: str | None = None  # a JSON5 zenoh config file (TLS...); flags override it
    open_timeout_s: float = 30.0
    credentials: str | None = None  # a credentials directory or one role's file (runtime/access.py)
    role: str | None = None  # whose credential to use; default the node's name

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "BusConfig":
        """The configuration the flags of `add_bus_arguments` give (no role: the node's name is used)."""
        return cls(
            connect=tuple(e for e in args.connect.split(",") if e),
            namespace=args.namespace.strip("/"),
            mode=args.mode,
            zenoh_config=args.zenoh_config,
            open_timeout_s=args.open_timeout,
            credentials=args.credentials,
        )


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the bus flags (--connect, --namespace, --mode, --zenoh-config, --credentials, --open-timeout), each
    defaulting to its RACECAR_* environment variable where it has one."""
    group = parser.add_argument_group("bus")
    group.add_argument("--connect", default=os.environ.get("RACECAR_CONNECT", DEFAULT_ENDPOINT),
                       help="Zenoh endpoint(s) to connect to, comma-separated "
                            "(env RACECAR_CONNECT, default %(default)s)")
    group.add_argument("--namespace", default=os.environ.get("RACECAR_NAMESPACE", ""),
                       help="prefix of every key, e.g. car1 (env RACECAR_NAMESPACE)")
    group.add_argument("--mode", choices=("client", "peer"), default=os.environ.get("RACECAR_MODE", "client"),
                       help="Zenoh session mode (env RACECAR_MODE, default %(default)s)")
    group.add_argument("--zenoh-config", default=os.environ.get("RACECAR_ZENOH_CONFIG"),
                       help="JSON5 Zenoh config file, for settings no flag covers (env RACECAR_ZENOH_CONFIG)")
    group.add_argument("--credentials", default=os.environ.get("RACECAR_CREDENTIALS"),
                       help="credentials directory (`racecar credentials init DIR`) or one role's file; "
                            "required by a router that authenticates (env RACECAR_CREDENTIALS)")
    group.add_argument("--open-timeout", type=float, default=30.0,
                       help="seconds to keep trying to reach the router at start (default %(default)s)")


def add_host_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --host-params: what the service asks of the machine (a host.yaml or a profile's name; env
    RACECAR_HOST_PARAMS)."""
    parser.add_argument_group("host").add_argument(
        "--host-params", default=os.environ.get(host_tuning.HOST_PARAMS_ENV),
        help="what the service asks of the machine: its CPUs' wake-up latency, real-time scheduling "
             f"(default: packaged host.yaml; `{host_tuning.LOCKSTEP_PROFILE}`: its profile without real-time "
             f"priority, which a lockstep run's launcher sets; env {host_tuning.HOST_PARAMS_ENV})")
