"""A wall follower written against the wire contract alone (schemas/json, the key table of
README.md), with nothing of this project imported: eclipse-zenoh and the standard library.
The compose test swaps it in for the wall_follower container to show one service can be
replaced without touching the others.

It is the seed report's law in its simplest form: steer by the fitted wall's distance error
and direction, at a constant speed, on `perception/wall`; it answers each estimate on
`drive/nav_0` with that estimate's stamp, and keeps the service's liveliness token and 1 Hz
health report, as every service of the contract does."""
from __future__ import annotations

import json
import os
import queue
import signal
import threading
import time

import zenoh

SIDE = -1  # the right wall, wall_follower.yaml's default
DESIRED_DISTANCE = 1.0  # m, wall_follower.yaml
SPEED = 1.0  # m/s, wall_follower.yaml
KP, KD = 1.0, 0.5  # the seed's gains: distance error and wall direction
MAX_STEERING = 0.34  # rad, car.yaml
HEALTH_PERIOD_S = 1.0  # the contract's health rate
SERVICE = "wall_follower"


def config() -> zenoh.Config:
    settings = {"mode": "client", "connect": {"endpoints": os.environ["RACECAR_CONNECT"].split(",")},
                "scouting": {"multicast": {"enabled": False}}}
    if os.environ.get("RACECAR_CREDENTIALS"):
        with open(os.environ["RACECAR_CREDENTIALS"]) as f:
            settings["transport"] = json.load(f)["transport"]  # a role file is JSON, a Zenoh config section
    return zenoh.Config.from_json5(json.dumps(settings))


def steer(estimate: dict) -> float | None:
    wall = estimate.get("left" if SIDE > 0 else "right")
    if not wall:
        return None
    command = SIDE * KP * (wall["distance"] - DESIRED_DISTANCE) + KD * wall["angle"]
    return max(-MAX_STEERING, min(MAX_STEERING, command))


def main() -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    prefix = os.environ.get("RACECAR_NAMESPACE", "").strip("/")
    key = (lambda k: f"{prefix}/{k}") if prefix else (lambda k: k)
    inbox: queue.Queue[bytes] = queue.Queue(maxsize=1)
    counters = {"perception/wall.received": 0, "perception/wall.invalid": 0, "drive/nav_0.sent": 0}

    def on_wall(sample: zenoh.Sample) -> None:  # a Zenoh thread: hand over the newest, never block
        try:
            inbox.get_nowait()
        except queue.Empty:
            pass
        inbox.put_nowait(sample.payload.to_bytes())

    session = zenoh.open(config())
    try:
        drive = session.declare_publisher(key("drive/nav_0"))
        health = session.declare_publisher(key(f"health/{SERVICE}"))
        session.declare_subscriber(key("perception/wall"), on_wall)
        token = session.liveliness().declare_token(key(f"alive/{SERVICE}"))
        next_health = 0.0
        steering = 0.0
        while not stop.is_set():
            try:
                estimate = json.loads(inbox.get(timeout=0.1))
                stamp = float(estimate["stamp"])
                counters["perception/wall.received"] += 1
            except queue.Empty:
                estimate = None
            except (ValueError, KeyError, TypeError):
                counters["perception/wall.invalid"] += 1
                estimate = None
            if estimate is not None:
                steering = steer(estimate) if steer(estimate) is not None else steering
                drive.put(json.dumps({"stamp": stamp, "speed": SPEED, "steering_angle": steering,
                                      "source": "nav_0"}).encode())
                counters["drive/nav_0.sent"] += 1
            if time.monotonic() >= next_health:
                next_health = time.monotonic() + HEALTH_PERIOD_S
                health.put(json.dumps({"service": SERVICE, "wall_time": time.time(), "counters": counters}).encode())
        token.undeclare()
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
