"""The wall follower's side of the bus, written against the wire contract alone: eclipse-zenoh and
the standard library, nothing of the racecar project imported. You should not need to edit this file:
your steering law is in follower.py.

What a wall follower does on the bus (the key table: docs/concepts/keys.md; the messages'
JSON Schemas: schemas/json/ in the racecar repository):

- subscribes to `perception/wall` (WallEstimate, JSON) and answers every estimate with one
  `drive/nav_0` command (DriveCommand, JSON) carrying the estimate's stamp;
- answers `wall_follower/params` queries (FollowerParamsUpdate in, ParamsReply out): that is how
  `racecar grade` gives it each case's side, speed and desired distance;
- declares the liveliness token `alive/wall_follower` once it listens, and reports its counters on
  `health/wall_follower` about once a second (NodeHealth);
- takes part in the lockstep clock (docs/concepts/clocks.md): while the token `alive/lockstep`
  exists, it publishes on `lockstep/wall_follower`, after it has handled what it had, how many
  messages it has sent and consumed (LoopAck), so the simulator waits for its answer to every scan
  and a graded run is the same run every time; and it sends with congestion control BLOCK then, so
  nothing it says is lost.

`Loop` below is that contract without the network (unit-tested in test_follower.py); `run()` connects
it to Zenoh."""
from __future__ import annotations

import json
import math
import os
import queue
import signal
import sys
import threading
import time
from typing import Callable

SERVICE = "wall_follower"  # the name the stack knows the follower by (its keys, its lockstep account)
WALL, DRIVE = "perception/wall", "drive/nav_0"
PARAMS = f"{SERVICE}/params"
HEALTH, ALIVE, LOOP_ACK = f"health/{SERVICE}", f"alive/{SERVICE}", f"lockstep/{SERVICE}"
LOCKSTEP_ACTIVE = "alive/lockstep"  # the lockstep simulator's liveliness token
DEFAULT_CONNECT = "tcp/127.0.0.1:7447"  # Zenoh's default port, where `racecar up` and `racecar grade` listen
HEALTH_PERIOD_S = 1.0  # the contract's health rate (every service reports about once a second)
WAIT_S = 0.1  # longest wait for input before the loop looks at its health timer again
RETRY_S = 0.5  # between attempts to reach a router that is not there yet
SAID_AT_MOST = 3  # refused estimates printed (40 a second would bury everything else the follower prints)
JSON = "application/json"
MAX_SPEED = 4.0  # m/s, the car's (car.yaml max_speed)

# (speed m/s, steering angle rad, left positive) for an estimate and the parameters in force
Law = Callable[[dict, dict], "tuple[float, float]"]


def check(params: dict) -> str | None:
    """What is wrong with the parameters every follower has (side, velocity, desired_distance), in one
    line, or None."""
    if params.get("side") not in (-1, 1):
        return f"side: -1 or 1, not {params.get('side')!r}"
    for name in ("velocity", "desired_distance"):
        value = params.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"{name}: a number, not {value!r}"
    if not 0.0 <= params["velocity"] <= MAX_SPEED:
        return f"velocity: 0 to {MAX_SPEED:g} m/s (the car's), not {params['velocity']:g}"
    if params["desired_distance"] <= 0.0:
        return f"desired_distance: more than 0 m, not {params['desired_distance']:g}"
    return None


class Loop:
    """The follower's bookkeeping, with no network: parameters, the commands it answers estimates
    with, and the counters its health report and its lockstep account carry."""

    def __init__(self, law: Law, params: dict, validate: Callable[[dict], "str | None"]) -> None:
        self.law = law
        self.params = dict(params)
        self.validate = validate  # a change's problem in one line, or None
        self.incarnation = os.urandom(8).hex()  # a new one per start: the simulator sees a restarted follower
        self.counters = {f"{WALL}.handled": 0, f"{WALL}.invalid": 0, f"{WALL}.dropped": 0, f"{DRIVE}.sent": 0,
                         f"{PARAMS}.queries": 0}

    def on_estimate(self, payload: bytes) -> dict | None:
        """The command answering one estimate, or None (counted invalid) if the payload is not one."""
        try:
            estimate = json.loads(payload)
            stamp = float(estimate["stamp"])
            speed, steering = self.law(estimate, self.params)
            speed, steering = float(speed), float(steering)
            if not (math.isfinite(speed) and math.isfinite(steering)):
                raise ValueError(f"the law returned speed {speed}, steering {steering}")
        except (ValueError, KeyError, TypeError) as exc:
            self.counters[f"{WALL}.invalid"] += 1
            refused = self.counters[f"{WALL}.invalid"]
            if refused <= SAID_AT_MOST:  # the first few said, the rest only counted (health/wall_follower)
                more = "; further ones are only counted" if refused == SAID_AT_MOST else ""
                print(f"{SERVICE}: an estimate refused: {exc!r}{more}", file=sys.stderr)
            return None
        self.counters[f"{WALL}.handled"] += 1
        self.counters[f"{DRIVE}.sent"] += 1
        return {"stamp": stamp, "speed": speed, "steering_angle": steering, "source": "nav_0"}

    def dropped(self, count: int) -> None:
        """Estimates passed over for a newer one (real time only: lockstep waits for each answer)."""
        self.counters[f"{WALL}.dropped"] += count

    def on_params(self, payload: bytes) -> dict:
        """The reply to a `wall_follower/params` query: an empty payload reads the parameters; a JSON
        object changes the ones it names, all or nothing."""
        self.counters[f"{PARAMS}.queries"] += 1
        if not payload.strip():
            return {"ok": True, "message": "parameters", "params": dict(self.params)}
        try:
            change = json.loads(payload)
            if not isinstance(change, dict):
                raise ValueError("not a JSON object")
        except ValueError as exc:
            return {"ok": False, "message": f"not a parameter change: {exc}", "params": dict(self.params)}
        change = {k: v for k, v in change.items() if v is not None}  # null: left as it is (FollowerParamsUpdate)
        unknown = sorted(set(change) - set(self.params))
        proposed = {**self.params, **change}
        problem = f"unknown parameter(s): {', '.join(unknown)}" if unknown else self.validate(proposed)
        if problem:
            return {"ok": False, "message": problem, "params": dict(self.params)}
        self.params = proposed
        return {"ok": True, "message": "changed " + ", ".join(f"{k}={v}" for k, v in change.items()),
                "params": dict(self.params)}

    def loop_ack(self) -> dict:
        """This follower's lockstep account (LoopAck): what it has sent and consumed since it started."""
        consumed = sum(self.counters[f"{WALL}.{fate}"] for fate in ("handled", "invalid", "dropped"))
        return {"service": SERVICE, "incarnation": self.incarnation, "sent": {DRIVE: self.counters[f"{DRIVE}.sent"]},
                "consumed": {WALL: consumed}}

    def health(self) -> dict:
        return {"service": SERVICE, "wall_time": time.time(), "counters": dict(self.counters), "pid": os.getpid(),
                "publishes": [DRIVE, HEALTH], "subscribes": [WALL]}


