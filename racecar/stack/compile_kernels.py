"""Compile the stack's numba kernels into numba's cache ahead of the first run.

    python -m racecar.stack.compile_kernels

`docker build` runs it, so a container's first start loads the kernels
(about 0.2 s) instead of compiling them (about 10 s on 2 cores). Each service
also runs its own kernels once before it listens (perception's fits and local
map and path sweeps, the pursuit's path, the sim's ray caster on its first scan), so this only
moves that wait to where nobody is waiting for the car.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from runtime import swept
from runtime.params import CarParams, PerceptionParams, load
from services.perception import beams, kernels, local_map_kernels
from services.perception.estimate import warm_up as warm_up_perception
from services.sim import geometry, grid_raycast
from services.sim.geometry import cast_segments
from services.sim.grid import rasterize
from services.wall_follower import path_kernels
from services.wall_follower.path_kernels import warm_up as warm_up_pursuit

KERNEL_MODULES: tuple[ModuleType, ...] = (beams, kernels, local_map_kernels, geometry, grid_raycast, path_kernels,
                                          swept)
FIRST_RUN_NOTE = ("first run: compiling the numba kernels into numba's cache, once (10-40 s; "
                  "`python -m racecar.stack.compile_kernels` does it ahead)")

WARM_UP_WALL = np.array([[0.0, 0.0, 1.0, 0.0]])  # one wall 1 m long
WARM_UP_RESOLUTION_M = 0.05


def cached() -> bool:
    """Whether every kernel module has its compiled kernels in numba's cache (its __pycache__'s .nbi
    index files): not on a fresh clone, where the first run would sit silent while they compile."""
    def has_index(module: ModuleType) -> bool:
        source = Path(module.__file__ or "").resolve()
        # numba's cache: beside the source, or under NUMBA_CACHE_DIR in <its folder's name>_<a hash of its path>
        user_dir = os.environ.get("NUMBA_CACHE_DIR")
        pattern = f"{source.parent.name}_*/{source.stem}.*.nbi" if user_dir else f"{source.stem}.*.nbi"
        return any(Path(user_dir or source.parent / "__pycache__").glob(pattern))
    return all(has_index(module) for module in KERNEL_MODULES)


def ensure_compiled(tool: str) -> None:
    """Compile the kernels here, saying so on stderr, if they are not cached: the services then load
    them in a fraction of a second instead of compiling them, each, while the terminal shows nothing."""
    if not cached():
        print(f"{tool}: {FIRST_RUN_NOTE}", file=sys.stderr, flush=True)
        compile_all()


def compile_all() -> None:
    warm_up_perception(load(PerceptionParams), load(CarParams))
    warm_up_pursuit()
    rasterize(WARM_UP_WALL, WARM_UP_RESOLUTION_M).cast((0.5, 0.5), np.array([-1.0, 1.0]), 1.0)
    cast_segments((0.5, 0.5), np.array([-1.0, 1.0]), WARM_UP_WALL)  # a built-in course's walls


def main() -> int:
    start = time.monotonic()
    compile_all()
    print(f"numba kernels ready in {time.monotonic() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
