"""Start-up through the `racecar` command: poses left of or below a map's
origin (negative numbers) reach the sim, and a service that dies while
starting is named, with the end of its log, and the command fails."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT_S = 120.0
FAST_S = 15.0  # a refusal's bound: the interpreter, imports and a map's first load, not a run (it was 33-40 s)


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
    result = racecar("up", "--sim-duration", "1", "--map", "builtin:straight_wall", "--start=-3,1,0", "--port", "0")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1])["distance_m"] > 0.1


def test_a_service_that_dies_at_start_is_named_with_its_log():
    result = racecar("up", "--sim-duration", "1", "--threshold=-1", "--port", "0")  # safety refuses it
    assert result.returncode != 0
    assert "safety exited with code 2" in result.stderr
    assert "threshold" in result.stderr  # the last lines of its log


def one_line_refusal(result: subprocess.CompletedProcess, code: int, *reasons: str) -> str:
    """The command refused with `code`, its reason in one line of stderr (log chatter aside), no traceback."""
    lines = [line for line in result.stderr.splitlines() if line.startswith("racecar")]
    assert result.returncode == code, result.stderr
    assert len(lines) == 1 and all(r in lines[0] for r in reasons), result.stderr
    assert "Traceback" not in result.stderr and ".rs:" not in result.stderr
    return lines[0]


def test_a_start_inside_a_wall_is_refused_before_anything_starts(tmp_path):
    started = time.monotonic()
    one_line_refusal(racecar("up", "--sim-duration", "1", "--start=0,0,0", "--port", "0", "--log-dir", str(tmp_path)),
                     2, "overlaps the map")  # the demo loop's corner
    assert not list(tmp_path.glob("*.log")), "nothing should have been spawned"
    scenario = tmp_path / "in_the_wall.yaml"
    scenario.write_text("map: builtin:u_course\nstart: {x: 0.0, y: 0.0, yaw: 0.0}\ntime_limit: 10\n")
    one_line_refusal(racecar("scenario", str(scenario)), 2, "in_the_wall.yaml: pose (0, 0, 0) overlaps the map")
    assert time.monotonic() - started < FAST_S * 2


def test_a_start_outside_the_map_walls_is_refused_like_one_inside_a_wall(tmp_path):
    """Levine's grey background is free by its own thresholds (as map_server reads them), but a car put
    there sees nothing: its run used to last its whole time limit and end with no error measured."""
    scenario = tmp_path / "outside.yaml"
    scenario.write_text(f"map: {ROOT / 'maps' / 'levine.yaml'}\nstart: {{x: -40.0, y: -40.0, yaw: 0.0}}\n"
                        "time_limit: 40\n")
    started = time.monotonic()
    one_line_refusal(racecar("scenario", str(scenario), "--json"), 2,
                     "pose (-40, -40, 0) sees no wall within the LiDAR's 10 m: it is outside the map's walls")
    assert time.monotonic() - started < FAST_S


def test_a_port_in_use_is_refused_before_anything_starts(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        started = time.monotonic()
        result = racecar("up", "--sim-duration", "1", "--port", str(port), "--log-dir", str(tmp_path))
        elapsed = time.monotonic() - started
    one_line_refusal(result, 2, f"port {port} is in use already", "--port 0")
    assert elapsed < FAST_S and not list(tmp_path.glob("*.log"))


def test_up_prints_the_address_it_listens_on(tmp_path):
    """`--listen tcp/0.0.0.0:P` used to be printed as `router on tcp/127.0.0.1:P`."""
    credentials = tmp_path / "credentials"
    assert racecar("credentials", "init", str(credentials)).returncode == 0
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    result = racecar("up", "--sim-duration", "0.5", f"--listen=tcp/0.0.0.0:{port}", f"--credentials={credentials}")
    assert result.returncode == 0, result.stderr
    assert f"racecar: router listening on tcp/0.0.0.0:{port}, logs in " in result.stderr


def test_a_tool_with_no_router_says_nothing_listens_in_one_line():
    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    started = time.monotonic()
    result = racecar("param", "get", "safety", f"--connect=tcp/127.0.0.1:{port}", "--open-timeout=2")
    assert time.monotonic() - started < FAST_S
    one_line_refusal(result, 1, f"cannot reach a Zenoh router at tcp/127.0.0.1:{port} within 2 s: nothing is "
                                "listening there")
