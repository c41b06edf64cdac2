"""`python -m services.<name>`: the entry point every service shares."""
from __future__ import annotations

import argparse
import logging
from typing import Callable, TypeVar

from runtime import access, host_tuning
from runtime.bus.config import BusConfig, add_bus_arguments, add_host_arguments
from runtime.bus.logs import setup_logging
from runtime.bus.node import Node
from runtime.bus.shutdown import ServiceFailed, Shutdown
from runtime.params import HostParams, ParamError, load

C = TypeVar("C")


def service_main(name: str, description: str, add_arguments: Callable[[argparse.ArgumentParser], None],
                 configure: Callable[[argparse.Namespace], C], run: Callable[[Node, C], None],
                 argv: list[str] | None = None) -> int:
    """The `python -m services.<name>` entry point every service shares: parse
    flags, `configure` (load and validate parameters, before touching the bus),
    open the node, let `run` declare and spin, and always close the session."""
    parser = argparse.ArgumentParser(prog=f"python -m services.{name}", description=description)
    add_arguments(parser)
    add_bus_arguments(parser)
    add_host_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging()
    logger = logging.getLogger(name)
    try:
        config = configure(args)
        host = load(HostParams, args.host_params)
    except (ParamError, ValueError) as exc:
        logger.error("bad configuration: %s", exc)
        return 2
    shutdown = Shutdown().install()
    tuning = host_tuning.tune(name, host, logger)  # before the session: its threads inherit the scheduling
    try:
        try:
            node = Node(name, BusConfig.from_args(args), shutdown)
        except access.CredentialsError as exc:
            logger.error("bad credentials: %s", exc)
            return 2
        except ConnectionError as exc:
            logger.error("%s", exc)
            return 1
        node.counters.add_all(("cpu_wake_latency.held", int(tuning.wake.held)), ("realtime_priority", tuning.realtime))
        with node:
            try:
                run(node, config)
            except ServiceFailed as exc:
                logger.error("%s", exc)
                return exc.code
        return 0
    finally:
        tuning.release()
