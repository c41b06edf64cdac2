"""Run one scenario through the whole multi-process stack and measure it:
the engine of `racecar scenario` (and of the experiments built on it)."""
from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import yaml

from racecar.evaluation.metrics import reached, scenario_metrics
from racecar.evaluation.observer import Observer
from racecar.evaluation.scenario import LoadedScenario, ScenarioError
from racecar.stack.launch import ALIVE_TIMEOUT_S, SERVICES, Stack, StackSpec, flags
from racecar.stack.preflight import check_sim
from runtime import keys
from runtime.bus import Shutdown
from runtime.host_tuning import LOCKSTEP_PROFILE
from runtime.params import CarParams, LockstepParams, load
from schemas import FollowerStatus, MuxStatus, SafetyStatus, SimStatus, VehicleState
from services.wall_follower.limits import check_speeds

STATUS_TIMEOUT_S = 5.0  # wall seconds to wait for the sim's closing status
WALL_MARGIN = 3.0  # a run may take this many times its sim time limit (divided by the time scale) in wall time
LOCKSTEP = "lockstep"
REALTIME = "realtime"


@dataclass(frozen=True)
class Clocking:
    """Which clock a run's sim keeps (docs/concepts/clocks.md): lockstep, the default for evaluation
    (each scan waits for the control loop's answer: the same run, the same answer, as fast as the
    CPUs allow), or real time at a time scale (the car's world: what load and latency do to it)."""

    lockstep: bool = True
    time_scale: float | None = None  # real time only; None: sim.yaml's

    @property
    def name(self) -> str:
        return LOCKSTEP if self.lockstep else REALTIME

    def sim_flags(self) -> list[str]:
        return flags(clock=self.name, time_scale=None if self.lockstep else self.time_scale)

    @property
    def stall_s(self) -> float | None:
        """Wall seconds a lockstep run may stand still before it has failed: twice the sim's own wait for
        one answer (lockstep.yaml answer_timeout), after which the sim itself gives up and names who did
        not answer; None in real time, where the wall budget alone bounds a run."""
        return 2.0 * load(LockstepParams).answer_timeout if self.lockstep else None

    def wall_budget(self, sim_s: float) -> float:
        """Wall seconds a run of `sim_s` sim seconds may take; lockstep goes as fast as the loop answers,
        which a loaded machine may slow below real time (its barrier fails fast on a silent service)."""
        return ALIVE_TIMEOUT_S + WALL_MARGIN * sim_s / (1.0 if self.lockstep else (self.time_scale or 1.0))


class RunFailed(RuntimeError):
    pass


# Set by SIGINT/SIGTERM once a command installs it: a run waiting for its end
# gives up at once (and, as always, stops every process it started).
interrupted = Shutdown()


@dataclass
class RunRecord:
    """Everything a run produced: its metrics and the time series behind them."""

    metrics: dict
    states: list[VehicleState] = field(default_factory=list)
    follower: list[FollowerStatus] = field(default_factory=list)
    safety: list[SafetyStatus] = field(default_factory=list)
    mux: list[MuxStatus] = field(default_factory=list)


def chosen_clock(args: argparse.Namespace) -> Clocking:
    """The clock a command's flags ask for (racecar.cli add_clock_arguments): lockstep unless
    --realtime, or a --time-scale, which only the real-time clock has."""
    if args.lockstep and args.time_scale is not None:
        raise ValueError("--time-scale paces the real-time clock; lockstep runs as fast as the loop answers: "
                         "drop one of --lockstep and --time-scale")
    return Clocking(lockstep=not (args.realtime or args.time_scale is not None), time_scale=args.time_scale)


def stack_spec(loaded: LoadedScenario, clocking: Clocking, log_dir: Path,
               car_params: Path | None = None) -> StackSpec:
    s = loaded.scenario
    log_dir.mkdir(parents=True, exist_ok=True)
    follower_file, safety_file = log_dir / "wall_follower.yaml", log_dir / "safety.yaml"
    follower_file.write_text(yaml.safe_dump(loaded.follower.model_dump()))
    safety_file.write_text(yaml.safe_dump(loaded.safety.model_dump()))
    sim = ["--paused", *flags(map=loaded.map_spec, start=f"{s.start.x},{s.start.y},{s.start.yaw}", seed=s.seed)]
    if s.obstacles is not None:
        sim.append("--no-course-obstacles")
        for o in s.obstacles:
            sim += flags(obstacle=f"{o.x},{o.y},{o.radius}")
    sim += clocking.sim_flags()
    # The sim ends the run itself, at the step it happens: the same sim time however late anyone watches.
    sim += flags(lidar_params=loaded.lidar_spec, end_time=s.time_limit,
                 end_zone=f"{s.end.x},{s.end.y},{s.end.radius}" if s.end else None)
    sim.append("--end-on-collision")
    follower = flags(params=follower_file)
    safety = flags(params=safety_file)
    perception: list[str] = []
    mux: list[str] = []
    if car_params is not None:  # one car for every service that models it, the mux's limits too
        for args in (sim, perception, follower, safety, mux):
            args += flags(car_params=car_params)
    return StackSpec(log_dir=log_dir, args={"sim": sim, "perception": perception, "wall_follower": follower,
                                            "safety": safety, "mux": mux},
                     host_params=LOCKSTEP_PROFILE if clocking.lockstep else None)


