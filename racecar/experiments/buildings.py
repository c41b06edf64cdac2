"""Wall following in buildings: Levine Hall, the loop, the dead end
and generated floors (racecar/evaluation/floors.py); every map x side x speed, both
controllers, the realistic LiDAR on, every run through the full multi-process
stack, judged on the sim's ground truth.

    racecar experiment buildings [--json] [--out DIR] [--time-scale K]
                                 [--maps levine loop dead_end floor_1 floor_2] [--velocities 1 2 3 4]
                                 [--controllers seed pursuit] [--follower-params wall_follower.yaml]
                                 [--ray [--address HEAD:6379]]

With --ray its rows run as Ray tasks (racecar/experiments/on_ray.py), on this machine's cores or a
cluster's, each the same run in a process of its own: the same table.

Per run: distance driven, collided, time stuck (no 0.1 m of progress in the
last 5 s), mean and max |error| on corridor segments, the MIT wall_follower
test's loss and score, whether the end zone was reached (routes that have one),
and the safety controller's stops. With --out: CSV, Markdown and a plot of
every path on its map.
"""
from __future__ import annotations

import json
import math
import tempfile
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from racecar.evaluation import floors
from racecar.evaluation.metrics import (
    CORRIDOR_MAX_WIDTH_M,
    LAP_RADIUS_M,
    PROGRESS_M,
    STUCK_WINDOW_S,
    corridor_errors,
    lap_time,
    mean_speed,
    reached,
    stuck_time,
    time_to_end,
)
from racecar.evaluation.runner import Clocking, RunRecord, chosen_clock, run_scenario
from racecar.evaluation.scenario import DEFAULT_LIDAR, LoadedScenario, Scenario
from racecar.screen import RunProgress
from racecar.tables import cell, clock_note, markdown_table, write_csv
from runtime.params import SafetyParams, WallFollowerParams, load
from services.sim.courses import get_course
from services.sim.maps import builtin, builtin_name, load_map
from services.wall_follower.followers import FOLLOWERS

FLOOR_SEEDS = (1, 2)  # generated floors in the set
LEVINE = Path(__file__).resolve().parents[2] / "maps" / "levine.yaml"
VELOCITIES = (1.0, 2.0, 3.0, 4.0)
CONTROLLERS = FOLLOWERS.names()  # every registered wall follower: the seed's PD and pursuit
LIDAR = DEFAULT_LIDAR
DESIRED_M = 1.0
# The MIT test's score is 1 / (alpha * loss + 1); its alpha is not published (the TAs chose it so their
# solution scores in the 90s), so this one is ours: 1 per metre, a loss of 0.1 m scores 0.91.
MIT_ALPHA_PER_M = 1.0
PLOT_MARGIN_M = 3.0  # map shown round the paths
TIME_MARGIN_S = 15.0  # sim seconds a run gets beyond its route length at speed
MAPS = ("levine", "loop", "dead_end", *(f"floor_{seed}" for seed in FLOOR_SEEDS))


@dataclass(frozen=True)
class Route:
    map: str  # builtin:NAME, or a map file
    label: str
    side: int
    start: tuple[float, float, float]
    length_m: float  # how far the run drives, for its time limit
    end: tuple[float, float, float] | None = None  # an end zone (x, y, radius) that ends the run when reached


def floor_routes(seed: int, where: Path) -> list[Route]:
    """Laps of a generated floor (racecar/evaluation/floors.py), written to `where`, on both walls."""
    name = f"floor_{seed}"
    floor = floors.generate(seed)
    floors.write(floor, where, name)
    return [Route(str(where / f"{name}.yaml"), f"{name} {side_name}", side, floor.starts[side_name], 60.0)
            for side_name, side in (("left", 1), ("right", -1))]


def routes(floor_dir: Path | None = None) -> dict[str, list[Route]]:
    loop, dead_end = get_course("loop"), get_course("dead_end")
    floor_dir = floor_dir or Path(tempfile.mkdtemp(prefix="racecar-floors-"))

    def pose(course, name):
        p = course.starts[name]
        return (p.x, p.y, p.yaw)

    return {
        # Levine Hall's inner block: laps on its walls, anticlockwise on the left, clockwise on the right.
        "levine": [Route(str(LEVINE), "levine left", 1, (-1.875, -0.175, 0.0), 60.0),
                   Route(str(LEVINE), "levine right", -1, (7.0, -0.175, math.pi), 60.0)],
        "loop": [Route(builtin("loop"), "loop right", -1, pose(loop, "right"), 60.0),
                 Route(builtin("loop"), "loop left", 1, pose(loop, "left"), 60.0)],
        # In to the end, turn round, back out past the alcove to the mouth.
        "dead_end": [Route(builtin("dead_end"), "dead_end right", -1, pose(dead_end, "right"), 25.0,
                           dead_end.ends["right"]),
                     Route(builtin("dead_end"), "dead_end left", 1, pose(dead_end, "left"), 25.0,
                           dead_end.ends["left"])],
        **{f"floor_{seed}": floor_routes(seed, floor_dir) for seed in FLOOR_SEEDS},
    }


