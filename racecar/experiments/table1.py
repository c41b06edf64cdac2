"""The seed report's Table 1 experiment, reproduced in the sim and extended:
wall following on the U-course at 1.0..2.0 m/s (and 2.5..4.0), the seed's PD
controller and ours, every run through the full multi-process stack, errors
from the sim's ground truth.

    racecar experiment table1 [--json] [--out DIR] [--time-scale K]
"""
from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from racecar.evaluation.metrics import mean_speed, settle_time, time_to_end, wall_error_series
from racecar.evaluation.runner import Clocking, RunRecord, chosen_clock, run_scenario
from racecar.evaluation.scenario import DEFAULT_LIDAR, LoadedScenario, Scenario
from racecar.screen import RunProgress
from racecar.tables import cell, clock_note, markdown_table
from runtime.params import CarParams, SafetyParams, WallFollowerParams, load
from services.sim.courses import u_course
from services.sim.maps import builtin
from services.wall_follower.followers import FOLLOWERS

# The seed's Table 1 (velocity: maximum, minimum, average error, m), real car, Stata basement.
SEED_TABLE1 = {1.0: (0.54, 0.0, -0.1348875), 1.25: (0.52, 0.0, -0.0384424), 1.5: (0.52, 0.0, -0.0319718),
               1.75: (0.76, 0.0, -0.1408474), 2.0: (0.91, 0.0, -0.0723125)}
VELOCITIES = (1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0)
CONTROLLERS = FOLLOWERS.names()  # every registered wall follower: the seed's PD and pursuit
SKIP_S = 3.0  # errors are counted after the first 3 s of a run (the targets' convention)
SETTLE_BAND_M = 0.1
COURSE_LENGTH_M = 26.0  # one pass of the U-course, for the time limit


@dataclass(frozen=True)
class Row:
    controller: str
    velocity: float
    max_error_m: float | None
    min_error_m: float | None
    avg_error_m: float | None
    mean_abs_error_m: float | None
    rms_error_m: float | None
    settle_time_s: float | None
    collided: bool
    reached_end: bool
    safety_stops: int  # the safety controller should never need to act here: any stop is a false stop
    late_commands: int | None  # scans whose command came late: a slow machine, not a bad controller
    clock: str = ""  # which clock made the run (lockstep, realtime)
    # As the seed measured (Table 1, section 3.2: "desired and estimated distances"): the desired distance
    # minus the follower's own estimate of it, after the same first seconds; not the ground truth above.
    estimated_max_error_m: float | None = None
    estimated_min_error_m: float | None = None
    estimated_avg_error_m: float | None = None
    car_model: str = ""  # the car's model (car.yaml `model`): kinematic, single_track
    time_to_end_s: float | None = None  # sim seconds from the start to the end zone
    mean_speed_mps: float | None = None  # distance over the run's sim time, the stops included


def scenario(controller: str, velocity: float, lidar: str = DEFAULT_LIDAR) -> LoadedScenario:
    """One run of the protocol: a pass of the U-course on the right (outer) wall at `velocity`."""
    course, start, (end_x, end_y, end_radius) = course_ends()
    s = Scenario(map=builtin(course.name), start={"x": start.x, "y": start.y, "yaw": start.yaw},
                 follower={"side": -1, "velocity": velocity, "desired_distance": 1.0},
                 end={"x": end_x, "y": end_y, "radius": end_radius},
                 time_limit=COURSE_LENGTH_M / velocity + 15.0, seed=0, lidar=lidar)
    follower = load(WallFollowerParams,
                    overrides={"controller": controller, **s.follower.model_dump(exclude_none=True)})
    return LoadedScenario(Path("table1.yaml"), s, follower, load(SafetyParams))


def estimated_errors(record: RunRecord, desired: float) -> dict[str, float | None]:
    """Max and min of |desired - estimate| and the signed average, the seed's way (FollowerStatus)."""
    errors = np.array([desired - m.estimated_distance for m in record.follower
                       if m.estimated_distance is not None and m.stamp >= SKIP_S])
    if errors.size == 0:
        return {}
    return {"estimated_max_error_m": round(float(np.abs(errors).max()), 4),
            "estimated_min_error_m": round(float(np.abs(errors).min()), 4),
            "estimated_avg_error_m": round(float(errors.mean()), 4)}


def row(controller: str, velocity: float, record: RunRecord, desired: float = 1.0) -> Row:
    states = [s for s in record.states if not s.paused]
    _, _, end = course_ends()
    return replace(ground_truth_row(controller, velocity, record, desired), **estimated_errors(record, desired),
                   time_to_end_s=time_to_end(states, end), mean_speed_mps=mean_speed(states))


def course_ends() -> tuple:
    """The U-course's right-wall start and end zone: (course, start, (x, y, radius))."""
    course = u_course()
    return course, course.starts["right"], course.ends["right"]


def ground_truth_row(controller: str, velocity: float, record: RunRecord, desired: float = 1.0) -> Row:
    stamps, errors = wall_error_series(record.states, -1, desired, after_s=SKIP_S)
    all_stamps, all_errors = wall_error_series(record.states, -1, desired)
    r = lambda v: round(float(v), 4)  # noqa: E731
    if errors.size == 0:
        return Row(controller, velocity, None, None, None, None, None, None, record.metrics["collided"],
                   record.metrics["reached_end"], record.metrics["safety_stops"], record.metrics["late_commands"])
    return Row(controller, velocity, r(np.abs(errors).max()), r(np.abs(errors).min()), r(errors.mean()),
               r(np.abs(errors).mean()), r(np.sqrt(np.mean(errors**2))),
               settle_time(all_stamps, all_errors, SETTLE_BAND_M), record.metrics["collided"],
               record.metrics["reached_end"], record.metrics["safety_stops"], record.metrics["late_commands"])


