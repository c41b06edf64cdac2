"""Per-scan cost of perception plus control, for both wall followers.

    python -m benchmarks.control [--scans N]

Replays the scans of one in-process pass of the U-course (1081 beams each,
1 cm noise) through each pipeline and prints the median and p99 time per
scan in microseconds, on one core:
  - seed: the seed's least-squares wall fit and its PD law (the baseline),
  - pursuit: the robust fits (both sides and the wall ahead), the free lane
    ahead, and the pursuit controller,
  - node: what the perception node computes per scan (both of the above fits)
    plus each controller.
"""
from __future__ import annotations

import time

import numpy as np

from benchmarks import cli
from racecar.closed_loop import run_loop
from runtime.params import CarParams, PerceptionParams, WallFollowerParams, load
from runtime.scan_geometry import free_ahead
from schemas import WallEstimate
from services.perception.estimate import estimate, feature
from services.perception.robust_fit import fit_front, fit_side
from services.perception.wall_fit import fit_wall
from services.sim.courses import u_course
from services.wall_follower.controller import SeedPD
from services.wall_follower.pursuit import Pursuit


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


def timed(label: str, fn, scans: list[np.ndarray], baseline: float | None = None) -> float:
    for r in scans[:20]:
        fn(r)  # warm up
    samples = []
    for r in scans:
        start = time.perf_counter_ns()
        fn(r)
        samples.append((time.perf_counter_ns() - start) / 1000.0)
    median, p99 = float(np.median(samples)), float(np.percentile(samples, 99))
    ratio = f"  {median / baseline:5.1f}x the seed" if baseline else ""
    print(f"  {label:<44} median {median:8.1f} us   p99 {p99:8.1f} us{ratio}")
    return median


def main(argv: list[str] | None = None) -> int:
    parser = cli.parser("control", __doc__, 1000, "scans replayed")
    args = parser.parse_args(argv)
    perception, follower, car = load(PerceptionParams), load(WallFollowerParams), load(CarParams)
    angles, scans = record_scans(args.scans)
    print(f"{len(scans)} scans of {len(angles)} beams from one pass of the U-course; one core")
    seed_pd = SeedPD(follower, car)
    pursuit = Pursuit(follower, car)
    t = [0.0]

    def seed_pipeline(r):
        t[0] += 0.025
        wall = fit_wall(angles, r, follower.side, perception)
        seed_pd.update(WallEstimate(stamp=t[0], **{"left" if follower.side > 0 else "right": wall}))

    def pursuit_pipeline(r):
        t[0] += 0.025
        pursuit.update(WallEstimate(
            stamp=t[0], left_robust=feature(fit_side(angles, r, 1, perception)),
            right_robust=feature(fit_side(angles, r, -1, perception)), front=feature(fit_front(angles, r, perception)),
            free_ahead=free_ahead(angles, r, perception.free_ahead_half_width)))

    def node_seed(r):
        t[0] += 0.025
        seed_pd.update(estimate(t[0], angles, r, perception))

    def node_pursuit(r):
        t[0] += 0.025
        pursuit.update(estimate(t[0], angles, r, perception))

    base = timed("seed: least-squares fit + PD", seed_pipeline, scans)
    timed("pursuit: robust fits + free lane + pursuit", pursuit_pipeline, scans, base)
    timed("node: perception estimate + seed PD", node_seed, scans, base)
    timed("node: perception estimate + pursuit", node_pursuit, scans, base)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
