"""Per-scan cost of perception plus control, for both wall followers.

    python -m benchmarks.control [--scans N]

Replays the scans of one in-process pass of the U-course (1081 beams each,
1 cm noise) through each pipeline and prints the median and p99 time per
scan in microseconds, on one core:
  - seed: the seed's least-squares wall fit and its PD law (the baseline),
  - node: what the perception node computes per scan (the seed's fits, the
    robust side and front walls, the openings past their ends, the nearest
    returns, the local map's keyframes) and the pursuit controller, at the
    follower's cruising speed;
  - the same below the local map's max_speed, where perception also gives the
    free travel along the steering arcs (stops and slow manoeuvres);
  - the same at cruising speed with one scan per LiDAR period, as a node gets
    them: the caches have gone cold between two scans, which on a shared
    machine costs several times the back-to-back figure;
  - the same with the CPUs' wake-up latency held as the services hold it
    (host.yaml, runtime/host_tuning.py), where this process may.
"""
from __future__ import annotations

import time

import numpy as np

from benchmarks import cli
from racecar.evaluation.closed_loop import run_loop
from runtime import host_tuning
from runtime.params import CarParams, HostParams, LidarParams, PerceptionParams, WallFollowerParams, load
from schemas import Odometry, WallEstimate
from services.perception.estimate import Perception
from services.perception.features import fit_wall
from services.sim.courses import u_course
from services.wall_follower.controller import SeedPD
from services.wall_follower.pursuit import Pursuit

TARGET_MEDIAN_US, TARGET_P99_US = 150.0, 500.0  # issue 14: perception + pursuit per scan
IDLE_SCANS = 200  # scans timed one LiDAR period apart: 5 s at 40 Hz


def record_scans(count: int) -> tuple[np.ndarray, list[np.ndarray]]:
    course, follower = u_course(), load(WallFollowerParams)
    scans: list[np.ndarray] = []

    def keep(sim, _state):
        if len(scans) < count:
            r = sim.scan()
            scans.append(np.where(np.isfinite(r), r, np.nan))

    angles = None

    def grab(sim, state):
        nonlocal angles
        angles = sim.lidar.beam_angles
        keep(sim, state)

    run_loop(course.world(), course.starts["right"], follower, 60.0, end=course.ends["right"], on_scan=grab)
    return angles, scans


def timed(label: str, fn, scans: list[np.ndarray], baseline: float | None = None,
          idle_s: float = 0.0) -> tuple[float, float]:
    """Median and p99 of `fn` per scan, back to back or each call `idle_s` after the last."""
    for r in scans[:20]:
        fn(r)  # warm up (and compile)
    samples = []
    for r in scans:
        if idle_s:
            time.sleep(idle_s)  # the pause between two scans a node has, not a wait for anything
        start = time.perf_counter_ns()
        fn(r)
        samples.append((time.perf_counter_ns() - start) / 1000.0)
    median, p99 = float(np.median(samples)), float(np.percentile(samples, 99))
    ratio = f"  {median / baseline:5.1f}x the seed" if baseline else ""
    print(f"  {label:<52} median {median:8.1f} us   p99 {p99:8.1f} us{ratio}")
    return median, p99


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("control", __doc__, 1000, "scans replayed")
    args = parser.parse_args(argv)
    perception, follower, car = load(PerceptionParams), load(WallFollowerParams), load(CarParams)
    angles, scans = record_scans(args.scans)
    print(f"{len(scans)} scans of {len(angles)} beams from one pass of the U-course; one core")
    seed_pd = SeedPD(follower, car)
    t = [0.0]

    def seed_pipeline(r):
        t[0] += 0.025
        wall = fit_wall(angles, r, follower.side, perception)
        seed_pd.update(WallEstimate(stamp=t[0], **{"left" if follower.side > 0 else "right": wall}))

    def node_pipeline(speed: float):
        """What the perception node and the wall follower compute per scan, the car at `speed`."""
        perceiver, pursuit = Perception(perception, car, angles), Pursuit(follower, car)
        odometry = Odometry(stamp=0.0, speed=speed, steering_angle=0.0)

        def run(r):
            t[0] += 0.025
            pursuit.update(perceiver.update(t[0], r, odometry))
        return run

    base, _ = timed("seed: least-squares fit + PD", seed_pipeline, scans)
    median, p99 = timed(f"node: perception + pursuit at {follower.velocity:g} m/s", node_pipeline(follower.velocity),
                        scans, base)
    slow = perception.local_map.max_speed
    timed(f"node: the same below {slow:g} m/s (+ local map arcs)", node_pipeline(slow), scans, base)
    period = 1.0 / load(LidarParams).rate_hz
    timed(f"node: at {follower.velocity:g} m/s, a scan every {period * 1000:g} ms", node_pipeline(follower.velocity),
          scans[:IDLE_SCANS], idle_s=period)
    wake = host_tuning.hold(load(HostParams).cpu_wake_latency_us)  # as every service holds it while it runs
    try:
        if wake.held:
            timed(f"the same, CPU wake-up latency held at {wake.latency_us} us", node_pipeline(follower.velocity),
                  scans[:IDLE_SCANS], idle_s=period)
        else:
            print(f"  (the same with the CPU wake-up latency held: not run, {wake.reason})")
    finally:
        wake.release()
    print(f"perception + pursuit: median {median:.1f} us (target <= {TARGET_MEDIAN_US:g}), "
          f"p99 {p99:.1f} us (target <= {TARGET_P99_US:g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
