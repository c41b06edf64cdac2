"""Compile the stack's numba kernels into numba's cache ahead of the first run.

    python -m racecar.compile_kernels

`docker build` runs it, so a container's first start loads the kernels
(about 0.2 s) instead of compiling them (about 10 s on 2 cores). Each service
also runs its own kernels once before it listens (perception's fits and local
map, the pursuit's path, the sim's ray caster on its first scan), so this only
moves that wait to where nobody is waiting for the car.
"""
from __future__ import annotations

import time

import numpy as np

from runtime.params import CarParams, PerceptionParams, load
from services.perception.estimate import warm_up as warm_up_perception
from services.sim.geometry import cast_segments
from services.sim.grid import rasterize
from services.wall_follower.path_kernels import warm_up as warm_up_pursuit

WARM_UP_WALL = np.array([[0.0, 0.0, 1.0, 0.0]])  # one wall 1 m long
WARM_UP_RESOLUTION_M = 0.05


def main() -> int:
    start = time.monotonic()
    warm_up_perception(load(PerceptionParams), load(CarParams))
    warm_up_pursuit()
    rasterize(WARM_UP_WALL, WARM_UP_RESOLUTION_M).cast((0.5, 0.5), np.array([-1.0, 1.0]), 1.0)
    cast_segments((0.5, 0.5), np.array([-1.0, 1.0]), WARM_UP_WALL)  # a built-in course's walls
    print(f"numba kernels ready in {time.monotonic() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
