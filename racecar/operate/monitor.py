"""`racecar monitor`: a live view of a running car from anywhere on the
network, read-only (the monitor role suffices):

    racecar monitor --connect tcp/CAR:7447 --credentials monitor.json5
    racecar monitor --json            # one JSON line per refresh, for scripts

Shows sim time and real-time factor, speed and steering, wall distance and
error, the follower's mode and which speed limit is active, the mux's active input with every input's age and
any lock, the safety state with its reason and iTTC, each node's liveness and
health counters, late commands, and how old each node's last health report is
on arrival (the link's delay, with the clocks of both hosts in step)."""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import zenoh
from pydantic import BaseModel

from racecar.operate.client import add_client_arguments, open_tool
from runtime import access, keys
from runtime.bus import Node
from schemas import FollowerStatus, MuxStatus, NodeHealth, SafetyStatus, SimStatus, VehicleState

REFRESH_HZ = 4.0  # screen and --json refreshes per wall second
STALE_S = 2.0  # a node whose health is older than this (wall s) is shown as silent
COUNTER_SUFFIXES = ("invalid", "dropped", "handler_errors")  # the health counters worth a human's eye


@dataclass
class CarView:
    """The latest of everything the dashboard shows (pure: fed messages, asked for a snapshot)."""

    state: VehicleState | None = None
    sim: SimStatus | None = None
    follower: FollowerStatus | None = None
    mux: MuxStatus | None = None
    safety: SafetyStatus | None = None
    health: dict[str, tuple[NodeHealth, float]] = field(default_factory=dict)  # service -> (report, arrival)
    alive: set[str] = field(default_factory=set)
    received: int = 0

    def take(self, message: BaseModel, arrival: float) -> None:
        self.received += 1
        if isinstance(message, VehicleState):
            self.state = message
        elif isinstance(message, SimStatus):
            self.sim = message
        elif isinstance(message, FollowerStatus):
            self.follower = message
        elif isinstance(message, MuxStatus):
            self.mux = message
        elif isinstance(message, SafetyStatus):
            self.safety = message
        elif isinstance(message, NodeHealth):
            self.health[message.service] = (message, arrival)

    def snapshot(self, now: float) -> dict[str, Any]:
        """Everything shown, as plain data (now: wall time, for the ages)."""
        s, f, m, sa, sim = self.state, self.follower, self.mux, self.safety, self.sim
        wall = s.wall_distance(f.side) if s is not None and f is not None else None
        nodes = {}
        for name in sorted(set(access.SERVICES) | set(self.health) | self.alive):
            report, arrival = self.health.get(name, (None, None))
            nodes[name] = {
                "alive": name in self.alive,
                "health_age_s": round(now - arrival, 2) if arrival is not None else None,
                "link_delay_s": round(arrival - report.wall_time, 3) if report is not None else None,
                "counters": {k: v for k, v in (report.counters if report else {}).items()
                             if k.endswith(COUNTER_SUFFIXES) and v},
            }
        return {
            "sim_time": s.stamp if s else None,
            "realtime_factor": sim.realtime_factor if sim else None,
            "late_commands": sim.late_commands if sim else None,
            "speed": s.speed if s else None,
            "steering_angle": s.steering_angle if s else None,
            "collided": s.collided if s else None,
            "wall_distance": wall,
            "wall_error": wall - f.desired_distance if wall is not None and f is not None else None,
            "estimated_distance": f.estimated_distance if f else None,
            "follower_mode": f.mode if f else None,
            "speed_limit": f.speed_limit if f else None,
            "mux_active": m.active if m else None,
            "mux_input_age": m.input_age if m else {},
            "mux_locked": m.locked if m else [],
            "mux_lock_reason": m.lock_reason if m else None,
            "safety_engaged": sa.engaged if sa else None,
            "safety_reason": sa.reason if sa else None,
            "ittc": sa.ittc if sa else None,
            "nodes": nodes,
        }


