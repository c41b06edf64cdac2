"""The mux as a service: one subscription per configured input (mux.yaml),
drive/out and mux/status out. Time is the sim's `clock`, so timeouts hold at
any time scale."""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from functools import partial

from runtime import keys
from runtime.bus import Node
from runtime.param_server import ParamServer
from runtime.params import CarParams, MuxParams, load
from runtime.sim_time import SimTime
from schemas import Clock, DriveCommand, MuxStatus
from services.mux.arbiter import Arbiter, MuxInput, Selection

DESCRIPTION = "Priority mux: forwards the highest-priority valid drive input to drive/out."
INPUT_DEPTH = 4  # commands kept per input while the node is busy: all of a burst is seen, in order


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The mux's own flags: --timeout, --params, --car-params."""
    parser.add_argument("--timeout", type=float, help="seconds every input stays valid (default: each input's, "
                                                      "from mux.yaml)")
    parser.add_argument("--params", help="mux parameter file (default: packaged mux.yaml)")
    parser.add_argument("--car-params", help="car parameter file, whose speed and steering limits every forwarded "
                                             "command is held to (default: packaged car.yaml)")


@dataclass(frozen=True)
class MuxConfig:
    """The mux's configuration: its parameters (mux.yaml) and the car whose limits it holds commands to."""

    params: MuxParams
    car: CarParams  # whose limits every forwarded command is held to


def configure(args: argparse.Namespace) -> MuxConfig:
    """mux.yaml (with every input's timeout set by --timeout, if given) and car.yaml, validated before the bus is
    touched."""
    params = load(MuxParams, args.params, load(MuxParams, args.params).with_timeout(args.timeout))
    return MuxConfig(params, load(CarParams, args.car_params))


class MuxService:
    """The mux node: hears the clock, every input and every lock's key, and sends the arbiter's selection on drive/out
    with a status on mux/status; its parameters change at run time (mux/params/set)."""

    def __init__(self, node: Node, config: MuxConfig) -> None:
        params = config.params
        self.params = params
        self.car = config.car
        self.arbiter = Arbiter.from_params(params, config.car)
        self.time = SimTime()
        self.last_output: tuple[Selection, float] | None = None  # (selection, stamp)
        self.clamped = 0  # outputs held to the car's limits
        self.out_pub = node.publisher(keys.DRIVE_OUT, DriveCommand)
        self.status_pub = node.publisher(keys.MUX_STATUS, MuxStatus)
        self.node = node
        node.subscribe(keys.CLOCK, Clock, self.on_clock)
        for mux_input in self.arbiter.inputs:
            node.subscribe(mux_input.key, DriveCommand, partial(self.on_input, mux_input), depth=INPUT_DEPTH)
        for lock in self.arbiter.locks:
            node.subscribe(lock.key, keys.message_type(lock.key), partial(self.on_heartbeat, lock.name))
        ParamServer(node, lambda: self.params, self.retune)

    def retune(self, params: MuxParams) -> None:
        """New parameters at run time; the keys it listens on are fixed at start."""
        def wiring(p: MuxParams) -> tuple:
            return [(i.name, i.key) for i in p.inputs], [(lock.name, lock.key) for lock in p.locks]
        if wiring(params) != wiring(self.params):
            raise ValueError("the mux's input and lock names and keys are fixed at start: restart it to change them")
        self.arbiter = self.arbiter.retuned(params)
        self.params = params

    def on_clock(self, clock: Clock) -> None:
        """Take the sim's time (jumped back: a new sim, everything heard forgotten), and publish if due."""
        if self.time.update(clock.stamp):
            self.node.log.warning("sim time jumped back to %.3f s: a new sim, forgetting every input", clock.stamp)
            self.arbiter.forget()
            self.last_output = None
        now = self.now
        assert now is not None  # set by the update above
        self.update(now)

    def update(self, now: float) -> None:
        """Publish if the selection changed input or limit (an input timed out, a lock engaged or
        released), or the heartbeat is due: whatever order this instant's messages came in, the mux
        ends it having sent what they select."""
        selection = self.arbiter.select(now)
        if (self.last_output is None or (selection.source, selection.limited) != (self.last_output[0].source,
                                                                                 self.last_output[0].limited)
                or now - self.last_output[1] >= self.params.heartbeat_period):
            self.publish(selection)

    @property
    def now(self) -> float | None:
        """The latest sim time (None before the first clock tick)."""
        return self.time.now

    def on_heartbeat(self, lock: str, _message: object) -> None:
        """A message on a lock's key: the lock heard now."""
        if self.now is not None:  # the locks count sim time; before the first tick they stay engaged
            self.arbiter.heard(lock, self.now)
            self.update(self.now)  # a lock released: what it masked drives now, not at the next tick

    def on_input(self, mux_input: MuxInput, command: DriveCommand) -> None:
        """A command of `mux_input`: offered to the arbiter from its stamp, and forwarded at once if it wins; a moving
        command older than the input's timeout is ignored and counted."""
        now = self.now if self.now is not None else command.stamp  # before the first clock tick
        if command.speed != 0.0 and now - command.stamp > mux_input.timeout:
            # Held up (across an outage, say): never move the car on it. A late stop is still a stop.
            kind = f"{mux_input.key}.stale"
            self.node.counters.add(kind)
            self.node.warn(kind, f"ignored a command on {mux_input.key} {now - command.stamp:.3f} s old")
            return
        # Valid from when its data was taken (its stamp), not from when it happened to arrive: the same
        # commands expire at the same sim time at any load, or in lockstep in any order of arrival.
        self.arbiter.offer(mux_input.name, command.speed, command.steering_angle, min(command.stamp, now),
                           command.stamp)
        selection = self.arbiter.select(now)
        if selection.source == mux_input.name:  # forward at once: no waiting for the next tick
            self.publish(selection)

    def publish(self, selection: Selection) -> None:
        """Send `selection` on drive/out with the forwarded command's stamp (the stop: now's), then the status; a
        command held to the car's limits is counted and warned of."""
        now = self.now if self.now is not None else 0.0
        if selection.clamped:
            self.clamped += 1
            self.node.counters.add(f"{selection.source}.clamped")
            self.node.warn(f"{selection.source}.clamped", f"held a command of {selection.source} to the car's limits "
                           f"(|speed| <= {self.car.max_speed:g} m/s, |steering| <= "
                           f"{self.car.max_steering_angle:g} rad)")
        # The output keeps the stamp of the command it forwards, so the car can
        # tell how old the decision is (the sim counts late commands with it).
        stamp = selection.stamp if selection.stamp is not None else now
        output = DriveCommand(stamp=stamp, speed=selection.speed, steering_angle=selection.steering_angle,
                              source=selection.source or "mux")
        self.out_pub.put(output)  # the command first: the status is built and sent after it, not on its way
        engaged = self.arbiter.engaged_locks(now)
        self.status_pub.put(MuxStatus(stamp=now, active=selection.source, output=output,
                                      input_age=self.arbiter.ages(now), locked=[lock.name for lock in engaged],
                                      lock_reason=self.arbiter.lock_reason(now) if engaged else None,
                                      limited=selection.limited, clamped=selection.clamped,
                                      clamped_total=self.clamped))
        self.last_output = (selection, now)


def run(node: Node, config: MuxConfig) -> None:
    """Serve as the mux until shutdown."""
    MuxService(node, config)
    node.announce()
    node.spin()
