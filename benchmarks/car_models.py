"""What the single-track car costs against the kinematic one, in the same run: the sim's physics
alone (services/sim/simulator.py Simulator.step at sim.yaml's 200 Hz), on the U-course, the car
weaving at 3 m/s (steering a sine of the limit's half, 1 Hz), no scans.

    python -m benchmarks.car_models [--sim-seconds 60]

Prints, per model, microseconds of CPU per physics step and the physics' own real-time factor (sim
seconds per CPU second), and their ratio: the single-track model's cost as a multiple of the
kinematic one's. A CPU figure of this machine (it varies with load); the trajectories are exact.
"""
from __future__ import annotations

import math
import time

from benchmarks import cli
from runtime.params import CarParams, LidarParams, SimParams, load
from services.sim.courses import u_course
from services.sim.simulator import Simulator

SIM_SECONDS = 60.0
SPEED_M_S = 3.0
WEAVE_HZ = 1.0  # a slalom's pace: the single-track model's slip and yaw rate in play all along
HELD_S = 1e9  # one command held for the whole run: the watchdog has tests of its own


def run(model: str, seconds: float) -> tuple[float, int, float]:
    """(CPU seconds, steps, slip angle reached) of `seconds` of sim time with the car `model`."""
    course = u_course()
    car = load(CarParams).model_copy(update={"model": model, "command_timeout": HELD_S})
    sim = Simulator(course.world(), car, load(LidarParams), course.starts["right"])
    dt = load(SimParams).physics_dt
    steps = round(seconds / dt)
    peak_slip = 0.0
    started = time.process_time()
    for n in range(steps):
        if n % 5 == 0:  # a new command every 25 ms, as the follower sends them
            steering = 0.5 * car.max_steering_angle * math.sin(2 * math.pi * WEAVE_HZ * n * dt)
            sim.set_command(SPEED_M_S, steering)
        sim.step(dt)
        if sim.truth.collided:
            sim.reset(course.starts["right"])
        peak_slip = max(peak_slip, abs(sim.truth.slip_angle))
    return time.process_time() - started, steps, peak_slip


def main(argv: list[str] | None = None) -> int:
    parser = cli.base_parser("car_models", __doc__)
    parser.add_argument("--sim-seconds", type=float, default=SIM_SECONDS, help="sim time a model (default %(default)s)")
    args = parser.parse_args(argv)
    figures = {model: run(model, args.sim_seconds) for model in ("kinematic", "single_track")}
    for model, (cpu, steps, slip) in figures.items():
        print(f"{model:12s} {cpu / steps * 1e6:6.1f} us of CPU per physics step, physics alone at "
              f"{args.sim_seconds / cpu:6.0f}x real time, peak slip angle {math.degrees(slip):.2f} deg")
    ratio = figures["single_track"][0] / figures["kinematic"][0]
    print(f"single_track / kinematic: {ratio:.2f}x the CPU per step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
