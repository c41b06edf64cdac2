"""`racecar up --fleet FILE` and `racecar up --cars N`: several cars driving in one world until Ctrl-C
(or --sim-duration), each with its own stack under its name, one line of status for them all.
`--cars N` is the quick form: N cars one behind the other on the demo course's wall."""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import yaml

from racecar.evaluation.metrics import summarize
from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import Clocking
from racecar.fleet.runner import RunningFleet, closest_approaches, fleet_stacks
from racecar.fleet.scenario import MAX_CARS, LoadedFleet, load_fleet
from racecar.screen import LiveLine
from runtime.bus import Shutdown
from runtime.params import SimParams, WallFollowerParams, load
from services.sim.maps import load_map

# Between rear axles of `--cars` neighbours: the car's length and its braking distance from 4 m/s
# (2.31 m, docs/services/sim.md) with room to spare, so none starts inside another's stop.
CARS_SPACING_M = 4.0
STATUS_PERIOD_S = 0.5  # refresh of the status line


def cars_fleet(n: int, follower: WallFollowerParams, where: Path) -> Path:
    """A fleet file of `n` cars on the demo course, one behind the other from its start on the followed wall."""
    if not 1 <= n <= MAX_CARS:
        raise ValueError(f"--cars {n}: between 1 and {MAX_CARS}")
    course = load(SimParams).demo_map
    start = load_map(course).starts["right" if follower.side < 0 else "left"]
    cars = [{"name": f"car{i + 1}",
             "start": {"x": start.x + (n - 1 - i) * CARS_SPACING_M * math.cos(start.yaw),
                       "y": start.y + (n - 1 - i) * CARS_SPACING_M * math.sin(start.yaw), "yaw": start.yaw},
             "follower": {"side": follower.side, "velocity": follower.velocity,
                          "desired_distance": follower.desired_distance}} for i in range(n)]
    path = where / "fleet.yaml"
    # The time limit of a fleet file is a scenario's: `racecar up` drives on past it.
    path.write_text(yaml.safe_dump({"map": course, "time_limit": 3600.0, "cars": cars}, sort_keys=False))
    return path


def car_line(name: str, monitor: Observer) -> str:
    state = monitor.latest_state()
    if state is None:
        return f"{name} --"
    safety = monitor.safety[-1] if monitor.safety else None
    return (f"{name} v {state.speed:4.2f} {'STOP' if safety and safety.engaged else 'ok'}"
            f"{' COLLIDED' if state.collided else ''}")


def up_fleet(args: argparse.Namespace, follower: WallFollowerParams) -> int:
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="racecar-fleet-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    try:
        loaded: LoadedFleet = load_fleet(args.fleet if args.fleet else cars_fleet(args.cars, follower, log_dir))
        stacks = fleet_stacks(loaded, Clocking(lockstep=args.lockstep, time_scale=args.time_scale), log_dir,
                              port=args.port, end=False, credentials=args.credentials, listen=args.listen)
    except ValueError as exc:  # ScenarioError too
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    shutdown = Shutdown().install()
    print(f"racecar: fleet of {', '.join(c.name for c in loaded.cars)}; router listening on "
          f"{stacks[0].spec.router_listen}, logs in {log_dir}", file=sys.stderr)
    fleet = RunningFleet(loaded, stacks, "racecar_up")
    try:
        fleet.start()
        world, cars = fleet.world, fleet.cars
        live = LiveLine(sys.stdout)
        while not shutdown.requested:
            dead = fleet.dead()
            if dead:
                print(f"\nracecar: exited unexpectedly: {dead}", file=sys.stderr)
                return 1
            stamps = [m.latest_state().stamp for m in cars.values() if m.latest_state() is not None]
            if args.sim_duration is not None and len(stamps) == len(cars) and min(stamps) >= args.sim_duration:
                break
            if args.sim_duration is None:
                t = f"t {min(stamps):5.1f} s" if stamps else "t --"
                contacts = world.fleet[-1].contacts if world.fleet else []
                live.show("  ".join([t, *(car_line(n, m) for n, m in cars.items())])
                          + (f"  CONTACTS {len(contacts)}" if contacts else ""))
            time.sleep(STATUS_PERIOD_S)  # refresh period of the display, not synchronisation
        if args.sim_duration is not None:
            summary = {c.name: summarize(list(cars[c.name].states), c.follower.side,
                                         c.follower.desired_distance).as_dict() for c in loaded.cars}
            last = world.fleet[-1] if world.fleet else None
            print(json.dumps({"cars": summary, "closest_approach_m": closest_approaches(last),
                              "contacts": len(last.contacts) if last else 0}))
        else:
            live.done()
        return 0
    except (TimeoutError, RuntimeError) as exc:
        print(f"racecar: {exc} (see logs in {log_dir})", file=sys.stderr)
        return 1
    finally:
        unclean = fleet.stop()
        if unclean:
            print(f"racecar: processes that did not exit cleanly: {unclean}", file=sys.stderr)
