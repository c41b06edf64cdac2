"""Run a fleet scenario (racecar/fleet/scenario.py) through the whole multi-process stack: one router,
one sim holding every car in its world, and for each car its own perception, wall follower, safety
and mux under its namespace, so one car's mux never hears another's commands. Each car is measured
on its own ground truth as `racecar scenario` measures one car; the inter-car events (each pair's
closest approach, contacts) come from the sim."""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from racecar.evaluation.metrics import corridor_errors, scenario_metrics
from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import (
    REALTIME,
    STATUS_TIMEOUT_S,
    Clocking,
    RunFailed,
    heard_everything,
    interrupted,
    safety_stops,
)
from racecar.evaluation.scenario import _beside
from racecar.fleet.scenario import LoadedCar, LoadedFleet, fleet_world
from racecar.stack.launch import ALIVE_TIMEOUT_S, Stack, StackSpec, flags
from runtime import keys
from runtime.access import CredentialsError, fleet_cars
from runtime.host_tuning import LOCKSTEP_PROFILE
from schemas import FleetStatus, NodeHealth, VehicleState

CAR_SERVICES = ("perception", "wall_follower", "safety", "mux")  # each car's own; the sim is the fleet's


@dataclass
class FleetRecord:
    metrics: dict  # {"cars": {name: metrics}, "closest_approach_m": {...}, "contacts": [...], ...}
    health: dict[str, dict[str, NodeHealth]] = field(default_factory=dict)  # per car, its services' last reports
    states: dict[str, list[VehicleState]] = field(default_factory=dict)  # per car, its ground truth of the run


def sim_args(loaded: LoadedFleet, clocking: Clocking, car_files: dict[str, Path], end: bool = True) -> list[str]:
    s = loaded.scenario
    args = ["--paused", *flags(map=_beside(loaded.path, s.map), seed=s.seed,
                               lidar_params=_beside(loaded.path, s.lidar), end_time=s.time_limit if end else None)]
    for c in loaded.cars:
        args += flags(fleet_car=f"{c.name}:{c.start.x},{c.start.y},{c.start.yaw}:{car_files[c.name]}")
    if s.obstacles is not None:
        args.append("--no-course-obstacles")
        for o in s.obstacles:
            args += flags(obstacle=f"{o.x},{o.y},{o.radius}")
    # Two cars that touch stop there, as a car on a wall: the run is over for the race.
    return args + ["--end-on-collision", *clocking.sim_flags()]


def car_stack(car: LoadedCar, port: int, log_dir: Path, car_file: Path, lockstep: bool,
              credentials: str | None = None) -> StackSpec:
    follower_file = log_dir / "wall_follower.yaml"
    follower_file.write_text(yaml.safe_dump(car.follower.model_dump()))
    common = flags(car_params=car_file)
    return StackSpec(port=port, namespace=car.name, start_router=False, services=CAR_SERVICES, log_dir=log_dir,
                     credentials=credentials,
                     args={"perception": common, "wall_follower": common + flags(params=follower_file),
                           "safety": common, "mux": common},
                     host_params=LOCKSTEP_PROFILE if lockstep else None)


def fleet_stacks(loaded: LoadedFleet, clocking: Clocking, log_dir: Path, port: int | None = None,
                 end: bool = True, credentials: str | None = None, listen: str | None = None) -> list[Stack]:
    """The fleet's stacks, not started: the router and the sim first, then each car's four services under
    its name. `end`: the sim ends the run at the file's time limit (a scenario), or drives on (racecar up).
    `credentials`: a fleet's (`racecar credentials init DIR --fleet CARS`): the sim signs in from DIR, each
    car's services from DIR/CAR, so each may act under its own name only."""
    log_dir.mkdir(parents=True, exist_ok=True)
    fleet_world(loaded)  # a start on a wall or on another car: refused before any process
    names = [c.name for c in loaded.cars]
    if credentials is not None:
        cars = fleet_cars(credentials)
        missing = [n for n in names if cars is None or n not in cars]
        if missing:
            raise CredentialsError(f"{credentials} has no credentials for {', '.join(missing)}: make a fleet's with "
                                   f"`racecar credentials init DIR --fleet {','.join(names)}`")
    car_files = {}
    for c in loaded.cars:
        (log_dir / c.name).mkdir(exist_ok=True)
        car_files[c.name] = log_dir / c.name / "car.yaml"
        car_files[c.name].write_text(yaml.safe_dump(c.car.model_dump()))
    shared = StackSpec(log_dir=log_dir, services=("sim",), args={"sim": sim_args(loaded, clocking, car_files, end)},
                       host_params=LOCKSTEP_PROFILE if clocking.lockstep else None, credentials=credentials,
                       listen=listen, **({"port": port} if port else {}))
    return [Stack(shared)] + [Stack(car_stack(c, shared.port, log_dir / c.name, car_files[c.name], clocking.lockstep,
                                              credentials and str(Path(credentials) / c.name)))
                              for c in loaded.cars]


def closest_approaches(status: FleetStatus | None) -> dict[str, float]:
    """Each pair's closest approach so far, by `car1/car2`, as the fleet's metrics report it."""
    return {"/".join(p.cars): round(p.gap, 4) for p in status.closest} if status is not None else {}


