"""A real building: UPenn Levine Hall (maps/levine.yaml, a SLAM map with its
origin at (-51.2, -51.2)) through the whole stack, with the clean LiDAR and
with the realistic one (mixed pixels, lost returns, scan latency)."""
from __future__ import annotations

from pathlib import Path

import pytest

from racecar.evaluation.runner import run_scenario
from racecar.evaluation.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.mark.parametrize("name", ["levine_inner_wall.yaml", "levine_inner_wall_realistic.yaml"])
def test_levine_hall_corridor_and_corner_reach_the_end_zone(tmp_path, name):
    loaded = load_scenario(SCENARIOS / name)
    assert loaded.scenario.start.x < 0 and loaded.scenario.start.y < 0  # left of and below the map's origin
    metrics = run_scenario(loaded, log_dir=tmp_path).metrics
    print(f"\n{name}: {metrics}")
    assert metrics["reached_end"] and not metrics["collided"]
    # The corridor is 1.8 m wide, so the follower centres (0.9 m from each wall) instead of keeping 1.0 m.
    assert metrics["max_abs_error_m"] < 0.3
