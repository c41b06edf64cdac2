"""Generated floors (racecar/evaluation/floors.py): valid map_server maps with the
features the issue names, the same for the same seed, and scenarios that load."""
from __future__ import annotations

import numpy as np

from racecar.evaluation.floors import FREE, OCCUPIED, UNKNOWN, generate, write
from racecar.evaluation.scenario import load_scenario
from runtime.params import CarParams, LidarParams, load
from services.sim.geometry import Pose
from services.sim.maps import load_map
from services.sim.simulator import Simulator


def test_the_same_seed_gives_the_same_floor_and_another_seed_another():
    assert np.array_equal(generate(3).pixels, generate(3).pixels)
    assert not np.array_equal(generate(3).pixels, generate(4).pixels)


def test_a_floor_has_free_space_walls_and_unknown_and_a_negative_origin():
    floor = generate(1)
    values = set(np.unique(floor.pixels).tolist())
    assert values == {FREE, UNKNOWN, OCCUPIED}
    assert floor.origin[0] < 0 and floor.origin[1] < 0


def test_its_scenarios_load_and_their_starts_are_clear(tmp_path):
    for scenario_file in write(generate(2), tmp_path, "floor_2"):
        loaded = load_scenario(scenario_file)
        assert loaded.scenario.lidar == "realistic"
        world = load_map(loaded.map_spec).world()
        s = loaded.scenario.start
        Simulator(world, load(CarParams), load(LidarParams), Pose(s.x, s.y, s.yaw))  # raises if the car overlaps