def run_scenario(loaded: LoadedScenario, clocking: Clocking | None = None, log_dir: Path | None = None,
                 car_params: Path | None = None, extra_args: dict[str, list[str]] | None = None,
                 until: Callable[[Observer], bool] | None = None) -> RunRecord:
    """Start the stack on the scenario, wait for its end (end zone reached,
    collision, time limit, or `until(monitor)`, which may also act on the run,
    e.g. drop an obstacle in), stop everything, return the metrics. The clock is
    `clocking`'s, else the scenario file's, else lockstep."""
    s = loaded.scenario
    clocking = clocking or Clocking(lockstep=s.clock != REALTIME)
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="racecar-scenario-"))
    spec = stack_spec(loaded, clocking, log_dir, car_params)
    for service, args in (extra_args or {}).items():
        spec.args[service] = spec.args.get(service, []) + args
    try:
        check_sim(spec.args["sim"])  # a start in a wall, or outside the map's walls: refused before any process
        check_speeds(loaded.follower, load(CarParams, car_params))
    except ValueError as exc:
        raise ScenarioError(f"{loaded.path.name}: {exc}") from None
    end = (s.end.x, s.end.y, s.end.radius) if s.end else None
    wall_budget = clocking.wall_budget(s.time_limit)
    stack = Stack(spec)
    monitor: Observer | None = None
    try:
        stack.start()
        monitor = Observer(spec.bus(), name="scenario_runner")
        monitor.wait_alive(SERVICES, ALIVE_TIMEOUT_S, check=stack.check_running)
        monitor.sim_control(keys.SIM_RESUME)

        def finished() -> bool:
            if interrupted.requested:
                raise RunFailed(f"interrupted ({interrupted.signal_name}); logs in {log_dir}")
            if stack.dead():
                failure = monitor.sim_status.lockstep_error if monitor.sim_status else None
                raise RunFailed(f"processes exited during the run: {stack.dead()}"
                                + (f": {failure}" if failure else "") + f" (logs in {log_dir})")
            last = monitor.states[-1] if monitor.states else None
            ended = monitor.sim_status is not None and monitor.sim_status.end_reason is not None
            return last is not None and (ended or last.collided or last.stamp >= s.time_limit
                                         or (end is not None and reached(last, end))
                                         or (until is not None and until(monitor)))

        monitor.wait_for(finished, wall_budget, f"the end of {loaded.path.name}",
                         progress=lambda: monitor.states[-1].stamp if monitor.states else None,
                         stall_s=clocking.stall_s)
        ended_at = time.time()
        status = pause_for_closing_status(monitor)
        heard_everything(monitor, status.stamp, ended_at, strict=clocking.lockstep)
        limit = s.time_limit + 1e-9
        states = [st for st in monitor.states if st.stamp <= limit]
        series = ([m for m in monitor.follower if m.stamp <= limit], [m for m in monitor.safety if m.stamp <= limit],
                  [m for m in monitor.mux if m.stamp <= limit])
    except RunFailed:
        raise
    except (TimeoutError, RuntimeError) as exc:
        raise RunFailed(f"{exc} (logs in {log_dir})") from None
    finally:
        if monitor is not None:
            monitor.close()
        codes = stack.stop()
    unclean = {n: c for n, c in codes.items() if c != 0}
    if unclean:
        raise RunFailed(f"processes did not exit cleanly: {unclean} (logs in {log_dir})")
    f = loaded.follower
    metrics = scenario_metrics(states, f.side, f.desired_distance, end, status.realtime_factor, status.late_commands)
    metrics["safety_stops"] = safety_stops(series[1])
    metrics |= {"scans": status.scans, "clock": status.clock, "trajectory_hash": status.trajectory_hash}
    return RunRecord(metrics, states, *series)


SERIES = (("safety", keys.SAFETY_STATUS), ("wall_follower", keys.FOLLOWER_STATUS), ("mux", keys.MUX_STATUS))


def pause_for_closing_status(monitor: Observer) -> SimStatus:
    """Pause the sim at a run's end and wait for its status of that instant (or later)."""
    monitor.sim_control(keys.SIM_PAUSE)
    final = monitor.states[-1].stamp
    return monitor.wait_for(lambda: monitor.sim_status if monitor.sim_status and
                            monitor.sim_status.stamp >= final else None,
                            STATUS_TIMEOUT_S, "the sim's closing status")


def heard_everything(monitor: Observer, end_stamp: float, ended_at: float, strict: bool,
                     series: tuple[tuple[str, str], ...] = SERIES) -> None:
    """Wait until the monitor holds the run's last state and every status the loop's services sent
    (their counts in a health report made after the run's end): the series a run's metrics are
    computed from arrive on keys of their own, in no order with the sim's status. `strict` (lockstep):
    RunFailed if the monitor dropped any, for then the metrics would not be the run's. `series`: the
    (service, key) pairs the metrics read."""
    def complete() -> bool:
        if not monitor.states or monitor.states[-1].stamp < end_stamp - 1e-9:
            return False
        for service, key in series:
            report = monitor.health.get(service)
            if report is None or report.wall_time < ended_at:
                return False
            if monitor.heard(key) < report.counters.get(f"{key}.sent", 0):
                return False
        return True

    monitor.wait_for(complete, STATUS_TIMEOUT_S, "every state and status of the run")
    dropped = {key: monitor.node.counters[f"{key}.dropped"] for key in (keys.SIM_STATE, *(k for _, k in series))}
    if strict and any(dropped.values()):
        raise RunFailed(f"the runner's monitor could not keep up and dropped {dropped}: its metrics would not "
                        "be the run's")


def safety_stops(statuses: list[SafetyStatus]) -> int:
    """How many times the safety controller engaged (rising edges)."""
    engaged = [s.engaged for s in statuses]
    return sum(1 for before, now in zip([False] + engaged, engaged) if now and not before)
