"""What a view is fed: every message it draws, decoded once on the node's thread
and handed to each sink; the map, asked of the sim (`sim/map`) on a thread of
its own until it answers and again now and then (a restarted sim may load
another one); and the dashboard's status snapshot (racecar/operate/monitor.py)."""
from __future__ import annotations

import threading
from functools import partial
from typing import Protocol

from pydantic import BaseModel

from racecar.operate.monitor import STATUS, STATUS_KEYS, Dashboard
from runtime import keys
from runtime.bus import Node
from schemas import (
    DriveCommand,
    LaserScan,
    OccupancyMap,
    Odometry,
    WallEstimate,
    WireError,
)

VIEWED: tuple[tuple[str, type[BaseModel]], ...] = (
    *STATUS,  # the dashboard's, handed to it from here
    (keys.SCAN, LaserScan),
    (keys.ODOM, Odometry),
    (keys.WALL, WallEstimate),
    (keys.DRIVE_NAV, DriveCommand),
    (keys.DRIVE_OUT, DriveCommand),
)
MAP_ASK_TIMEOUT_S = 2.0  # the sim answers at once; this covers a slow remote link
MAP_RECHECK_S = 5.0  # how often the map is asked again, for a sim restarted on another map


class Sink(Protocol):
    def take(self, key: str, message: BaseModel) -> None:
        """A message of `key` (relative, e.g. `scan`); called on the node's or the map thread: short, never blocks."""

    def close(self) -> None: ...


class ViewFeed:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.sinks: list[Sink] = []
        self._lock = threading.Lock()  # the sinks and the map, between the node's and the map thread
        self.dashboard = Dashboard(node, fed=True)  # its statuses are among VIEWED: decoded once, here
        self.map: OccupancyMap | None = None
        self._stop = threading.Event()
        for key, model in VIEWED:
            node.subscribe(key, model, partial(self._fan, key))
        self._map_thread = threading.Thread(target=self._watch_map, name="view-map", daemon=True)
        self._map_thread.start()

    def add(self, sink: Sink) -> None:
        """Feed `sink` from now on, starting with the map if it is known."""
        with self._lock:
            self.sinks.append(sink)
            if self.map is not None:
                sink.take(keys.SIM_MAP, self.map)

    def _fan(self, key: str, message: BaseModel) -> None:
        if key in STATUS_KEYS:
            self.dashboard.take(message)
        with self._lock:
            sinks = list(self.sinks)
        for sink in sinks:
            sink.take(key, message)

    def _watch_map(self) -> None:
        while not self._stop.is_set():
            try:
                occupancy = self.node.ask(keys.SIM_MAP, None, OccupancyMap, MAP_ASK_TIMEOUT_S)
            except WireError as exc:
                self.node.invalid(keys.SIM_MAP, f"the sim's map reply is not an OccupancyMap: {exc}")
                occupancy = None
            if occupancy is not None and occupancy != self.map:
                with self._lock:
                    self.map = occupancy
                    sinks = list(self.sinks)
                for sink in sinks:
                    sink.take(keys.SIM_MAP, occupancy)
            self._stop.wait(MAP_RECHECK_S if self.map is not None else MAP_ASK_TIMEOUT_S)

    def close(self) -> None:
        self._stop.set()
        self._map_thread.join(timeout=MAP_ASK_TIMEOUT_S + 1.0)
        self.dashboard.close()
        for sink in self.sinks:
            sink.close()
