"""`racecar keys` and `racecar nodes`: the running stack's graph, like `ros2 topic list -v` with
`ros2 topic hz`, and `ros2 node list` (read-only: the monitor role suffices).

    racecar keys [--window 3] [--json]    every key heard: rate, mean size, publishers, subscribers
    racecar nodes [--json]                each service: alive, age of its health report, role, host, pid

Rates and sizes are measured over the window, on the wall clock (a real-time figure: it depends on
the machine and, on a lockstep stack, on how fast it runs). Publishers and subscribers are what each
service declares in its health report (once a second); tools (this one, a recorder, a view) report
none, so they are not listed."""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field

from racecar.operate.client import RawTap, add_client_arguments, open_tool
from racecar.screen import columns, fit
from runtime import keys
from schemas import NodeHealth, WireError, decode

DEFAULT_WINDOW_S = 3.0  # three health reports (1 Hz) and 120 scans
INBOX_DEPTH = 100_000  # samples in the window: everything the stack sends in a few seconds, counted not kept
HEALTH_PREFIX = keys.HEALTH.format(service="")


@dataclass
class KeyTraffic:
    messages: int = 0
    bytes: int = 0
    publishers: set[str] = field(default_factory=set)
    subscribers: set[str] = field(default_factory=set)

    def row(self, key: str, window_s: float) -> dict:
        return {"key": key, "rate_hz": round(self.messages / window_s, 1),
                "mean_bytes": round(self.bytes / self.messages) if self.messages else None,
                "publishers": sorted(self.publishers), "subscribers": sorted(self.subscribers)}


def register(sub: argparse._SubParsersAction) -> None:
    for name, helptext, func in (("keys", "every key with its rate, size, publishers and subscribers "
                                           "(like ros2 topic list -v, ros2 topic hz)", cmd_keys),
                                 ("nodes", "each service: alive, health age, role, host (like ros2 node list)",
                                  cmd_nodes)):
        parser = sub.add_parser(name, help=helptext, description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
        parser.add_argument("--window", type=float, default=DEFAULT_WINDOW_S,
                            help="wall seconds to listen (default %(default)s)")
        parser.add_argument("--json", action="store_true", help="one JSON array instead of a table")
        add_client_arguments(parser)
        parser.set_defaults(func=func)


def listen(node, window_s: float) -> tuple[dict[str, KeyTraffic], dict[str, tuple[NodeHealth, float]], int]:
    """Every sample on the bus for `window_s`: traffic per key, each service's last health report with
    its arrival (wall, s), and how many samples were dropped."""
    traffic: dict[str, KeyTraffic] = {}
    health: dict[str, tuple[NodeHealth, float]] = {}
    tap = RawTap(node, ["**"], INBOX_DEPTH)
    deadline = time.monotonic() + window_s

    def count(key: str, payload: bytes, arrived_ns: int) -> None:
        entry = traffic.setdefault(key, KeyTraffic())
        entry.messages += 1
        entry.bytes += len(payload)
        if key.startswith(HEALTH_PREFIX):
            try:
                report = decode(NodeHealth, payload)
            except WireError:
                return  # counted as traffic; a bad report names nobody
            health[report.service] = (report, arrived_ns / 1e9)

    try:
        while (remaining := deadline - time.monotonic()) > 0:
            sample = tap.get(timeout=min(remaining, 0.1))
            if sample is not None:
                count(*sample)
    finally:
        for sample in tap.close():
            count(*sample)
    for report, _ in health.values():
        for key in report.publishes:
            traffic.setdefault(key, KeyTraffic()).publishers.add(report.service)
        for key in report.subscribes:
            traffic.setdefault(key, KeyTraffic()).subscribers.add(report.service)
    return traffic, health, tap.dropped


def table(rows: list[dict], heads: tuple[str, ...]) -> list[str]:
    """Rows as aligned text columns, each line cut to the terminal's width."""
    cells = [[str(head) for head in heads]] + [[text(row[h]) for h in heads] for row in rows]
    widths = [max(len(line[i]) for line in cells) for i in range(len(heads))]
    width = columns(sys.stdout) if sys.stdout.isatty() else 10_000
    return [fit("  ".join(c.ljust(w) for c, w in zip(line, widths)).rstrip(), width) for line in cells]


def show(rows: list[dict], heads: tuple[str, ...], as_json: bool) -> None:
    print(json.dumps(rows) if as_json else "\n".join(table(rows, heads)))


def text(value: object) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):
        return ",".join(value) or "-"
    return str(value)


def cmd_keys(args: argparse.Namespace) -> int:
    opened = open_tool(args, "keys")
    if isinstance(opened, int):
        return opened
    node, _ = opened
    with node:
        traffic, health, dropped = listen(node, args.window)
    show([traffic[key].row(key, args.window) for key in sorted(traffic)],
         ("key", "rate_hz", "mean_bytes", "publishers", "subscribers"), args.json)
    if not health:
        print(f"racecar keys: no service's health report in {args.window:g} s: is the stack up, on this "
              "namespace?", file=sys.stderr)
    if dropped:
        print(f"racecar keys: {dropped} samples dropped (counting fell behind): rates are low", file=sys.stderr)
    return 0


def cmd_nodes(args: argparse.Namespace) -> int:
    opened = open_tool(args, "nodes")
    if isinstance(opened, int):
        return opened
    node, _ = opened
    with node:
        prefix = node.key(keys.ALIVE.format(service=""))
        replies = node.session.liveliness().get(node.key(keys.ALIVE.format(service="*")), timeout=args.window)
        alive = {str(r.ok.key_expr)[len(prefix):] for r in replies if r.ok is not None}
        _, health, _ = listen(node, args.window)
    now = time.time()
    rows = []
    for name in sorted(alive | set(health)):
        report, arrived = health.get(name, (None, None))
        rows.append({"node": name, "alive": name in alive,
                     "health_age_s": round(now - arrived, 1) if arrived is not None else None,
                     "role": report.role if report else None, "host": report.host if report else None,
                     "pid": report.pid if report else None})
    show(rows, ("node", "alive", "health_age_s", "role", "host", "pid"), args.json)
    if not rows:
        print("racecar nodes: no node alive and no health report: is the stack up, on this namespace?",
              file=sys.stderr)
        return 1
    return 0