def run(out: Path | None, clocking: Clocking, velocities=VELOCITIES, controllers=CONTROLLERS,
        progress: bool = True, car_params: Path | None = None,
        lidar: str = DEFAULT_LIDAR) -> tuple[list[Row], dict[tuple[str, float], RunRecord]]:
    rows, records = [], {}
    car_model = load(CarParams, car_params).model
    jobs = [(c, v) for c in controllers for v in velocities]
    bar = RunProgress(jobs, "table1", enabled=progress)
    for controller, velocity in bar:
        bar.set_postfix_str(f"{controller} {velocity:g} m/s")
        log_dir = (out / "logs" / f"{controller}_{velocity:g}") if out else None
        record = run_scenario(scenario(controller, velocity, lidar), clocking, log_dir, car_params)
        records[(controller, velocity)] = record
        rows.append(replace(row(controller, velocity, record), clock=record.metrics["clock"],
                            car_model=car_model))
    return rows, records


# ------------------------------------------------------------------ output
def markdown(rows: list[Row]) -> str:
    head = ("controller", "velocity (m/s)", "max error (m)", "min error (m)", "average error (m)", "mean abs error (m)",
            "RMS error (m)", "settle within 0.1 m (s)", "collided", "safety stops", "to the end (s)",
            "mean speed (m/s)",
            "late commands",
            "as the seed measured: max / min / average (m)", "seed report: max / min / average (m)")
    cells = []
    for x in rows:
        seed = SEED_TABLE1.get(x.velocity) if x.controller == "seed" else None
        seed_text = f"{seed[0]:.2f} / {seed[1]:.0f} / {seed[2]:.3f}" if seed else ""
        cells.append([x.controller, f"{x.velocity:g}", cell(x.max_error_m), cell(x.min_error_m), cell(x.avg_error_m),
                      cell(x.mean_abs_error_m), cell(x.rms_error_m), cell(x.settle_time_s), cell(x.collided),
                      str(x.safety_stops), cell(x.time_to_end_s), cell(x.mean_speed_mps), cell(x.late_commands),
                      f"{cell(x.estimated_max_error_m)} / {cell(x.estimated_min_error_m)} / "
                      f"{cell(x.estimated_avg_error_m)}", seed_text])
    models = sorted({x.car_model for x in rows if x.car_model})
    return markdown_table(head, cells) + (
        "\n\nErrors: true LiDAR-to-wall distance (sim ground truth) minus the desired 1.0 m, "
        f"after the first {SKIP_S:g} s; max and min of |error|, average of the signed error, "
        "as the seed's columns. As the seed measured: the desired 1.0 m minus the follower's own estimate "
        "of the distance (its FollowerStatus), over the same seconds. The seed's figures are from the real "
        f"car. Car model: {', '.join(models) or 'kinematic'} (car.yaml `model`).\n") + clock_note(rows)


def write_outputs(rows: list[Row], records: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "table1.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(asdict(rows[0])) + ["seed_max_m", "seed_min_m", "seed_avg_m"])
        writer.writeheader()
        for x in rows:
            seed = SEED_TABLE1.get(x.velocity) if x.controller == "seed" else None
            writer.writerow({**asdict(x), "seed_max_m": seed[0] if seed else "", "seed_min_m": seed[1] if seed else "",
                             "seed_avg_m": seed[2] if seed else ""})
    (out / "table1.md").write_text(markdown(rows))
    plot(records, out)


def plot(records: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for velocity in sorted({v for _, v in records}):
        fig4, ax4 = plt.subplots(figsize=(9, 4))
        fig5, ax5 = plt.subplots(figsize=(9, 4))
        for controller in CONTROLLERS:
            record = records.get((controller, velocity))
            if record is None:
                continue
            t = [s.stamp for s in record.states if s.wall_distance_right is not None]
            d = [s.wall_distance_right for s in record.states if s.wall_distance_right is not None]
            ax4.plot(t, d, label=f"{controller}: true distance")
            est = [(m.stamp, m.estimated_distance) for m in record.follower if m.estimated_distance is not None]
            if est:
                ax4.plot(*zip(*est), linestyle=":", label=f"{controller}: estimated")
            ax5.plot(t, np.array(d) - 1.0, label=controller)
        ax4.axhline(1.0, color="k", linewidth=0.8, label="desired")
        for ax, fig, name, ylabel in ((ax4, fig4, "fig4", "distance to wall (m)"), (ax5, fig5, "fig5", "error (m)")):
            ax.set_xlabel("time (s)")
            ax.set_ylabel(ylabel)
            ax.set_title(f"U-course, right wall, {velocity:g} m/s")
            ax.legend(loc="best", fontsize=8)
            ax.grid(alpha=0.3)
            fig.tight_layout()
            fig.savefig(out / f"{name}_v{velocity:.2f}.png", dpi=100)
            plt.close(fig)


def main(args) -> int:
    velocities = tuple(args.velocities) if args.velocities else VELOCITIES
    controllers = tuple(args.controllers) if args.controllers else CONTROLLERS
    rows, records = run(args.out, chosen_clock(args), velocities, controllers, progress=not args.json,
                        car_params=args.car_params, lidar=args.lidar_params)
    if args.out:
        write_outputs(rows, records, args.out)
    if args.json:
        hidden = ("reached_end", "late_commands", "safety_stops")  # in the CSV and Markdown; JSON keeps the spec's keys
        print(json.dumps([{k: v for k, v in asdict(x).items() if k not in hidden} for x in rows]))
    else:
        print(markdown(rows))
        if args.out:
            print(f"wrote table1.csv, table1.md and fig4/fig5 PNGs to {args.out}")
    return 0
