"""The sim's real-time factor at a time scale, on the levine map, in process.

    python -m benchmarks.sim_rate [--time-scale 5] [--sim-seconds 12] [--runs 3] [--map MAP]

Runs the sim service's own loop (services/sim/node.py SimService.run: physics
at sim.yaml's 200 Hz, scans at the LiDAR's 40 Hz, clock, state and odometry,
each step paced to the wall clock at the time scale) on a stand-in for its
bus node (benchmarks/inprocess_node.py: messages encoded as the bus encodes
them, then dropped), with a driver that answers every scan at once with a
command stamped with the scan's stamp (straight ahead at the wall follower's
1 m/s), queued for the sim's drive/out handler as a subscription's inbox
queues it. So the figures are the sim's own, without Zenoh's sends or the
controllers' latency.

Prints, per run, what sim/status reports and one count it does not:
  - real-time factor: sim seconds per wall second while running, against the
    time scale asked for;
  - late steps: steps whose work (physics, and on LiDAR steps the scan,
    state and odometry) ended after the step's wall deadline (step n is due
    n * physics_dt / time_scale wall seconds after the loop starts), and
    each step's work time against its share of wall time, dt / time_scale;
  - overruns: times the sim fell more than sim.yaml's max_lag behind its
    schedule and gave up catching up;
  - late commands: scans whose command had not been handled by the time the
    next scan went out; with this driver a command is late only when the sim
    was too busy (behind schedule, it handles no input) to read it; and stale
    ones, ignored as older than the watchdog's timeout;
  - busy: the share of the loop's wall time spent working (the steps' work
    summed) rather than waiting, and the time scale that share would sustain.
The best run is the one with the fewest late steps: the machine is shared.
"""
from __future__ import annotations

import argparse
import statistics
from dataclasses import dataclass
from pathlib import Path

from benchmarks import cli
from benchmarks.inprocess_node import InProcessNode
from runtime import keys
from schemas import DriveCommand, LaserScan
from services.sim.node import SimService, add_arguments, configure

LEVINE = Path(__file__).resolve().parents[1] / "maps" / "levine.yaml"
LEVINE_START = "-1.875,-0.175,0"  # docs/services/sim.md: the corridor south of the inner block, heading +x
DRIVE_SPEED_M_S = 1.0  # wall_follower.yaml's velocity (MIT's default)
SIM_SECONDS = 12.0  # driving straight from LEVINE_START at 1 m/s, the car meets a wall after 14 m
DEFAULT_TIME_SCALE = 5.0  # issue 14's question
RUNS = 3


@dataclass(frozen=True)
class RunFigures:
    time_scale: float
    step_budget_us: float  # a step's share of wall time: physics_dt / time_scale
    factor: float  # sim s per wall s while running, as sim/status reports it
    steps: int
    late_steps: int
    overruns: int
    scans: int
    late_commands: int
    stale_commands: int
    dropped_commands: int
    busy: float  # share of the loop's wall time spent on the steps' work
    physics_p50_us: float  # work of a step without a scan
    scan_p50_us: float  # work of a step with one
    scan_p99_us: float
    max_us: float
    driven_m: float
    collided: bool

    def lines(self) -> list[str]:
        return [f"real-time factor {self.factor:.3f} (asked {self.time_scale:g}); late steps {self.late_steps} of "
                f"{self.steps}, overruns {self.overruns}; late commands {self.late_commands} of {self.scans} scans, "
                f"stale {self.stale_commands}, dropped {self.dropped_commands}",
                f"work per step against its {self.step_budget_us:.0f} us of wall time: physics p50 "
                f"{self.physics_p50_us:.0f} us; with a scan p50 {self.scan_p50_us:.0f} us, p99 "
                f"{self.scan_p99_us:.0f} us; max {self.max_us:.0f} us; busy {self.busy:.0%} of the time (would "
                f"sustain about {self.time_scale / self.busy:.0f}x); drove {self.driven_m:.1f} m"
                f"{', collided' if self.collided else ''}"]


def run_once(map_spec: str, start: str, time_scale: float, sim_seconds: float) -> RunFigures:
    sim_args = argparse.ArgumentParser()
    add_arguments(sim_args)
    config = configure(sim_args.parse_args([f"--map={map_spec}", f"--start={start}", f"--time-scale={time_scale}"]))
    node: InProcessNode  # made below; the driver delivers to it and stops it

    def answer(scan: LaserScan) -> None:
        if scan.stamp >= sim_seconds:
            node.stopped = True
        node.deliver(DriveCommand(stamp=scan.stamp, speed=DRIVE_SPEED_M_S, steering_angle=0.0, source="mux"))

    node = InProcessNode(answer)
    service = SimService(node, config)
    node.steps_done = lambda: service.step_count
    service.run()
    with_scan = [w * 1e6 for step, w in node.work_s.items() if step % service.steps_per_scan == 0]
    physics = [w * 1e6 for step, w in node.work_s.items() if step % service.steps_per_scan != 0]
    truth = service.sim.truth
    return RunFigures(
        time_scale=time_scale, step_budget_us=config.sim.physics_dt / time_scale * 1e6,
        factor=service.run_sim_s / service.run_wall_s, steps=service.step_count, late_steps=node.late_steps,
        overruns=node.counters["overruns"], scans=service.scans, late_commands=service.late_commands,
        stale_commands=node.counters[f"{keys.DRIVE_OUT}.stale"],
        dropped_commands=node.counters[f"{keys.DRIVE_OUT}.dropped"],
        busy=sum(node.work_s.values()) / service.run_wall_s, physics_p50_us=statistics.median(physics),
        scan_p50_us=statistics.median(with_scan), scan_p99_us=statistics.quantiles(with_scan, n=100)[-1],
        max_us=max(with_scan + physics), driven_m=truth.distance, collided=truth.collided)


def main(argv: list[str] | None = None) -> int:
    parser = cli.base_parser("sim_rate", __doc__)
    parser.add_argument("--time-scale", type=float, default=DEFAULT_TIME_SCALE,
                        help="sim seconds per wall second asked for (default %(default)s)")
    parser.add_argument("--sim-seconds", type=float, default=SIM_SECONDS, help="sim time a run (default %(default)s)")
    parser.add_argument("--runs", type=int, default=RUNS, help="runs (default %(default)s)")
    parser.add_argument("--map", default=str(LEVINE), help="map YAML or builtin:NAME (default %(default)s)")
    parser.add_argument("--start", default=LEVINE_START, help="X,Y,YAW or a course's start (default %(default)s)")
    args = parser.parse_args(argv)
    print(f"sim loop in process on {args.map}, start {args.start}, time scale {args.time_scale:g}, "
          f"{args.sim_seconds:g} sim s a run, each scan answered at once ({DRIVE_SPEED_M_S:g} m/s, straight)")
    runs = []
    for run in range(1, args.runs + 1):
        runs.append(run_once(args.map, args.start, args.time_scale, args.sim_seconds))
        first, second = runs[-1].lines()
        print(f"  run {run}: {first}\n         {second}")
    best = min(runs, key=lambda r: (r.late_steps, -r.factor))  # the run least disturbed by other work
    print(f"best run: real-time factor {best.factor:.3f} of {args.time_scale:g} asked "
          f"({best.factor / args.time_scale:.1%}); late steps {best.late_steps} of {best.steps}, "
          f"overruns {best.overruns}, late commands {best.late_commands} of {best.scans} scans")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