@dataclass(frozen=True)
class Row:
    route: str
    controller: str
    velocity: float
    distance_m: float
    collided: bool
    stuck_s: float
    mean_abs_error_m: float | None
    max_abs_error_m: float | None
    mit_loss_m: float | None
    mit_score: float | None
    reached_end: bool | None
    safety_stops: int
    clock: str = ""  # which clock made the run (lockstep, realtime)
    lap_time_s: float | None = None  # to the first lap's end or, on a route with one, to the end zone
    mean_speed_mps: float | None = None  # distance over the run's sim time, the stops included


def scenario(route: Route, controller: str, velocity: float, follower_params: Path | None = None) -> LoadedScenario:
    x, y, yaw = route.start
    end = {"x": route.end[0], "y": route.end[1], "radius": route.end[2]} if route.end else None
    s = Scenario(map=route.map, start={"x": x, "y": y, "yaw": yaw},
                 follower={"side": route.side, "velocity": velocity, "desired_distance": DESIRED_M}, end=end,
                 time_limit=route.length_m / velocity + TIME_MARGIN_S, seed=0, lidar=LIDAR)
    overrides = {"controller": controller, **s.follower.model_dump(exclude_none=True)}
    follower = load(WallFollowerParams, follower_params, overrides=overrides)
    return LoadedScenario(Path("buildings.yaml"), s, follower, load(SafetyParams))




def row(route: Route, controller: str, velocity: float, record: RunRecord) -> Row:
    states = [s for s in record.states if not s.paused]
    errors = corridor_errors(states, route.side, DESIRED_M)
    mit = [abs(v - DESIRED_M) for v in (s.mit_mean_abs_y(route.side) for s in states) if v is not None]
    loss = float(np.mean(mit)) if mit else None
    r4 = lambda v: round(float(v), 4) if v is not None else None  # noqa: E731
    return Row(route.label, controller, velocity, round(states[-1].distance_driven, 2) if states else 0.0,
               record.metrics["collided"], stuck_time(states),
               r4(errors.mean()) if errors.size else None, r4(errors.max()) if errors.size else None,
               r4(loss), r4(1.0 / (MIT_ALPHA_PER_M * loss + 1.0)) if loss is not None else None,
               any(reached(s, route.end) for s in states) if route.end else None, record.metrics["safety_stops"],
               lap_time_s=time_to_end(states, route.end) if route.end else lap_time(states),
               mean_speed_mps=mean_speed(states))


Trace = list[tuple[float, float, bool]]  # a run's path for the plots: x, y, collided


def trace(record: RunRecord) -> Trace:
    return [(s.x, s.y, s.collided) for s in record.states]


@dataclass(frozen=True)
class Job:
    """One row to run: the route (by map and its index there), the controller, the speed."""
    map: str
    index: int
    controller: str
    velocity: float

    def log_name(self, route: Route) -> str:
        return f"{route.label.replace(' ', '_')}_{self.controller}_{self.velocity:g}"


def jobs_for(table: dict[str, list[Route]], maps, velocities, controllers) -> list[Job]:
    return [Job(m, i, c, v) for m in maps for i in range(len(table[m])) for c in controllers for v in velocities]


def run_one(job: Job, table: dict[str, list[Route]], clocking: Clocking, log_dir: Path | None,
            car_params: Path | None = None, follower_params: Path | None = None) -> tuple[Row, Trace]:
    route = table[job.map][job.index]
    record = run_scenario(scenario(route, job.controller, job.velocity, follower_params), clocking, log_dir,
                          car_params)
    return replace(row(route, job.controller, job.velocity, record), clock=record.metrics["clock"]), trace(record)


def run(out: Path | None, clocking: Clocking, maps, velocities, controllers, progress: bool = True,
        car_params: Path | None = None, follower_params: Path | None = None,
        ray_address: str | None = None, use_ray: bool = False, node_ip: str | None = None) -> tuple[list[Row], dict]:
    """The rows in the jobs' order, and per (route, controller, velocity) the run's trace."""
    table = routes(out / "floors" if out else None)
    jobs = jobs_for(table, maps, velocities, controllers)
    if use_ray:
        from racecar.experiments import on_ray
        results = on_ray.run_rows(jobs, clocking, out, car_params, follower_params, ray_address, progress, node_ip)
    else:
        results = []
        bar = RunProgress(jobs, "buildings", enabled=progress)
        for job in bar:
            route = table[job.map][job.index]
            bar.set_postfix_str(f"{route.label} {job.controller} {job.velocity:g} m/s")
            log_dir = out / "logs" / job.log_name(route) if out else None
            results.append(run_one(job, table, clocking, log_dir, car_params, follower_params))
    rows = [r for r, _ in results]
    traces = {(table[j.map][j.index], j.controller, j.velocity): t for j, (_, t) in zip(jobs, results)}
    return rows, traces


