"""`racecar teleop`: drive the car from the keyboard, locally or over the
network (the operator role), like teleop_twist_keyboard with a dead-man:

    w / up      faster (reverse below 0)     a / left    steer left
    s / down    slower                       d / right   steer right
    space       stop now (speed and steering 0)   c      steering centred
    q           quit

Commands go out on drive/teleop, the mux's top priority, only while keys keep
arriving (within `deadman` of the last one; a held key repeats). Let go and
publishing stops: the mux's teleop timeout hands the car back to navigation
and the safety controller. Stamps are the car's sim time when the command
arrives (its last clock plus the time since, plus the measured round trip), so
the mux judges a command's age the same way over a slow link; one held up
longer than the mux's timeout is never executed."""
from __future__ import annotations

import argparse
import math
import os
import select
import sys
import termios
import threading
import time
import tty
from dataclasses import dataclass

import zenoh

from racecar.operate.client import add_client_arguments, open_tool
from racecar.screen import LiveLine
from runtime import access, keys
from runtime.bus import Node
from runtime.params import CarParams, TeleopParams, load
from schemas import Clock, DriveCommand, MuxStatus, ParamsReply, SimStatus, WireError

FASTER, SLOWER, LEFT, RIGHT = ("w", "\x1b[A"), ("s", "\x1b[B"), ("a", "\x1b[D"), ("d", "\x1b[C")
STOP, CENTRE, QUIT = (" ",), ("c",), ("q",)
RTT_TIMEOUT_S = 2.0


@dataclass
class Keyboard:
    """The command the keys have set and whether the dead-man is held (pure: keys and times in)."""

    teleop: TeleopParams
    car: CarParams
    speed: float = 0.0
    steering: float = 0.0
    last_key: float = -math.inf
    quit: bool = False

    def press(self, key: str, now: float) -> None:
        t, car = self.teleop, self.car
        if key in QUIT:
            self.quit = True
            return
        if key in FASTER:
            self.speed = min(self.speed + t.speed_step, car.max_speed)
        elif key in SLOWER:
            self.speed = max(self.speed - t.speed_step, -car.max_speed)
        elif key in LEFT:
            self.steering = min(self.steering + t.steering_step, car.max_steering_angle)
        elif key in RIGHT:
            self.steering = max(self.steering - t.steering_step, -car.max_steering_angle)
        elif key in STOP:
            self.speed, self.steering = 0.0, 0.0
        elif key in CENTRE:
            self.steering = 0.0
        else:
            return  # not ours: it does not hold the dead-man either
        self.speed, self.steering = round(self.speed, 6), round(self.steering, 6)
        self.last_key = now

    def engaged(self, now: float) -> bool:
        return now - self.last_key <= self.teleop.deadman


def split_keys(data: str) -> list[str]:
    """Keys from what the terminal sent: arrows are three-character escape sequences."""
    out, i = [], 0
    while i < len(data):
        if data.startswith("\x1b[", i) and i + 2 < len(data):
            out.append(data[i:i + 3])
            i += 3
        else:
            out.append(data[i])
            i += 1
    return out