def _fmt(value: Any, unit: str = "", digits: int = 2) -> str:
    if value is None:
        return "--"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def render(snap: dict[str, Any]):
    """The snapshot as a rich renderable."""
    from rich.console import Group
    from rich.table import Table

    car = Table(title="car", show_header=False, expand=True)
    car.add_row("sim time", _fmt(snap["sim_time"], " s"), "real-time factor", _fmt(snap["realtime_factor"]))
    car.add_row("speed", _fmt(snap["speed"], " m/s"), "steering", _fmt(snap["steering_angle"], " rad"))
    car.add_row("wall", _fmt(snap["wall_distance"], " m"), "error", _fmt(snap["wall_error"], " m"))
    car.add_row("follower", _fmt(snap["follower_mode"]), "speed limit", _fmt(snap["speed_limit"]))
    car.add_row("late commands", _fmt(snap["late_commands"]), "", "")
    car.add_row("COLLIDED" if snap["collided"] else "", "", "", "")
    mux = Table(title=f"mux: {snap['mux_active'] or 'STOP (no valid input)'}", expand=True)
    mux.add_column("input")
    mux.add_column("age")
    for name, age in snap["mux_input_age"].items():
        mux.add_row(name, _fmt(age, " s"))
    if snap["mux_locked"]:
        mux.add_row("LOCKED", snap["mux_lock_reason"] or ", ".join(snap["mux_locked"]))
    safety = Table(title="safety", show_header=False, expand=True)
    safety.add_row("STOP" if snap["safety_engaged"] else "clear", _fmt(snap["safety_reason"]),
                   "iTTC", _fmt(snap["ittc"], " s"))
    nodes = Table(title="nodes", expand=True)
    for column in ("node", "alive", "health age", "link delay", "counters"):
        nodes.add_column(column)
    for name, n in snap["nodes"].items():
        silent = n["health_age_s"] is None or n["health_age_s"] > STALE_S
        age = _fmt(n["health_age_s"], " s") + (" SILENT" if silent else "")
        nodes.add_row(name, "yes" if n["alive"] else "NO", age, _fmt(n["link_delay_s"], " s", 3),
                      ", ".join(f"{k} {v}" for k, v in n["counters"].items()))
    return Group(car, mux, safety, nodes)


# The car's status messages the dashboard shows (beside every node's health and liveliness).
STATUS: tuple[tuple[str, type[BaseModel]], ...] = (
    (keys.SIM_STATE, VehicleState), (keys.SIM_STATUS, SimStatus), (keys.FOLLOWER_STATUS, FollowerStatus),
    (keys.MUX_STATUS, MuxStatus), (keys.SAFETY_STATUS, SafetyStatus))
STATUS_KEYS = frozenset(key for key, _ in STATUS)


class Dashboard:
    """The bus side: subscriptions into a CarView, under a lock (the node's thread writes, the screen reads)."""

    def __init__(self, node: Node, fed: bool = False) -> None:
        """`fed`: the status messages come through `take()` from whoever subscribes to them already
        (the live view's feed), so they are not decoded twice; health and liveliness are its own."""
        self.node = node
        self.view = CarView()
        self.lock = threading.Lock()
        for key, model in () if fed else STATUS:
            node.subscribe(key, model, self._take)
        node.subscribe(keys.HEALTH.format(service="*"), NodeHealth, self._take, depth=len(access.SERVICES))
        prefix = node.key(keys.ALIVE.format(service=""))
        self._liveliness = node.session.liveliness().declare_subscriber(
            node.key(keys.ALIVE.format(service="*")), lambda sample: self._alive(sample, prefix), history=True)

    def take(self, message: BaseModel) -> None:
        """A status message (STATUS) someone else subscribed to."""
        self._take(message)

    def _take(self, message: BaseModel) -> None:
        with self.lock:
            self.view.take(message, time.time())

    def _alive(self, sample: zenoh.Sample, prefix: str) -> None:  # a Zenoh thread: a set update, no more
        name = str(sample.key_expr)[len(prefix):]
        with self.lock:
            (self.view.alive.add if sample.kind == zenoh.SampleKind.PUT else self.view.alive.discard)(name)

    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return self.view.snapshot(time.time())

    def close(self) -> None:
        self._liveliness.undeclare()


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("monitor", help="a live dashboard of a running car, local or remote (read-only)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON line per refresh instead")
    parser.add_argument("--count", type=int, help="exit after this many refreshes")
    parser.add_argument("--rate", type=float, default=REFRESH_HZ, help="refreshes per second (default %(default)s)")
    add_client_arguments(parser, access.MONITOR)
    parser.set_defaults(func=cmd_monitor)


def cmd_monitor(args: argparse.Namespace) -> int:
    opened = open_tool(args, "dashboard")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    with node:
        dashboard = Dashboard(node)
        period = 1.0 / args.rate
        refreshes = 0
        try:
            if args.json:
                while not shutdown.requested and (args.count is None or refreshes < args.count):
                    node.spin_until(time.monotonic() + period)
                    print(json.dumps(dashboard.snapshot()), flush=True)
                    refreshes += 1
            else:
                try:
                    from rich.live import Live
                except ImportError:
                    print("racecar monitor: the dashboard needs rich (pip install -e '.[tools]'), "
                          "or use --json", file=sys.stderr)
                    return 2
                with Live(render(dashboard.snapshot()), refresh_per_second=args.rate, screen=False) as live:
                    while not shutdown.requested and (args.count is None or refreshes < args.count):
                        node.spin_until(time.monotonic() + period)
                        live.update(render(dashboard.snapshot()))
                        refreshes += 1
        except BrokenPipeError:
            pass
        finally:
            dashboard.close()
    return 0
