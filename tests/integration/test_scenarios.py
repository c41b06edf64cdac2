"""`racecar scenario` end to end, and the sim's control queryables over Zenoh."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from racecar.evaluation.observer import Observer
from racecar.stack.launch import Stack, StackSpec
from runtime import keys
from schemas import Obstacle, ObstacleId, Pose2D

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 30.0
RUN_TIMEOUT_S = 240.0


def racecar(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "racecar.cli", *args], capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, cwd=ROOT)


def test_scenario_on_a_builtin_course_prints_its_metrics_as_json():
    # In lockstep, the default: the machine's load cannot make a command late nor the run differ.
    result = racecar("scenario", str(ROOT / "scenarios/u_course_right.yaml"), "--json")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    print(f"\n{metrics}")
    assert set(metrics) == {"reached_end", "collided", "time_s", "distance_m", "mean_abs_error_m", "max_abs_error_m",
                            "mit_loss_m", "min_obstacle_clearance_m", "stopped", "realtime_factor", "late_commands",
                            "safety_stops", "scans", "clock", "trajectory_hash"}
    assert metrics["clock"] == "lockstep" and len(metrics["trajectory_hash"]) == 64
    assert metrics["reached_end"] and not metrics["collided"]
    assert metrics["mean_abs_error_m"] < 0.1 and metrics["mit_loss_m"] < 0.1
    assert metrics["min_obstacle_clearance_m"] is None
    assert metrics["realtime_factor"] > 0 and metrics["late_commands"] == 0
    assert metrics["safety_stops"] == 0  # no false stops on the U-course


def write_corridor_map(folder: Path, resolution: float = 0.05) -> None:
    """A ROS map_server map: a 20 m x 3 m corridor drawn as black walls on white,
    origin (-2, -1) so the map frame is offset from the image."""
    cols, rows = int(20 / resolution), int(3 / resolution)
    image = np.full((rows, cols), 254, dtype=np.uint8)
    image[:2, :] = image[-2:, :] = 0  # top and bottom walls (image row 0 is the top)
    image[:, :2] = image[:, -2:] = 0  # end walls
    Image.fromarray(image).save(folder / "corridor.pgm")
    (folder / "corridor.yaml").write_text(
        f"image: corridor.pgm\nresolution: {resolution}\norigin: [-2.0, -1.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def test_scenario_on_a_map_file_follows_the_wall_to_the_end(tmp_path):
    maps = tmp_path / "maps"
    maps.mkdir()
    write_corridor_map(maps)
    # Walls at y = -0.9 and y = 1.9 in the map frame (the inner faces of the 2-cell walls).
    scenario = tmp_path / "corridor_run.yaml"
    scenario.write_text("map: maps/corridor.yaml\nstart: {x: 0.0, y: 0.1, yaw: 0.0}\n"
                        "follower: {side: -1, velocity: 1.5, desired_distance: 1.0}\n"
                        "end: {x: 14.0, y: 0.1, radius: 1.0}\ntime_limit: 30\nseed: 3\n")
    result = racecar("scenario", str(scenario), "--json")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    print(f"\n{metrics}")
    assert metrics["reached_end"] and not metrics["collided"]
    assert metrics["distance_m"] > 13.0
    assert metrics["mean_abs_error_m"] < 0.1  # includes the 1-cell quantisation of the grid walls


def test_invalid_scenario_gets_one_clear_error_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: builtin:u_course\nstart: {x: 1.5, y: 1.0}\nfollower: {side: 3}\ntime_limit: 10\n")
    result = racecar("scenario", str(bad))
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "bad.yaml: follower.side" in lines[0], result.stderr


def test_sim_control_queryables_place_the_car_manage_obstacles_and_refuse_bad_requests(tmp_path):
    stack = Stack(StackSpec(services=("sim",), log_dir=tmp_path, args={"sim": ["--paused"]})).start()
    try:
        with Observer(stack.spec.bus()) as mon:
            mon.wait_alive(("sim",), TIMEOUT_S)
            reply = mon.sim_control(keys.SIM_RESET, Pose2D(x=5.0, y=1.2, yaw=0.1))
            assert reply.ok, reply.message
            mon.wait_for(lambda: mon.states and mon.states[-1].x == 5.0 and mon.states[-1].yaw == 0.1,
                         TIMEOUT_S, "the car at the reset pose")
            refused = mon.sim_control(keys.SIM_RESET, Pose2D(x=0.0, y=0.0, yaw=0.0))
            assert not refused.ok and "overlaps" in refused.message

            added = mon.sim_control(keys.SIM_OBSTACLE_ADD, Obstacle(x=8.0, y=1.0, radius=0.15))
            assert added.ok and added.obstacle_id is not None
            mon.wait_for(lambda: mon.sim_status and any(o.id == added.obstacle_id for o in mon.sim_status.obstacles),
                         TIMEOUT_S, "the obstacle in sim/status")
            assert mon.sim_control(keys.SIM_OBSTACLE_REMOVE, ObstacleId(id=added.obstacle_id)).ok
            missing = mon.sim_control(keys.SIM_OBSTACLE_REMOVE, ObstacleId(id=999))
            assert not missing.ok and "no obstacle with id 999" in missing.message

            garbage = None
            for r in mon.node.session.get(keys.SIM_OBSTACLE_ADD, payload=b'{"x": 1}', timeout=5.0):
                garbage = json.loads(r.ok.payload.to_bytes())
            assert garbage is not None and not garbage["ok"] and "invalid Obstacle" in garbage["message"]

            assert mon.sim_control(keys.SIM_RESUME).ok
            mon.wait_for(lambda: mon.states[-1].stamp > 0.5, TIMEOUT_S, "sim time to advance")
            paused = mon.sim_control(keys.SIM_PAUSE)
            assert paused.ok and paused.paused
            frozen = mon.wait_for(lambda: mon.states[-1] if mon.states[-1].paused else None, TIMEOUT_S,
                                  "a paused state")
            again = mon.sim_control(keys.SIM_PAUSE)
            assert again.stamp == frozen.stamp and again.message == "already paused"
    finally:
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), codes
