"""The `racecar` command line.

    racecar up                      # router + five services, live status line, Ctrl-C stops all
    racecar up --sim-duration 60    # headless: run 60 sim seconds, print a JSON summary
    racecar up --car mit_racecar --ros2 bridge   # the real ROS 2 car instead of the sim (or --ros2 rmw_zenoh)
    racecar scenario FILE [--json]  # run a scenario file through the stack, print its metrics
    racecar experiment table1|table2 [--json] [--out DIR]   # the seed report's Tables 1 and 2
    racecar experiment buildings [--json] [--out DIR]       # real buildings, realistic LiDAR
    racecar floor --seed N --out DIR                        # a generated building floor and its scenarios
    racecar faults [--json] [--case NAME]   # kill or freeze each process: does the car come to rest?
    racecar sweep SPEC [--address ADDR]     # tune parameters over scenarios on Ray Tune
    racecar bag convert IN.mcap OUT         # a recording as a rosbag2 bag that ROS 2 tools read
    racecar grade [--follower-cmd CMD]      # score a wall follower and the safety controller on a fixed suite
    racecar new follower DIR                # a follower of your own, written against the wire, with its test
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml

from racecar.evaluation import runner
from racecar.evaluation.metrics import summarize
from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import LOCKSTEP, RunFailed, chosen_clock, run_scenario
from racecar.evaluation.scenario import DEFAULT_LIDAR, ScenarioError, load_scenario
from racecar.fleet import up as fleet_up
from racecar.fleet.runner import run_fleet
from racecar.fleet.scenario import is_fleet_file, load_fleet
from racecar.grading import command as grade_command
from racecar.operate import echo, graph, monitor, param, teleop
from racecar.recording import bag_command, record, replay
from racecar.screen import LiveLine
from racecar.security import credentials
from racecar.stack.compile_kernels import ensure_compiled
from racecar.stack.launch import ALIVE_TIMEOUT_S, VIEW, PortInUse, Stack, StackSpec, flags, free_port
from racecar.stack.preflight import check_sim
from racecar.sweep import command as sweep_command
from racecar.view import command as view_command
from racecar.view.command import add_view_arguments, view_flags, views_asked
from runtime import keys
from runtime.access import ROS2_BRIDGE, CredentialsError, check_exposure
from runtime.bus import Shutdown, setup_logging
from runtime.host_tuning import LOCKSTEP_PROFILE
from runtime.params import CarParams, SafetyParams, SimParams, ViewParams, WallFollowerParams, load, load_car
from schemas import MuxStatus, SafetyStatus, VehicleState
from services.wall_follower.followers import FOLLOWERS
from services.wall_follower.limits import check_speeds

CAR_PARAMS_HELP = ("a car parameter file for every service (e.g. `model: single_track`, the car whose tires slip, "
                   "or a longer command_delay, to see how the controllers cope with latency)")
STATUS_PERIOD_S = 0.25  # wall seconds between status line refreshes
LIDAR_HELP = ("a LiDAR parameter file, or a packaged profile: realistic (the default: mixed pixels, lost returns "
              "at grazing incidence, datasheet noise, scan latency) or packaged (lidar.yaml's clean sensor)")


def _add_up(sub: argparse._SubParsersAction) -> None:
    up = sub.add_parser("up", help="run the whole stack as separate processes",
                        description="Start the router and the five services, show a live status line, "
                                    "stop everything on Ctrl-C.")
    follower, sim = load(WallFollowerParams), load(SimParams)
    up.add_argument("--port", type=int, default=7447, help="router port on 127.0.0.1 (default %(default)s, Zenoh's "
                                                          "own; 0: any free port)")
    up.add_argument("--listen", help="the router's endpoint instead, e.g. tcp/0.0.0.0:7447 to be reached from "
                                     "other machines (needs --credentials)")
    up.add_argument("--credentials", default=os.environ.get("RACECAR_CREDENTIALS"),
                    help="credentials directory (racecar credentials init DIR): every process authenticates "
                         "and the router enforces the roles (env RACECAR_CREDENTIALS)")
    up.add_argument("--namespace", default="", help="key prefix for this car")
    up.add_argument("--sim-duration", type=float, metavar="SIM_S",
                    help="run this many seconds of sim time headless, then print a JSON summary (default: until "
                         "Ctrl-C)")
    up.add_argument("--map", help="builtin:NAME or a ROS map_server YAML file (default: sim.yaml's demo_map, "
                                  "the closed loop)")
    up.add_argument("--start", help="named start pose or X,Y,YAW")
    up.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R", help="add a cone; repeatable")
    up.add_argument("--time-scale", type=float, help=f"sim seconds per wall second (default {sim.time_scale:g}, "
                                                      "sim.yaml)")
    up.add_argument("--lockstep", action="store_true",
                    help="the sim waits for the control loop's answer to every scan, then runs as fast as it can "
                         "(deterministic; the car's world, faults and driving by hand, want real time: the default)")
    up.add_argument("--side", type=int, choices=(-1, 1),
                    help=f"wall to follow: +1 left, -1 right (default {follower.side:+d}, wall_follower.yaml)")
    up.add_argument("--velocity", type=float, help=f"m/s, at most the car's max_speed (default {follower.velocity:g}, "
                                                   "wall_follower.yaml)")
    up.add_argument("--desired-distance", type=float,
                    help=f"m (default {follower.desired_distance:g}, wall_follower.yaml)")
    up.add_argument("--threshold", type=float, help=f"safety stop threshold, m (default "
                                                    f"{load(SafetyParams).seed.threshold:g}, safety.yaml)")
    up.add_argument("--log-dir", type=Path, help="where each process writes its log (default: a temp dir)")
    up.add_argument("--car", help="a real car's figures for every service (runtime/params/cars: mit_racecar, f1tenth, "
                                  "or a car file): wheelbase, limits, LiDAR, and its ROS 2 topics for --ros2")
    up.add_argument("--ros2", choices=("bridge", "rmw_zenoh"),
                    help="drive the real ROS 2 car instead of the sim, its topics reaching this router through "
                         "zenoh-bridge-ros2dds (bridge) or rmw_zenoh: the ros2_bridge service in the sim's place")
    fleet = up.add_mutually_exclusive_group()
    fleet.add_argument("--fleet", type=Path, metavar="FILE",
                       help="several cars in one world: a fleet file (docs/operating/fleet.md), each car's stack "
                            "under its name")
    fleet.add_argument("--cars", type=int, metavar="N",
                       help="N cars one behind the other on the demo course, car1 ... carN (--side, --velocity, "
                            "--desired-distance for each)")
    up.add_argument("--view", action="store_true",
                    help="also run the live view (racecar view): a Foxglove WebSocket server and a web page")
    add_view_arguments(up, load(ViewParams))
    up.set_defaults(func=cmd_up)


def wait_for_view(stack: Stack, views: int) -> list[str]:
    """The addresses the view announces once each of its `views` listens (its own lines, so ports it
    picked are right); probing its ports instead would log a failed handshake in the view."""
    deadline = time.monotonic() + ALIVE_TIMEOUT_S
    while time.monotonic() < deadline:
        stack.check_running()
        lines = [line for line in stack.log_text(VIEW).splitlines() if line.startswith(view_command.ANNOUNCES)]
        if len(lines) == views:
            return lines
        time.sleep(STATUS_PERIOD_S)  # polling the view's log: there is nothing to block on
    raise TimeoutError(f"the view did not announce its addresses within {ALIVE_TIMEOUT_S} s")


def spec_from_args(args: argparse.Namespace) -> tuple[StackSpec, WallFollowerParams]:
    follower = load(WallFollowerParams, overrides={"side": args.side, "velocity": args.velocity,
                                                   "desired_distance": args.desired_distance})
    check_speeds(follower, load_car(args.car).car if args.car else load(CarParams))  # now, not by a dying service
    start = args.start or ("right" if follower.side < 0 else "left")
    spec = StackSpec(
        port=args.port or free_port(),
        listen=args.listen,
        credentials=args.credentials,
        namespace=args.namespace,
        log_dir=args.log_dir or Path(tempfile.mkdtemp(prefix="racecar-")),
        args={
            "sim": ["--paused", *flags(map=args.map or load(SimParams).demo_map, start=start, obstacle=args.obstacle,
                                        time_scale=args.time_scale,
                                        clock=LOCKSTEP if getattr(args, "lockstep", False) else None)],
            "wall_follower": flags(side=follower.side, velocity=follower.velocity,
                                    desired_distance=follower.desired_distance),
            "safety": flags(threshold=args.threshold),
        },
        view=view_flags(args) if args.view else None,
        host_params=LOCKSTEP_PROFILE if getattr(args, "lockstep", False) else None,
    )
    if args.car or args.ros2:
        with_car(spec, args.car, args.ros2)
    return spec, follower


def with_car(spec: StackSpec, car: str | None, ros2: str | None) -> None:
    """A real car's figures for every service (its sections written as parameter files beside the logs),
    and with `ros2` the ros2_bridge on its ROS 2 topics instead of the sim."""
    extra: list[str] = []
    if car:
        profile = load_car(car)
        where = spec.log_dir or Path(tempfile.mkdtemp(prefix="racecar-"))
        where.mkdir(parents=True, exist_ok=True)
        files = {}
        for section in ("car", "lidar"):
            files[section] = where / f"{section}_params.yaml"
            files[section].write_text(yaml.safe_dump(getattr(profile, section).model_dump()))
        extra = flags(car_params=files["car"], lidar_params=files["lidar"])
    for name in ("sim", "wall_follower", "perception", "safety", "mux"):
        with_lidar = name in ("sim", "safety")
        spec.args[name] = [*spec.args.get(name, []), *(extra if with_lidar else extra[:1])]
    if ros2:
        spec.services = (*(s for s in spec.services if s != "sim"), ROS2_BRIDGE)
        spec.args[ROS2_BRIDGE] = flags(car=car, layout=ros2)


def status_line(state: VehicleState | None, mux: MuxStatus | None, safety: SafetyStatus | None,
                side: int, desired: float) -> str:
    if state is None:
        return "waiting for the sim..."
    wall = state.wall_distance(side)
    wall_text = f"wall {wall:4.2f} m err {wall - desired:+5.2f}" if wall is not None else "wall --           "
    # The order is what matters most first: a narrow terminal cuts the end (racecar/screen.py).
    return (f"t {state.stamp:5.1f} s  v {state.speed:4.2f} m/s  steer {state.steering_angle:+4.2f}  {wall_text}  "
            f"safety {'STOP' if safety and safety.engaged else 'ok'}  mux {(mux.active if mux else None) or 'stop'}"
            f"{'  COLLIDED' if state.collided else ''}")


def car_status_line(mux: MuxStatus | None, safety: SafetyStatus | None) -> str:
    """A real car has no ground truth: what the mux sends it and what safety says."""
    if mux is None:
        return "waiting for the car's scans..."
    return (f"t {mux.stamp:7.2f} s | cmd v {mux.output.speed:5.2f} m/s steer {mux.output.steering_angle:+5.2f} rad | "
            f"mux {mux.active or 'stop':6} | safety {'STOP' if safety and safety.engaged else 'ok':4}")


def cmd_up(args: argparse.Namespace) -> int:
    setup_logging()
    try:
        check_exposure((args.listen,) if args.listen else (), args.credentials)
    except CredentialsError as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    if args.lockstep and (args.time_scale is not None or args.ros2):
        print("racecar: --lockstep runs the sim as fast as the loop answers: no --time-scale, and no real car "
              "(--ros2)", file=sys.stderr)
        return 2
    if args.ros2 and args.sim_duration is not None:
        print("racecar: --sim-duration counts the sim's seconds; on a real car (--ros2) stop with Ctrl-C",
              file=sys.stderr)
        return 2
    if args.fleet is not None or args.cars is not None:
        return cmd_up_fleet(args)
    shutdown = Shutdown().install()
    try:
        spec, follower = spec_from_args(args)
        ensure_compiled("racecar")
        if "sim" in spec.services:
            check_sim(spec.args["sim"])  # a bad map or start pose: one line now, not a dead sim in seconds
    except ValueError as exc:  # ParamError and MapError too
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    side, desired = follower.side, follower.desired_distance
    try:
        spec.check_ports_free()
    except PortInUse as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    print(f"racecar: router listening on {spec.router_listen}, logs in {spec.log_dir}", file=sys.stderr)
    stack = Stack(spec)
    observer: Observer | None = None
    try:
        stack.start()
        observer = Observer(spec.bus(), name="racecar_up")
        observer.wait_alive(spec.services, ALIVE_TIMEOUT_S, check=stack.check_running)
        if args.view:
            for line in wait_for_view(stack, views_asked(args)):
                print(f"racecar: {line}", file=sys.stderr)
        if "sim" in spec.services:
            observer.sim_control(keys.SIM_RESUME)
        live = LiveLine(sys.stdout)  # cut to the terminal's width: a wrapped status line adds a line a refresh
        while not shutdown.requested:
            if stack.dead():
                print(f"\nracecar: exited unexpectedly: {stack.dead()}", file=sys.stderr)
                return 1
            state = observer.latest_state()
            if args.sim_duration is not None and state is not None and state.stamp >= args.sim_duration:
                break
            if args.sim_duration is None:
                mux = observer.mux[-1] if observer.mux else None
                safety = observer.safety[-1] if observer.safety else None
                line = car_status_line(mux, safety) if args.ros2 else status_line(state, mux, safety, side, desired)
                live.show(line)
            time.sleep(STATUS_PERIOD_S)  # refresh period of the display, not synchronisation
        if args.sim_duration is not None:
            print(json.dumps(summarize(list(observer.states), side, desired).as_dict()))
        else:
            live.done()
        return 0
    except (TimeoutError, RuntimeError) as exc:
        print(f"racecar: {exc} (see logs in {spec.log_dir})", file=sys.stderr)
        return 1
    finally:
        if observer is not None:
            observer.close()
        unclean = {name: code for name, code in stack.stop().items() if code != 0}
        if unclean:
            print(f"racecar: processes that did not exit cleanly: {unclean}", file=sys.stderr)


def cmd_up_fleet(args: argparse.Namespace) -> int:
    """`racecar up --fleet FILE | --cars N`: one car's flags that a fleet does not take are refused by name."""
    one_car = {"--namespace": args.namespace, "--map": args.map, "--start": args.start, "--obstacle": args.obstacle,
               "--threshold": args.threshold, "--car": args.car, "--ros2": args.ros2, "--view": args.view}
    given = [name for name, value in one_car.items() if value]
    if given:
        print(f"racecar: {', '.join(given)}: one car's; a fleet's cars take theirs from the fleet file",
              file=sys.stderr)
        return 2
    try:
        follower = load(WallFollowerParams, overrides={"side": args.side, "velocity": args.velocity,
                                                       "desired_distance": args.desired_distance})
    except ValueError as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    ensure_compiled("racecar")
    return fleet_up.up_fleet(args, follower)


