"""Same scenario, same answer: a scenario file run several times through the whole multi-process
stack, on an idle machine and with busy-loop processes pinned to every core, printing each run's
trajectory hash (SHA-256 over every state of the run, sim/status; for a fleet, over every car's),
its metrics, its late commands and its real-time factor.

    python -m benchmarks.determinism [FILE ...] [--runs 5] [--loaded-runs 5] [--realtime]

In lockstep (the default) every hash and every metric but the real-time factor must be equal:
the benchmark exits 1 if they are not. With --realtime it shows what the wall clock does to the
same runs (the hashes differ; late commands and safety stops are counted).
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks import cli
from racecar.evaluation import runner
from racecar.evaluation.runner import Clocking, RunFailed, run_scenario
from racecar.evaluation.scenario import load_scenario
from racecar.fleet.runner import run_fleet
from racecar.fleet.scenario import is_fleet_file, load_fleet

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIOS = (ROOT / "scenarios" / "u_course_right.yaml", ROOT / "scenarios" / "straight_wall_cone.yaml")
BUSY_LOOP = "while True: pass"
WALL_CLOCK_METRICS = ("realtime_factor",)  # the one metric that is the machine's, not the run's


@dataclass(frozen=True)
class Run:
    loaded: bool
    metrics: dict
    wall_s: float

    @property
    def judged(self) -> dict:
        """The metrics a same-input run must reproduce."""
        return {k: v for k, v in self.metrics.items() if k not in WALL_CLOCK_METRICS}

    def line(self) -> str:
        m = self.metrics
        return (f"{'loaded' if self.loaded else 'idle  '}  {m['trajectory_hash'][:16]}  mean |e| "
                f"{m['mean_abs_error_m']}  max |e| {m['max_abs_error_m']}  time {m['time_s']} s  late commands "
                f"{m['late_commands']}  safety stops {m['safety_stops']}  {m['realtime_factor']:.2f}x real time "
                f"({self.wall_s:.1f} s wall)")


class BusyLoops:
    """One spinning process pinned to each core, at normal priority: a machine that is busy."""

    def __init__(self) -> None:
        self.processes: list[subprocess.Popen] = []

    def __enter__(self) -> "BusyLoops":
        for core in sorted(os.sched_getaffinity(0)):
            process = subprocess.Popen([sys.executable, "-c", BUSY_LOOP], stdin=subprocess.DEVNULL)
            os.sched_setaffinity(process.pid, {core})
            self.processes.append(process)
        return self

    def __exit__(self, *_exc: object) -> None:
        for process in self.processes:
            process.kill()
        for process in self.processes:
            process.wait()


def fleet_metrics(fleet: dict) -> dict:
    """A fleet run's metrics in a one-car run's shape, for the same report: one hash over every car's,
    the worst error, the sums of what is counted; every car's own metrics (less the machine's real-time
    factor) and the inter-car events kept beside them to be judged too."""
    cars = fleet["cars"].values()
    digest = hashlib.sha256("".join(c["trajectory_hash"] for c in cars).encode()).hexdigest()
    return {"trajectory_hash": digest, "mean_abs_error_m": max(c["mean_abs_error_m"] for c in cars),
            "max_abs_error_m": max(c["max_abs_error_m"] for c in cars), "time_s": max(c["time_s"] for c in cars),
            "late_commands": sum(c["late_commands"] or 0 for c in cars),
            "safety_stops": sum(c["safety_stops"] for c in cars), "scans": sum(c["scans"] for c in cars),
            "realtime_factor": min(c["realtime_factor"] for c in cars),
            "cars": {name: {k: v for k, v in c.items() if k not in WALL_CLOCK_METRICS}
                     for name, c in fleet["cars"].items()},
            "closest_approach_m": fleet["closest_approach_m"], "contacts": fleet["contacts"]}


def run_once(path: Path, clocking: Clocking) -> dict:
    if is_fleet_file(path):
        return fleet_metrics(run_fleet(load_fleet(path), clocking).metrics)
    return run_scenario(load_scenario(path), clocking).metrics


def run_file(path: Path, clocking: Clocking, loaded: bool) -> Run:
    started = time.monotonic()
    if loaded:
        with BusyLoops():
            metrics = run_once(path, clocking)
    else:
        metrics = run_once(path, clocking)
    return Run(loaded, metrics, time.monotonic() - started)


def runs_of(path: Path, clocking: Clocking, idle: int, loaded: int) -> list[Run]:
    return [run_file(path, clocking, False) for _ in range(idle)] + [run_file(path, clocking, True)
                                                                      for _ in range(loaded)]


def identical(runs: list[Run]) -> bool:
    return all(run.judged == runs[0].judged for run in runs)


def main(argv: list[str] | None = None) -> int:
    parser = cli.base_parser("determinism", __doc__)
    parser.add_argument("files", type=Path, nargs="*", default=list(DEFAULT_SCENARIOS), help="scenario files")
    parser.add_argument("--runs", type=int, default=5, help="runs on the idle machine (default %(default)s)")
    parser.add_argument("--loaded-runs", type=int, default=5,
                        help="runs with a busy loop pinned to every core (default %(default)s)")
    parser.add_argument("--realtime", action="store_true", help="the real-time clock instead of lockstep")
    parser.add_argument("--json", action="store_true", help="print every run's metrics as one JSON object")
    args = parser.parse_args(argv)
    clocking = Clocking(lockstep=not args.realtime)
    runner.interrupted.install()  # SIGINT/SIGTERM end the run under way; its stack and busy loops are stopped
    try:
        return report(args, clocking)
    except RunFailed as exc:
        print(f"benchmarks.determinism: {exc}", file=sys.stderr)
        return 1


def report(args, clocking: Clocking) -> int:
    every, all_same = {}, True
    for path in args.files:
        print(f"{path.name}, {clocking.name} clock, {args.runs} idle + {args.loaded_runs} loaded runs", flush=True)
        runs = runs_of(path, clocking, args.runs, args.loaded_runs)
        for run in runs:
            print(f"  {run.line()}", flush=True)
        same = identical(runs)
        all_same &= same
        late = sum(run.metrics["late_commands"] or 0 for run in runs)
        scans = sum(run.metrics["scans"] for run in runs)
        print(f"  -> {'identical' if same else 'DIFFERENT'}: {len({r.metrics['trajectory_hash'] for r in runs})} "
              f"distinct trajectory hash(es); late commands {1000 * late / scans:.1f} per 1,000 scans; "
              f"safety stops {sum(run.metrics['safety_stops'] for run in runs)}", flush=True)
        every[path.name] = [run.metrics | {"loaded": run.loaded} for run in runs]
    if args.json:
        print(json.dumps(every))
    return 0 if all_same or args.realtime else 1


if __name__ == "__main__":
    raise SystemExit(main())