# ------------------------------------------------------------------ output
def markdown(rows: list[Row]) -> str:
    head = ("route", "controller", "v (m/s)", "distance (m)", "collided", "stuck (s)", "mean \\|error\\| (m)",
            "max \\|error\\| (m)", "MIT loss (m)", "MIT score", "end reached", "safety stops", "lap / to end (s)",
            "mean speed (m/s)")
    table = markdown_table(head, ([x.route, x.controller, f"{x.velocity:g}", f"{x.distance_m:.1f}", cell(x.collided),
                                   f"{x.stuck_s:g}", cell(x.mean_abs_error_m), cell(x.max_abs_error_m),
                                   cell(x.mit_loss_m), cell(x.mit_score), cell(x.reached_end), str(x.safety_stops),
                                   cell(x.lap_time_s), cell(x.mean_speed_mps)]
                                  for x in rows))
    return table + (
        f"\n\nRealistic LiDAR (lidar_realistic.yaml). Errors on corridor samples (true left + right distance "
        f"at most {CORRIDOR_MAX_WIDTH_M:g} m), against the desired {DESIRED_M:g} m or half the corridor where it is "
        f"narrower; stuck: sim seconds with less than {PROGRESS_M:g} m of progress in the last "
        f"{STUCK_WINDOW_S:g} s; MIT loss: mean |mean |y| of the side beams within 1.5 m ahead - desired|, "
        f"score 1 / ({MIT_ALPHA_PER_M:g}/m * loss + 1); lap: sim seconds to the first return within "
        f"{LAP_RADIUS_M:g} m of the start (to the end zone on routes with one); mean speed: distance over "
        f"sim time, stops included.\n") + clock_note(rows)


def write_outputs(rows: list[Row], traces: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "buildings.csv")
    (out / "buildings.md").write_text(markdown(rows))
    plot(traces, out)


def plot(traces: dict[tuple[Route, str, float], Trace], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for label in sorted({route.label for route, _, _ in traces}):
        runs = {k: v for k, v in traces.items() if k[0].label == label}
        route = next(iter(runs))[0]
        fig, ax = plt.subplots(figsize=(10, 7))
        draw_map(ax, route.map)
        for (_, controller, velocity), path in sorted(runs.items(), key=lambda kv: (kv[0][1], kv[0][2])):
            ax.plot([x for x, _, _ in path], [y for _, y, _ in path], linewidth=0.8,
                    linestyle="-" if controller == "pursuit" else "--", label=f"{controller} {velocity:g} m/s")
            crash = next(((x, y) for x, y, collided in path if collided), None)
            if crash is not None:
                ax.plot(*crash, "rx", markersize=8)
        ax.plot(route.start[0], route.start[1], "k^", label="start")
        xs = [x for path in runs.values() for x, _, _ in path]
        ys = [y for path in runs.values() for _, y, _ in path]
        ax.set_xlim(min(xs) - PLOT_MARGIN_M, max(xs) + PLOT_MARGIN_M)  # the paths, not a map file's unknown
        ax.set_ylim(min(ys) - PLOT_MARGIN_M, max(ys) + PLOT_MARGIN_M)
        ax.set_aspect("equal")
        ax.set_title(f"{label}: paths (x: collision)")
        ax.legend(loc="best", fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"path_{label.replace(' ', '_')}.png", dpi=100)
        plt.close(fig)


def draw_map(ax, spec: str) -> None:
    loaded = load_map(spec)
    if builtin_name(spec) is not None:
        for x0, y0, x1, y1 in loaded.static.walls:
            ax.plot([x0, x1], [y0, y1], "k-", linewidth=1.2)
        return
    grid = loaded.static
    h, w = grid.occupied.shape
    extent = [grid.origin.x, grid.origin.x + w * grid.resolution, grid.origin.y, grid.origin.y + h * grid.resolution]
    ax.imshow(grid.occupied, origin="lower", extent=extent, cmap="Greys", alpha=0.6)


def main(args) -> int:
    maps = tuple(args.maps) if args.maps else MAPS
    velocities = tuple(args.velocities) if args.velocities else VELOCITIES
    controllers = tuple(args.controllers) if args.controllers else CONTROLLERS
    rows, traces = run(args.out, chosen_clock(args), maps, velocities, controllers, progress=not args.json,
                       car_params=args.car_params, follower_params=args.follower_params,
                       ray_address=args.address, use_ray=args.ray or args.address is not None,
                       node_ip=args.node_ip)
    if args.out:
        write_outputs(rows, traces, args.out)
    if args.json:
        print(json.dumps([asdict(x) for x in rows]))
    else:
        print(markdown(rows))
        if args.out:
            print(f"wrote buildings.csv, buildings.md and the path plots to {args.out}")
    return 0