def add_clock_arguments(parser: argparse.ArgumentParser) -> None:
    """An evaluation's clock (docs/concepts/clocks.md): lockstep unless asked otherwise."""
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--lockstep", action="store_true",
                       help="the default: each scan waits for the control loop's answer; deterministic, as fast "
                            "as the CPUs allow")
    which.add_argument("--realtime", action="store_true", help="step on the wall clock instead (at --time-scale)")
    parser.add_argument("--time-scale", type=float,
                        help="real time only: sim seconds per wall second (default from sim.yaml); implies --realtime")


def _add_scenario(sub: argparse._SubParsersAction) -> None:
    sc = sub.add_parser("scenario", help="run a scenario file through the whole stack and print its metrics",
                        description="Start the multi-process stack on a scenario file, wait for its end, "
                                    "stop everything and print the metrics.")
    sc.add_argument("file", type=Path, help="scenario YAML file (a fleet's, with `cars:`, runs every car)")
    sc.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    add_clock_arguments(sc)
    sc.add_argument("--log-dir", type=Path, help="where each process writes its log (default: a temp dir)")
    sc.set_defaults(func=cmd_scenario)


def cmd_scenario(args: argparse.Namespace) -> int:
    setup_logging()
    try:
        fleet = is_fleet_file(args.file)
        loaded = load_fleet(args.file) if fleet else load_scenario(args.file)
    except ScenarioError as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    try:
        clock = chosen_clock(args) if (args.lockstep or args.realtime or args.time_scale is not None) else None
    except ValueError as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    runner.interrupted.install()  # Ctrl-C ends the wait; the runner still stops every process
    ensure_compiled("racecar")
    try:
        if fleet:
            metrics = run_fleet(loaded, clock, args.log_dir).metrics
        else:
            metrics = run_scenario(loaded, clock, args.log_dir).metrics
    except ScenarioError as exc:  # what the sim would refuse, found before anything started
        print(f"racecar: {exc}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(metrics))
    elif fleet:
        print(f"fleet scenario {args.file}")
        for name, car in metrics["cars"].items():
            print_metrics(f"  car {name}", car, "    ")
        print_metrics("  together", {k: v for k, v in metrics.items() if k != "cars"}, "    ")
    else:
        print_metrics(f"scenario {args.file}", metrics, "  ")
    return 0


def print_metrics(title: str, metrics: dict, indent: str) -> None:
    width = max(map(len, metrics))
    print(title)
    for key, value in metrics.items():
        print(f"{indent}{key:<{width}}  {value}")


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    ex = sub.add_parser("experiment", help="reproduce the seed report's Table 1 or Table 2 through the full stack")
    which = ex.add_subparsers(dest="experiment", required=True)
    t1 = which.add_parser("table1", help="wall following on the U-course at 1.0..4.0 m/s, seed PD vs pursuit")
    t1.add_argument("--json", action="store_true", help="print one JSON array, a row per run")
    t1.add_argument("--out", type=Path, help="write table1.csv, table1.md and the Fig. 4 / Fig. 5 PNGs here")
    add_clock_arguments(t1)
    t1.add_argument("--velocities", type=float, nargs="+", help="instead of 1.0 1.25 1.5 1.75 2.0 2.5 3.0 3.5 4.0")
    t1.add_argument("--controllers", nargs="+", choices=FOLLOWERS.names(),
                    help="instead of every registered wall follower (seed, pursuit)")
    t1.add_argument("--car-params", type=Path, help=CAR_PARAMS_HELP)
    t1.add_argument("--lidar-params", default=DEFAULT_LIDAR, help=LIDAR_HELP)
    t1.set_defaults(func=cmd_experiment)
    t2 = which.add_parser("table2",
                          help="a cone ahead: the seed's threshold stop over 0.4..1.2 m vs the predictive stop")
    t2.add_argument("--json", action="store_true", help="print one JSON array, a row per run")
    t2.add_argument("--out", type=Path, help="write table2.csv, table2.md and stopped_distance.png here")
    add_clock_arguments(t2)
    t2.add_argument("--seed-velocities", type=float, nargs="*", help="instead of 1.0 1.25 1.5 2.0 3.0 4.0")
    t2.add_argument("--velocities", type=float, nargs="*",
                    help="the predictive controller's speeds, instead of 0.5 1.0 ... 4.0")
    t2.add_argument("--thresholds", type=float, nargs="*", help="the seed controller's, instead of 0.4 0.5 ... 1.2")
    t2.add_argument("--lidar-params", default=DEFAULT_LIDAR, help=LIDAR_HELP)
    t2.add_argument("--car-params", type=Path, help=CAR_PARAMS_HELP)
    t2.set_defaults(func=cmd_experiment)
    bd = which.add_parser("buildings", help="wall following in buildings (Levine Hall, a closed loop, a dead end, "
                                            "generated floors), "
                                            "realistic LiDAR, both controllers, 1..4 m/s")
    bd.add_argument("--json", action="store_true", help="print one JSON array, a row per run")
    bd.add_argument("--out", type=Path, help="write buildings.csv, buildings.md and a path plot per route here")
    add_clock_arguments(bd)
    bd.add_argument("--maps", nargs="+", choices=buildings_maps(), help="instead of all of them")
    bd.add_argument("--velocities", type=float, nargs="+", help="instead of 1 2 3 4")
    bd.add_argument("--car-params", type=Path, help=CAR_PARAMS_HELP)
    bd.add_argument("--controllers", nargs="+", choices=FOLLOWERS.names(),
                    help="instead of every registered wall follower (seed, pursuit)")
    bd.add_argument("--follower-params", type=Path, metavar="FILE",
                    help="a wall_follower.yaml over the packaged one (e.g. a sweep's best/wall_follower.yaml)")
    bd.add_argument("--ray", action="store_true", help="run the rows as Ray tasks on this machine's cores "
                    "(the [sweep] extra; the same table)")
    bd.add_argument("--address", help="run the rows on an existing Ray cluster (implies --ray)")
    bd.add_argument("--node-ip", help="with --address: this machine's address on the cluster's network")
    bd.set_defaults(func=cmd_experiment)


def buildings_maps() -> tuple[str, ...]:
    from racecar.experiments.buildings import MAPS

    return MAPS


def _add_floor(sub: argparse._SubParsersAction) -> None:
    fl = sub.add_parser("floor", help="generate a realistic building floor (ROS map_server map) and its scenarios",
                        description="Write DIR/floor_SEED.png and .yaml (map_server format) and a scenario per wall.")
    fl.add_argument("--seed", type=int, default=0,
                    help="the floor's seed (the same seed, the same floor; default %(default)s)")
    fl.add_argument("--out", type=Path, required=True, help="directory to write to")
    fl.set_defaults(func=cmd_floor)


def cmd_floor(args: argparse.Namespace) -> int:
    from racecar.evaluation import floors

    for path in floors.write(floors.generate(args.seed), args.out, f"floor_{args.seed}"):
        print(path)
    return 0


def cmd_experiment(args: argparse.Namespace) -> int:
    if hasattr(args, "lockstep"):
        try:
            chosen_clock(args)
        except ValueError as exc:
            print(f"racecar: {exc}", file=sys.stderr)
            return 2
    runner.interrupted.install()
    ensure_compiled("racecar")
    from racecar.experiments import buildings, table1, table2

    try:
        return {"table1": table1, "table2": table2, "buildings": buildings}[args.experiment].main(args)
    except RunFailed as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 1


def _add_faults(sub: argparse._SubParsersAction) -> None:
    fa = sub.add_parser("faults", help="the fault matrix: kill or freeze each process, see the car come to rest",
                        description="Run every fault case through real processes and print one row per case; "
                                    "exit 1 if any case was unsafe.")
    fa.add_argument("--json", action="store_true", help="print one JSON array, a row per case")
    fa.add_argument("--case", help="run only this case (e.g. kill-mux-3s-2mps)")
    fa.add_argument("--speeds", type=float, nargs="+", help="instead of 2 4 (m/s)")
    fa.add_argument("--log-dir", type=Path, help="where each process writes its log (default: a temp dir)")
    fa.set_defaults(func=cmd_faults)


def cmd_faults(args: argparse.Namespace) -> int:
    setup_logging()
    logging.getLogger().setLevel(logging.WARNING)  # the table, not every node's start-up
    from racecar.evaluation import faults

    try:
        return faults.main(args)
    except (TimeoutError, RuntimeError) as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 1


def build_parser() -> argparse.ArgumentParser:
    """The `racecar` command and every subcommand."""
    parser = argparse.ArgumentParser(prog="racecar", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_up(sub)
    _add_scenario(sub)
    _add_experiment(sub)
    _add_faults(sub)
    _add_floor(sub)
    for tool in (credentials, echo, graph, param, monitor, teleop, record, replay, bag_command, view_command,
                 sweep_command, grade_command):
        tool.register(sub)
    add_verbose(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("INFO" if getattr(args, "verbose", False) else "WARNING")
    return args.func(args)


def add_verbose(parser: argparse.ArgumentParser) -> None:
    """`--verbose` on every command and subcommand (wherever it is typed)."""
    parser.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="log at INFO on stderr (default: warnings and errors only)")
    for action in parser._subparsers._group_actions if parser._subparsers else ():
        for child in action.choices.values():
            add_verbose(child)


if __name__ == "__main__":
    raise SystemExit(main())
