"""What the sim would refuse at start (a map, a start pose inside a wall or outside the map's
walls, an obstacle, an end zone), found in this process before anything is spawned: one line and
exit 2, not a process that dies after seconds with its reason in a log's tail."""
from __future__ import annotations

import argparse

from services.sim import node as sim_node


def check_sim(sim_args: list[str]) -> None:
    """ValueError (a ParamError or MapError included) naming what the sim would refuse in `sim_args`."""
    parser = argparse.ArgumentParser(add_help=False, exit_on_error=False)
    sim_node.add_arguments(parser)
    try:
        parsed, _ = parser.parse_known_args(sim_args)
    except argparse.ArgumentError as exc:
        raise ValueError(str(exc)) from None
    sim_node.configure(parsed)