class RunningFleet:
    """A fleet's stacks (fleet_stacks) once started: the world's monitor and each car's, until stop()."""

    def __init__(self, loaded: LoadedFleet, stacks: list[Stack], name: str) -> None:
        self.loaded, self.stacks, self.name = loaded, stacks, name
        self.started: list[Stack] = []
        self.monitors: dict[str, Observer] = {}  # "" the world's (sim/fleet), else each car's under its name

    def start(self) -> "RunningFleet":
        """Start every process, wait for them all, and set the sim running."""
        for stack in self.stacks:
            self.started.append(stack.start())
        world = self.monitors[""] = Observer(self.stacks[0].spec.bus(), name=self.name)
        world.wait_alive(("sim",), ALIVE_TIMEOUT_S, check=lambda: [st.check_running() for st in self.started])
        for c, stack in zip(self.loaded.cars, self.stacks[1:]):
            self.monitors[c.name] = Observer(stack.spec.bus(), name=self.name)
            self.monitors[c.name].wait_alive(CAR_SERVICES, ALIVE_TIMEOUT_S, check=stack.check_running)
        world.sim_control(keys.SIM_RESUME)
        return self

    @property
    def world(self) -> Observer:
        return self.monitors[""]

    @property
    def cars(self) -> dict[str, Observer]:
        return {c.name: self.monitors[c.name] for c in self.loaded.cars}

    @staticmethod
    def _named(stack: Stack, codes: dict) -> dict:
        """Exit codes by `car1/mux` or, for the router and the sim, `fleet/sim`."""
        return {f"{stack.spec.namespace or 'fleet'}/{n}": c for n, c in codes.items()}

    def dead(self) -> dict[str, int]:
        """Processes that exited on their own."""
        return {k: c for st in self.started for k, c in self._named(st, st.dead()).items()}

    def stop(self) -> dict[str, int | None]:
        """Close the monitors, stop each car's services, then the sim and the router; the unclean exits."""
        for m in self.monitors.values():
            m.close()
        codes: dict[str, int | None] = {}
        for stack in reversed(self.started):
            codes |= self._named(stack, stack.stop())
        return {n: c for n, c in codes.items() if c != 0}


def run_fleet(loaded: LoadedFleet, clocking: Clocking | None = None, log_dir: Path | None = None,
              credentials: str | None = None) -> FleetRecord:
    """Start the fleet's stacks, wait for its end (time limit or a collision), stop everything, return
    each car's metrics and the inter-car events."""
    s = loaded.scenario
    clocking = clocking or Clocking(lockstep=True)
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="racecar-fleet-"))
    fleet = RunningFleet(loaded, fleet_stacks(loaded, clocking, log_dir, credentials=credentials), "fleet_runner")
    try:
        fleet.start()
        world, dead = fleet.world, fleet.dead

        def finished() -> bool:
            if interrupted.requested:
                raise RunFailed(f"interrupted ({interrupted.signal_name}); logs in {log_dir}")
            if dead():
                failure = world.sim_status.lockstep_error if world.sim_status else None
                raise RunFailed(f"processes exited during the run: {dead()}"
                                + (f": {failure}" if failure else "") + f" (logs in {log_dir})")
            return all(m.sim_status is not None and m.sim_status.end_reason is not None
                       for m in fleet.cars.values())

        world.wait_for(finished, clocking.wall_budget(s.time_limit), f"the end of {loaded.path.name}",
                       progress=lambda: tuple(m.states[-1].stamp if m.states else None for m in fleet.cars.values()),
                       stall_s=clocking.stall_s)
        ended_at = time.time()
        end_stamp = max(m.sim_status.stamp for m in fleet.cars.values())
        for m in fleet.cars.values():
            heard_everything(m, end_stamp, ended_at, strict=clocking.lockstep)
        status = {name: m.sim_status for name, m in fleet.cars.items()}
        closing = world.wait_for(lambda: next((f for f in reversed(world.fleet) if f.stamp >= end_stamp), None),
                                 STATUS_TIMEOUT_S, "the fleet's closing status")
        truth = {name: [x for x in m.states if x.stamp <= s.time_limit + 1e-9] for name, m in fleet.cars.items()}
        cars = {}
        for c in loaded.cars:
            m, st = fleet.cars[c.name], status[c.name]
            f = c.follower
            metrics = scenario_metrics(truth[c.name], f.side, f.desired_distance, None, st.realtime_factor,
                                       st.late_commands)
            corridor = corridor_errors(truth[c.name], f.side, f.desired_distance)  # as the buildings suite's
            metrics["corridor_mean_abs_error_m"] = round(float(corridor.mean()), 4) if corridor.size else None
            metrics["safety_stops"] = safety_stops(m.safety)
            metrics |= {"scans": st.scans, "trajectory_hash": st.trajectory_hash}
            cars[c.name] = metrics
        health = {name: dict(m.health) for name, m in fleet.cars.items()}
    except RunFailed:
        raise
    except (TimeoutError, RuntimeError) as exc:
        raise RunFailed(f"{exc} (logs in {log_dir})") from None
    finally:
        unclean = fleet.stop()
    if unclean:
        raise RunFailed(f"processes did not exit cleanly: {unclean} (logs in {log_dir})")
    return FleetRecord({
        "cars": cars,
        "closest_approach_m": closest_approaches(closing),
        "contacts": [{"time_s": c.stamp, "cars": list(c.cars), "x": round(c.x, 3), "y": round(c.y, 3)}
                     for c in closing.contacts],
        "end_reason": status[loaded.cars[0].name].end_reason,
        "clock": REALTIME if not clocking.lockstep else "lockstep",
    }, health, truth)
