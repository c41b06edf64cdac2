"""Start-up through the `racecar` command: poses left of or below a map's
origin (negative numbers) reach the sim, and a service that dies while
starting is named, with the end of its log, and the command fails."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT_S = 120.0


def racecar(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "racecar.cli", *argv], capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, cwd=ROOT)


def test_a_scenario_with_negative_coordinates_runs_to_its_end(tmp_path):
    scenario = tmp_path / "negative.yaml"
    scenario.write_text("map: builtin:straight_wall\n"
                        "start: {x: -4.0, y: 1.0, yaw: 0.0}\n"
                        "obstacles: [{x: -2.0, y: 3.0, radius: 0.15}]\n"
                        "end: {x: -1.0, y: 1.0, radius: 0.5}\n"
                        "time_limit: 10\n")
    result = racecar("scenario", str(scenario), "--json")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    assert metrics["reached_end"] and not metrics["collided"]
    assert metrics["min_obstacle_clearance_m"] is not None  # the obstacle at negative x is in the world


def test_up_takes_a_negative_start_pose():
    result = racecar("up", "--duration", "1", "--map", "builtin:straight_wall", "--start=-3,1,0", "--port", "0")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1])["distance_m"] > 0.1


def test_a_service_that_dies_at_start_is_named_with_its_log():
    result = racecar("up", "--duration", "1", "--start=0,0,0", "--port", "0")  # overlaps the demo loop's corner
    assert result.returncode != 0
    assert "sim exited with code 2" in result.stderr
    assert "overlaps the map" in result.stderr  # the last lines of its log
