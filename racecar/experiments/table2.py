"""The seed report's Table 2 experiment, reproduced in the sim and extended:
the car drives at a cone under the wall follower; does the safety controller
stop it, and how far from the cone? The seed's fixed-threshold controller over
thresholds 0.4..1.2 m, then ours (no threshold to tune) on harder cases.

    racecar experiment table2 [--json] [--out DIR] [--time-scale K]

Every run goes through the full multi-process stack on the built-in
`straight_wall` course. The navigation is the pursuit wall follower with its
own obstacle braking off, so it holds its line and speed and only the safety
controller can stop the car. "Stopped distance" is from the front bumper to
the cone's surface, from the sim's ground truth.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import Clocking, RunRecord, chosen_clock, run_scenario
from racecar.evaluation.scenario import DEFAULT_LIDAR, LoadedScenario, Scenario
from racecar.screen import RunProgress
from racecar.stack.launch import flags
from racecar.tables import cell, clock_note, markdown_table, write_csv
from runtime.params import CarParams, SafetyParams, WallFollowerParams, load
from services.sim.maps import builtin

# The seed's Table 2: (velocity, threshold) -> stopped distance (None: crashed). Real car, a cone.
SEED_TABLE2 = {(1.0, 0.4): None, (1.0, 0.5): 0.26, (1.0, 0.6): 0.35, (1.25, 0.4): None, (1.25, 0.5): None,
               (1.25, 0.6): 0.25, (1.25, 0.7): 0.45, (1.5, 0.6): None, (1.5, 0.7): None, (1.5, 0.8): None,
               (1.5, 0.9): None, (1.5, 1.0): 0.64, (1.5, 1.1): 0.44, (1.5, 1.2): 0.65}
SEED_VELOCITIES = (1.0, 1.25, 1.5, 2.0, 3.0, 4.0)
THRESHOLDS = tuple(round(0.4 + 0.1 * i, 1) for i in range(9))
NEW_VELOCITIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
ENTERING = ((2.0, 1.0), (2.0, 2.0))  # (speed, bumper distance when the cone steps in)
CONE_RADIUS = 0.15
LANE_Y = 1.0  # the follower keeps 1 m from the wall at y = 0
OFFSET_Y = 0.25  # "just inside the path": 0.05 m overlap with the 0.30 m-wide footprint; 20 deg off axis from 0.69 m
CRUISE_M = 3.0  # straight driving at speed before the cone can matter
HOLD_S = 1.0  # a stop must hold this long to count


@dataclass(frozen=True)
class Row:
    controller: str
    velocity: float
    threshold: float | None
    obstacle: str  # "ahead", "offset", "enters at 1 m", ...
    crashed: bool
    stopped_distance_m: float | None
    seed_report_m: str  # the seed's own result for this velocity and threshold ("crashed", a distance, or "")
    late_commands: int | None = None  # scans whose command came late: a slow machine, not a bad controller
    clock: str = ""  # which clock made the run (lockstep, realtime)


def cone_x(velocity: float) -> float:
    car = load(CarParams)
    return velocity * velocity / (2 * car.max_acceleration) + CRUISE_M + 2.5  # speed reached, then cruising


def scenario(velocity: float, cone: tuple[float, float] | None, time_limit: float,
             lidar: str = DEFAULT_LIDAR) -> LoadedScenario:
    follower = load(WallFollowerParams, overrides={"controller": "pursuit", "side": -1, "velocity": velocity,
                                                   "desired_distance": 1.0, "pursuit": {"obstacle_braking": False}})
    s = Scenario(map=builtin("straight_wall"), start={"x": 0.0, "y": LANE_Y, "yaw": 0.0},
                 follower={"side": -1, "velocity": velocity, "desired_distance": 1.0},
                 obstacles=[{"x": cone[0], "y": cone[1], "radius": CONE_RADIUS}] if cone else [],
                 time_limit=time_limit, seed=0, lidar=lidar)
    return LoadedScenario(Path("table2.yaml"), s, follower, load(SafetyParams))


def stopped_for(monitor: Observer, hold: float) -> bool:
    states = monitor.states
    if not states or states[-1].speed != 0.0 or max(s.speed for s in states) <= 0.0:
        return False
    moving = [s.stamp for s in states if s.speed != 0.0]
    return states[-1].stamp - moving[-1] >= hold


def run_case(controller: str, velocity: float, threshold: float | None, obstacle: str, clocking: Clocking,
             log_dir: Path | None, lidar: str = DEFAULT_LIDAR,
             car_params: Path | None = None) -> tuple[Row, RunRecord]:
    x = cone_x(velocity)
    car = load(CarParams, car_params)
    safety_args = flags(controller=controller, threshold=threshold)
    time_limit = x / velocity + velocity / car.max_acceleration + HOLD_S + 4.0
    until = lambda m: stopped_for(m, HOLD_S)  # noqa: E731
    sim_args = flags(end_at_rest=HOLD_S)  # the sim ends the run once the car has rested HOLD_S
    if obstacle.startswith("enters"):
        gap = float(obstacle.split()[2])
        loaded = scenario(velocity, None, time_limit, lidar)
        # The sim drops the cone in at the step the bumper is `gap` from it, whoever watches, however late.
        sim_args += flags(appearing_obstacle=f"{x},{LANE_Y},{CONE_RADIUS},{gap}")
    else:
        y = LANE_Y + (OFFSET_Y if obstacle == "offset" else 0.0)
        loaded = scenario(velocity, (x, y), time_limit, lidar)
    record = run_scenario(loaded, clocking, log_dir, car_params, until=until,
                          extra_args={"safety": safety_args, "sim": sim_args})
    running = [st for st in record.states if not st.paused]
    last = running[-1]
    clearance = next((st.obstacle_clearance for st in reversed(running) if st.obstacle_clearance is not None), None)
    crashed = record.metrics["collided"]
    stopped = not crashed and last.speed == 0.0 and clearance is not None
    distance = round(clearance, 3) if stopped else None
    seed = ""
    if controller == "seed" and (velocity, threshold) in SEED_TABLE2:
        value = SEED_TABLE2[(velocity, threshold)]
        seed = "crashed" if value is None else f"{value:.2f}"
    return Row(controller, velocity, threshold, obstacle, crashed, distance, seed,
               record.metrics["late_commands"], record.metrics["clock"]), record


def cases(seed_velocities=SEED_VELOCITIES, new_velocities=NEW_VELOCITIES, thresholds=THRESHOLDS):
    for v in seed_velocities:
        for t in thresholds:
            yield "seed", v, t, "ahead"
    for v in new_velocities:
        yield "predictive", v, None, "ahead"
    for v in new_velocities:
        yield "predictive", v, None, "offset"
    for v, gap in ENTERING:
        yield "predictive", v, None, f"enters at {gap:g} m"


def run(out: Path | None, clocking: Clocking, seed_velocities, new_velocities, thresholds=THRESHOLDS,
        progress: bool = True, lidar: str = DEFAULT_LIDAR, car_params: Path | None = None):
    rows = []
    jobs = list(cases(seed_velocities, new_velocities, thresholds))
    bar = RunProgress(jobs, "table2", enabled=progress)
    for controller, v, t, obstacle in bar:
        bar.set_postfix_str(f"{controller} {v:g} m/s {obstacle} T={t}")
        name = f"{controller}_{v:g}_{t}_{obstacle.replace(' ', '_')}"
        row, _ = run_case(controller, v, t, obstacle, clocking, (out / "logs" / name) if out else None, lidar,
                          car_params)
        rows.append(row)
    return rows


def impossible(velocity: float, gap: float) -> str | None:
    """The arithmetic of a case no controller can stop in time, or None."""
    car, p = load(CarParams), load(SafetyParams).predictive
    needed = car.braking_distance(velocity, car.command_delay + p.latency)
    if needed < gap:
        return None
    braking = car.braking_distance(velocity, 0.0)
    return (f"{velocity:g} m/s needs {velocity:g} x ({car.command_delay:g} + {p.latency:g}) s + "
            f"{braking:.2f} m of braking = {needed:.2f} m > {gap:g} m")


def markdown(rows: list[Row]) -> str:
    head = ("controller", "velocity (m/s)", "threshold (m)", "obstacle", "crashed?", "stopped distance (m)",
            "seed report", "late commands")
    table = markdown_table(head, ([r.controller, f"{r.velocity:g}", cell(r.threshold, 1), r.obstacle, cell(r.crashed),
                                   cell(r.stopped_distance_m), str(r.seed_report_m), str(r.late_commands)]
                                  for r in rows))
    return table + ("\n\nStopped distance: front bumper to the cone's surface, sim ground truth, with the "
                               "car at rest. The seed's figures are from the real car.\n") + clock_note(rows)


def plot(rows: list[Row], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for t in THRESHOLDS:
        pts = [(r.velocity, r.stopped_distance_m) for r in rows if r.controller == "seed" and r.threshold == t
               and r.stopped_distance_m is not None]
        if pts:
            ax.plot(*zip(*pts), marker=".", linewidth=0.8, alpha=0.6, label=f"seed, T = {t:.1f} m")
    for obstacle, marker in (("ahead", "o"), ("offset", "s")):
        pts = [(r.velocity, r.stopped_distance_m) for r in rows if r.controller == "predictive"
               and r.obstacle == obstacle and r.stopped_distance_m is not None]
        if pts:
            ax.plot(*zip(*pts), marker=marker, color="k", linewidth=2, label=f"predictive, cone {obstacle}")
    seed_real = [(v, d) for (v, _), d in SEED_TABLE2.items() if d is not None]
    ax.scatter(*zip(*seed_real), marker="x", color="r", zorder=5, label="seed report (real car)")
    ax.axhspan(0.2, 0.4, color="g", alpha=0.1, label="target 0.3 +- 0.1 m")
    ax.set_xlabel("velocity (m/s)")
    ax.set_ylabel("stopped distance, bumper to cone (m)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "stopped_distance.png", dpi=100)
    plt.close(fig)


def write_outputs(rows: list[Row], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "table2.csv")
    (out / "table2.md").write_text(markdown(rows))
    plot(rows, out)


def main(args) -> int:
    seed_v = tuple(args.seed_velocities) if args.seed_velocities is not None else SEED_VELOCITIES
    new_v = tuple(args.velocities) if args.velocities is not None else NEW_VELOCITIES
    thresholds = tuple(args.thresholds) if args.thresholds is not None else THRESHOLDS
    rows = run(args.out, chosen_clock(args), seed_v, new_v, thresholds, progress=not args.json, lidar=args.lidar_params,
               car_params=args.car_params)
    if args.out:
        write_outputs(rows, args.out)
    if args.json:
        print(json.dumps([{k: v for k, v in asdict(r).items() if k not in ("seed_report_m", "late_commands")}
                          for r in rows]))
    else:
        print(markdown(rows))
        for v in (1.0, 2.0, 3.0, 4.0):
            for gap in (1.0, 2.0):
                why = impossible(v, gap)
                if why:
                    print(f"physically impossible: a cone stepping in {gap:g} m ahead at {why}")
    return 0
