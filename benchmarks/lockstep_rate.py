"""How fast the whole multi-process stack runs in lockstep, and where the time goes.

    python -m benchmarks.lockstep_rate [FILE] [--sim-seconds 12] [--no-baseline]

Runs a scenario (default the U-course on the right wall, the realistic LiDAR) through the real
stack (router, sim, perception, wall follower, safety, mux, and the runner's monitor), first in
lockstep, then, as the baseline of the same run, on the real-time clock at time scale 1. Prints:
  - sim seconds per wall second (the sim's real-time factor) of each, and lockstep's speed-up over
    the baseline's wall time for the same sim time;
  - per lockstep cycle (a scan's barrier): the sim's physics and sensing, its wait for the loop;
  - per process, its CPU time per cycle (/proc: every thread, Zenoh's included) and, per handled
    key, the handler's mean time (health counters), so what to make faster is plain.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks import cli
from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import Clocking, stack_spec
from racecar.evaluation.scenario import LoadedScenario, load_scenario
from racecar.stack.launch import ALIVE_TIMEOUT_S, SERVICES, Stack
from runtime import keys
from schemas import NodeHealth

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = ROOT / "scenarios" / "u_course_right.yaml"
SIM_SECONDS = 12.0  # the U-course at 1 m/s is still in its first corridor: no end zone cuts it short
SETTLE_S = 1.2  # a health report of every node (1 Hz) before and after the run
RUN_TIMEOUT_S = 600.0


@dataclass
class Figures:
    clock: str
    sim_s: float
    wall_s: float
    factor: float
    cpu_s: dict[str, float]  # per process, over the run
    health: dict[str, tuple[dict, dict]]  # per node: counters before, after


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure(loaded: LoadedScenario, clocking: Clocking, log_dir: Path) -> Figures:
    spec = stack_spec(loaded, clocking, log_dir)
    stack = Stack(spec)
    monitor: Observer | None = None
    try:
        stack.start()
        monitor = Observer(spec.bus(), name="lockstep_rate")
        monitor.wait_alive(SERVICES, ALIVE_TIMEOUT_S, check=stack.check_running)
        monitor.wait_for(lambda: set(SERVICES) <= set(monitor.health), ALIVE_TIMEOUT_S, "a health report of each")
        before = {name: dict(h.counters) for name, h in monitor.health.items()}
        cpu0 = {name: cpu_seconds(p.pid) for name, p in stack.processes.items()} | {"monitor": time.process_time()}
        started = time.monotonic()
        monitor.sim_control(keys.SIM_RESUME)
        status = monitor.wait_for(lambda: monitor.sim_status if monitor.sim_status and monitor.sim_status.end_reason
                                  else stack.check_running(), RUN_TIMEOUT_S, "the end of the run")
        wall = time.monotonic() - started
        cpu1 = {name: cpu_seconds(p.pid) for name, p in stack.processes.items()} | {"monitor": time.process_time()}
        seen: dict[str, NodeHealth] = dict(monitor.health)
        monitor.wait_for(lambda: all(monitor.health[n].wall_time > seen[n].wall_time for n in SERVICES),
                         SETTLE_S * 3, "a health report of each after the run")
        after = {name: dict(h.counters) for name, h in monitor.health.items()}
    finally:
        if monitor is not None:
            monitor.close()
        stack.stop()
    return Figures(status.clock, status.stamp, wall, status.realtime_factor or 0.0,
                   {n: cpu1[n] - cpu0[n] for n in cpu0}, {n: (before.get(n, {}), after[n]) for n in after})


def report(f: Figures, cycles: float) -> list[str]:
    lines = [f"{f.clock}: {f.sim_s:g} sim s in {f.wall_s:.2f} wall s: {f.factor:.2f} sim s per wall s"]
    sim_before, sim_after = f.health["sim"]
    barriers = sim_after.get("lockstep.barriers", 0) - sim_before.get("lockstep.barriers", 0)
    if barriers:
        per = {k: (sim_after.get(f"lockstep.{k}_ns", 0) - sim_before.get(f"lockstep.{k}_ns", 0)) / barriers / 1e3
               for k in ("physics", "sensing", "wait")}
        lines.append(f"  per cycle ({barriers} barriers, {f.wall_s / barriers * 1e6:.0f} us of wall time each): sim "
                     f"physics {per['physics']:.0f} us, sensing and sending {per['sensing']:.0f} us, waiting for "
                     f"the loop {per['wait']:.0f} us")
    total = sum(f.cpu_s.values()) / cycles * 1e6
    lines.append(f"  CPU per scan (us), every thread of each process; total {total:.0f}:")
    for name, seconds in sorted(f.cpu_s.items(), key=lambda item: -item[1]):
        handlers = ""
        if name in f.health:
            before, after = f.health[name]
            keys_ = [k[:-len(".handled")] for k in after if k.endswith(".handled")]
            means = {k: (after.get(f"{k}.handle_ns", 0) - before.get(f"{k}.handle_ns", 0))
                     / max(1, after[f"{k}.handled"] - before.get(f"{k}.handled", 0)) / 1e3 for k in keys_}
            handlers = "  handlers (us each): " + ", ".join(f"{k} {v:.0f}" for k, v in means.items())
        lines.append(f"    {name:14s} {seconds / cycles * 1e6:7.0f}{handlers}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = cli.base_parser("lockstep_rate", __doc__)
    parser.add_argument("file", type=Path, nargs="?", default=DEFAULT_SCENARIO, help="scenario file")
    parser.add_argument("--sim-seconds", type=float, default=SIM_SECONDS, help="sim time a run (default %(default)s)")
    parser.add_argument("--no-baseline", action="store_true", help="skip the real-time run")
    parser.add_argument("--log-dir", type=Path, default=Path("/tmp/lockstep_rate"), help="the processes' logs")
    args = parser.parse_args(argv)
    loaded = load_scenario(args.file)
    loaded.scenario = loaded.scenario.model_copy(update={"time_limit": args.sim_seconds, "end": None})
    cycles = args.sim_seconds * 40.0  # the LiDAR's 40 Hz
    print(f"{args.file.name}, {args.sim_seconds:g} sim s, the whole stack as separate processes", flush=True)
    lockstep = measure(loaded, Clocking(lockstep=True), args.log_dir / "lockstep")
    print("\n".join(report(lockstep, cycles)), flush=True)
    if not args.no_baseline:
        baseline = measure(loaded, Clocking(lockstep=False, time_scale=1.0), args.log_dir / "realtime")
        print("\n".join(report(baseline, cycles)))
        print(f"lockstep / real time: {baseline.wall_s / lockstep.wall_s:.2f}x the speed for the same sim time "
              f"(real-time factor {lockstep.factor:.2f} against {baseline.factor:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