class CarClock:
    """The car's sim time as seen from here: its last clock tick, run on at the sim's time scale,
    plus the round trip, i.e. what the mux's clock will read when a command sent now arrives."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.tick: tuple[float, float] | None = None  # (sim stamp, wall time of arrival)
        self.time_scale = 1.0
        self.rtt: float | None = None

    def on_clock(self, clock: Clock) -> None:
        with self.lock:
            self.tick = (clock.stamp, time.monotonic())

    def on_status(self, status: SimStatus) -> None:
        with self.lock:
            self.time_scale = status.time_scale

    def at_arrival(self) -> float | None:
        with self.lock:
            if self.tick is None:
                return None
            stamp, arrived = self.tick
            return stamp + (time.monotonic() - arrived + (self.rtt or 0.0)) * self.time_scale


class Teleop:
    def __init__(self, node: Node, params: TeleopParams, car: CarParams) -> None:
        self.node = node
        self.params = params
        self.keyboard = Keyboard(params, car)
        self.clock = CarClock()
        self.mux: MuxStatus | None = None
        self.sent = 0
        self.pub = node.publisher(keys.DRIVE_TELEOP, DriveCommand)
        node.subscribe(keys.CLOCK, Clock, self.clock.on_clock)
        node.subscribe(keys.SIM_STATUS, SimStatus, self.clock.on_status)
        node.subscribe(keys.MUX_STATUS, MuxStatus, self._on_mux)
        self._rtt_thread = threading.Thread(target=self._measure_rtt, name="teleop-rtt", daemon=True)
        self._rtt_thread.start()

    def _on_mux(self, status: MuxStatus) -> None:
        self.mux = status

    def _measure_rtt(self) -> None:
        """A query to the mux and back, every rtt_period (its own thread: a query blocks)."""
        key = keys.PARAMS_GET.format(service="mux")
        while self.node.running:
            started = time.monotonic()
            try:
                answered = self.node.ask(key, None, ParamsReply, RTT_TIMEOUT_S) is not None
            except zenoh.ZError:  # the session closed under us: teleop is quitting
                return
            except WireError:  # an answer, if not a good one: the round trip is what counts
                answered = True
            if answered:
                self.clock.rtt = time.monotonic() - started
            time.sleep(max(0.0, self.params.rtt_period - (time.monotonic() - started)))  # the period, not a wait

    def tick(self, now: float) -> None:
        """Publish the keys' command if the dead-man is held and the car's clock is known."""
        stamp = self.clock.at_arrival()
        if self.keyboard.engaged(now) and stamp is not None:
            self.pub.put(DriveCommand(stamp=stamp, speed=self.keyboard.speed, steering_angle=self.keyboard.steering,
                                      source="teleop"))
            self.sent += 1

    def status(self, now: float) -> str:
        """One line, what matters first (a narrow terminal cuts the end): whether the keys drive, what
        the car is told, and that letting go gives the car back to autonomy (or that keys take it
        at teleop's own speed, not at the speed autonomy drives)."""
        k, m = self.keyboard, self.mux
        engaged = k.engaged(now)
        held = "DRIVING, let go: back to autonomy" if engaged else "released: not publishing"
        car = (f"mux forwards {m.active or 'STOP'}: {m.output.speed:+.2f} m/s {m.output.steering_angle:+.2f} rad"
               if m is not None else "mux: not heard yet")
        rtt = f"{self.clock.rtt * 1000:.0f} ms" if self.clock.rtt is not None else "--"
        clock = "" if self.clock.tick is not None else " | waiting for the car's clock"
        # Released, the speed a key takes over at comes first: teleop's own, not the one autonomy drives at.
        parts = ([held, car, f"keys at {k.speed:+.2f} m/s {k.steering:+.2f} rad"] if engaged
                 else [held, f"keys take over at {k.speed:+.2f} m/s", car])
        return " | ".join(parts) + f" | rtt {rtt} | sent {self.sent}{clock}"


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("teleop", help="drive the car from the keyboard, with a dead-man (operator role)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", help="teleop parameter file (default: packaged teleop.yaml)")
    parser.add_argument("--car-params", help="car parameter file, for the limits (default: packaged car.yaml)")
    add_client_arguments(parser, access.OPERATOR)
    parser.set_defaults(func=cmd_teleop)


def cmd_teleop(args: argparse.Namespace) -> int:
    if not os.isatty(sys.stdin.fileno()):
        print("racecar teleop: needs a terminal to read keys from", file=sys.stderr)
        return 2
    params, car = load(TeleopParams, args.params), load(CarParams, args.car_params)
    opened = open_tool(args, "teleop")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    saved = termios.tcgetattr(sys.stdin.fileno())
    with node:
        teleop = Teleop(node, params, car)
        period = 1.0 / params.publish_rate
        live = LiveLine(sys.stdout)
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        try:
            tty.setcbreak(sys.stdin.fileno())  # keys one by one, unechoed; Ctrl-C still interrupts
            while not shutdown.requested and not teleop.keyboard.quit:
                deadline = time.monotonic() + period
                ready, _, _ = select.select([sys.stdin], [], [], 0.0)
                if ready:
                    for key in split_keys(os.read(sys.stdin.fileno(), 64).decode(errors="ignore")):
                        teleop.keyboard.press(key, time.monotonic())
                node.spin_until(deadline)  # handle the clock and status received meanwhile
                now = time.monotonic()
                teleop.tick(now)
                live.show(teleop.status(now))
        finally:
            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, saved)
            live.done()
    return 0
