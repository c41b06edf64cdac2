"""What several cars cost: the shared sim's scan rate with 1, 2 and 4 cars, and each car's scan to
`drive/out` latency with four cars on the bus beside one car's, in the same run.

    python -m benchmarks.fleet_cost [--sim-seconds 10] [--latency-seconds 10] [--json]

The fleet is scenarios/fleet_loop_four.yaml's (four cars on the loop, a quarter lap apart) or its
first N cars, through the real stack (racecar/fleet/runner.py: one router, one sim, each car's four
services under its name):
  - throughput, lockstep: the sim waits for every car's control loop after each scan, so its rate
    is what the machine's cores give the whole fleet; scans per wall second in all and per car, and
    the real-time factor (sim seconds per wall second), for 1, 2 and 4 cars, each over the same sim
    time. A car needs its LiDAR's 40 scans per sim second: below a real-time factor of 1 the fleet
    could not drive on this machine's clock.
  - latency, real time: the sim on the wall clock, as on a car; benchmarks.pipeline's probe on the
    router (this process, scheduled as the router is), one per car under its name, notes each car's
    keys as they arrive. A drive command carries the stamp of the scan it answers (perception stamps its estimate
    with the scan's, the follower its command with the estimate's, the mux forwards it), so a scan's
    latency is the first `drive/out` with its stamp less the scan's arrival. Per car: the scans per
    second the probe heard (the LiDAR's rate, if the fleet keeps up), the share answered, and the
    latency's percentiles; beside them the mean time a scan's answer spends inside the chain's nodes
    (their own timing counters: decode, inbox wait, compute, encode, put), which does not depend on
    when the probe is let onto a core. One car first, then four, in the same run.

Real time is the machine's: its figures vary from run to run (the lockstep throughput is the sim
rate of a deterministic run, but its wall time is the machine's too).
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import cli
from benchmarks.pipeline import NAV_CHAIN, Probe, Timeline, node_stages, percentiles, stack_stamp
from racecar.evaluation.runner import Clocking
from racecar.fleet.runner import RunningFleet, fleet_stacks, run_fleet
from racecar.fleet.scenario import LoadedFleet, load_fleet
from runtime import keys
from runtime.bus import Node
from runtime.host_tuning import set_scheduling
from runtime.params import HostParams, load
from schemas import NodeHealth

ROOT = Path(__file__).resolve().parents[1]
FLEET_FILE = ROOT / "scenarios" / "fleet_loop_four.yaml"
SIZES = (1, 2, 4)
LATENCY_SIZES = (1, 4)
WARM_UP_S = 3.0  # real time: every car up to speed, the pursuit's state settled, before counting


def throughput(loaded: LoadedFleet, n: int, sim_s: float) -> dict:
    record = run_fleet(loaded.first(n, sim_s), Clocking(lockstep=True))
    cars = record.metrics["cars"].values()
    rtf = min(c["realtime_factor"] for c in cars)  # one sim: every car's status says the same
    scans = sum(c["scans"] for c in cars)
    wall = sim_s / rtf
    return {"cars": n, "sim_s": sim_s, "wall_s": round(wall, 2), "realtime_factor": rtf,
            "scans_per_s": round(scans / wall, 1), "scans_per_s_per_car": round(scans / wall / n, 1),
            "collisions": sum(c["collided"] for c in cars), "contacts": len(record.metrics["contacts"])}


def per_car(timelines: dict[str, Timeline], seconds: float) -> dict[str, dict]:
    """Per car: the scans per second the probe heard, the share answered on drive/out, the latency's
    percentiles."""
    out = {}
    for car, timeline in timelines.items():
        answered, scans = timeline.answered(keys.SCAN, keys.DRIVE_OUT)
        out[car] = {"scans_per_s": round(scans / seconds, 1), "answered": round(answered / scans, 3) if scans else 0.0,
                    **percentiles(timeline.latencies_ms(keys.SCAN, keys.DRIVE_OUT))}
    return out


def in_node_ms(health: dict[str, NodeHealth]) -> float:
    """Mean ms a scan's answer spends inside the chain's nodes (decode, inbox wait, compute, encode and
    put at each hop of perception, wall follower and mux; their own timing counters, runtime/bus/):
    what the transport adds is not in it."""
    counters = {service: h.counters for service, h in health.items()}
    return round(sum(v for hop in NAV_CHAIN[1:] for v in node_stages(counters, hop).values() if np.isfinite(v))
                 / 1000.0, 2)


def latency(loaded: LoadedFleet, n: int, seconds: float) -> dict:
    fleet_file = loaded.first(n, seconds)
    log_dir = Path(tempfile.mkdtemp(prefix="racecar-fleet-cost-"))
    fleet = RunningFleet(fleet_file, fleet_stacks(fleet_file, Clocking(lockstep=False), log_dir, end=False),
                         "fleet_cost")
    node = None
    probes: dict[str, Probe] = {}
    try:
        fleet.start()
        # The probe's arrival times are the measure: its Zenoh threads are scheduled as the router's, or
        # the services' SCHED_FIFO threads would hold them off a busy core until the chain had answered
        # (a scan heard only with its own drive command). Set after the fleet started (its processes
        # would inherit it) and before the probe's session starts its threads; undone for the next run.
        refused = set_scheduling(load(HostParams).realtime_priority.get("router"))
        if refused is not None:
            print(f"probe: normal scheduling ({refused}): its latencies include its wait for a core", file=sys.stderr)
        node = Node("fleet_cost_probe", fleet.stacks[0].spec.bus(), health=False)
        probes = {c.name: Probe(node, f"{c.name}/") for c in fleet_file.cars}
        time.sleep(WARM_UP_S)  # real time: the wall clock is the run's, not a stand-in for a condition
        for probe in probes.values():
            probe.recording = True
        time.sleep(seconds)
        timelines = {car: Timeline() for car in probes}
        for car, probe in probes.items():
            probe.recording = False
            timelines[car].add(probe.take(), stack_stamp)
        dead = fleet.dead()
        if dead:
            raise RuntimeError(f"processes exited during the run: {dead} (logs in {log_dir})")
        cars = per_car(timelines, seconds)
        for name, monitor in fleet.cars.items():
            cars[name]["in_node_ms"] = in_node_ms(monitor.health)
    finally:
        for probe in probes.values():
            probe.close()
        if node is not None:
            node.close()
        set_scheduling(None)
        unclean = fleet.stop()
    if unclean:
        raise RuntimeError(f"processes did not exit cleanly: {unclean} (logs in {log_dir})")
    return {"cars": n, "seconds": seconds, "per_car": cars}


def main() -> int:
    parser = cli.base_parser("fleet_cost", __doc__)
    parser.add_argument("--sim-seconds", type=float, default=10.0, help="lockstep: sim time per fleet size")
    parser.add_argument("--latency-seconds", type=float, default=10.0, help="real time: wall time measured per size")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of the tables")
    args = parser.parse_args()
    loaded = load_fleet(FLEET_FILE)
    rates = [throughput(loaded, n, args.sim_seconds) for n in SIZES]
    delays = [latency(loaded, n, args.latency_seconds) for n in LATENCY_SIZES]
    if args.json:
        print(json.dumps({"throughput": rates, "latency": delays}))
        return 0
    one = rates[0]["scans_per_s"]
    print(f"lockstep, {FLEET_FILE.name}'s first N cars, {args.sim_seconds:g} sim s each")
    print(f"{'cars':>4} {'wall s':>7} {'rtf':>6} {'scans/s':>8} {'per car':>8} {'vs 1 car':>8} {'contacts':>8}")
    for r in rates:
        print(f"{r['cars']:>4} {r['wall_s']:>7.1f} {r['realtime_factor']:>6.2f} {r['scans_per_s']:>8.1f} "
              f"{r['scans_per_s_per_car']:>8.1f} {r['scans_per_s'] / one:>8.2f} {r['contacts']:>8}")
    print(f"\nreal time, scan -> drive/out at a probe on the router, {args.latency_seconds:g} s per size "
          f"(the machine's figures)")
    print(f"{'cars':>4} {'car':>5} {'scans/s':>8} {'answered':>8} {'p50 ms':>7} {'p90 ms':>7} {'p99 ms':>7} "
          f"{'in nodes':>8}")
    for d in delays:
        for car, f in d["per_car"].items():
            print(f"{d['cars']:>4} {car:>5} {f['scans_per_s']:>8.1f} {f['answered']:>8.3f} "
                  f"{f['p50']:>7.1f} {f['p90']:>7.1f} {f['p99']:>7.1f} {f['in_node_ms']:>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