def _config(connect: str):
    import zenoh

    settings = {"mode": "client", "connect": {"endpoints": connect.split(",")},
                "scouting": {"multicast": {"enabled": False}}}
    return zenoh.Config.from_json5(json.dumps(settings))


def _open(connect: str, stop: threading.Event):
    """A session with the router, waiting for one to listen (a follower may start before the grader);
    None if stopped first."""
    import zenoh

    said = False
    while not stop.is_set():
        try:
            return zenoh.open(_config(connect))
        except zenoh.ZError:
            if not said:
                print(f"{SERVICE}: waiting for a router at {connect} (`racecar grade --follower external`, or "
                      "RACECAR_CONNECT naming another)", file=sys.stderr, flush=True)
                said = True
            stop.wait(RETRY_S)
    return None


def run(law: Law, params: dict, validate: Callable[[dict], "str | None"]) -> int:
    """Serve the law on the bus until SIGINT or SIGTERM. The router is RACECAR_CONNECT's (default
    tcp/127.0.0.1:7447); RACECAR_NAMESPACE puts the keys under a car's name."""
    import zenoh

    connect = os.environ.get("RACECAR_CONNECT", DEFAULT_CONNECT)
    prefix = os.environ.get("RACECAR_NAMESPACE", "").strip("/")
    key = (lambda k: f"{prefix}/{k}") if prefix else (lambda k: k)
    loop = Loop(law, params, validate)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    # Everything Zenoh's threads bring goes through one queue to this thread, so the law, the
    # parameters and the counters are only ever touched here, in arrival order.
    inbox: queue.Queue = queue.Queue()
    session = _open(connect, stop)
    if session is None:
        return 0  # stopped before a router answered
    try:
        control = {"priority": zenoh.Priority.INTERACTIVE_HIGH, "express": True}  # the control loop's priority
        enc = zenoh.Encoding(JSON)
        # Real time: a full queue drops (a stalled peer must not stall the car); lockstep: nothing may be lost.
        drive = {False: session.declare_publisher(key(DRIVE), encoding=enc, **control,
                                                  congestion_control=zenoh.CongestionControl.DROP),
                 True: session.declare_publisher(key(DRIVE), encoding=enc, **control,
                                                 congestion_control=zenoh.CongestionControl.BLOCK)}
        ack = session.declare_publisher(key(LOOP_ACK), encoding=enc, **control,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        health = session.declare_publisher(key(HEALTH), encoding=enc)
        session.declare_subscriber(key(WALL), lambda s: inbox.put(("wall", s.payload.to_bytes())))
        session.declare_queryable(key(PARAMS), lambda q: inbox.put(("params", q)))
        session.liveliness().declare_subscriber(
            key(LOCKSTEP_ACTIVE), lambda s: inbox.put(("lockstep", s.kind == zenoh.SampleKind.PUT)), history=True)
        token = session.liveliness().declare_token(key(ALIVE))  # listening now: whoever waits may go on
        lockstep = ack_due = False
        next_health = 0.0
        while not stop.is_set():
            try:
                items = [inbox.get(timeout=WAIT_S)]
            except queue.Empty:
                items = []
            while not inbox.empty():
                items.append(inbox.get_nowait())
            walls = [payload for kind, payload in items if kind == "wall"]
            loop.dropped(max(0, len(walls) - 1))  # only the newest estimate is steered by
            for kind, item in items:
                if kind == "lockstep":
                    lockstep = ack_due = item
                elif kind == "params":
                    payload = item.payload.to_bytes() if item.payload is not None else b""
                    item.reply(item.key_expr, json.dumps(loop.on_params(payload)).encode(), encoding=enc)
            if walls:
                command = loop.on_estimate(walls[-1])
                if command is not None:
                    drive[lockstep].put(json.dumps(command).encode())
                ack_due = lockstep
            if ack_due and inbox.empty():  # all it had is handled: tell the simulator
                ack.put(json.dumps(loop.loop_ack()).encode())
                ack_due = False
            if time.monotonic() >= next_health:
                next_health = time.monotonic() + HEALTH_PERIOD_S
                health.put(json.dumps(loop.health()).encode())
        token.undeclare()
    finally:
        session.close()
    return 0
