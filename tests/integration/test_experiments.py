"""The seed's experiments through the CLI, on a reduced set of speeds (the
full tables are run by hand; their figures are in the closing notes)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT_S = 300.0


def test_table1_reproduces_the_protocol_and_the_new_controller_meets_its_targets(tmp_path):
    out = tmp_path / "table1"
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "experiment", "table1", "--velocities", "1.5",
                             "--json", "--out", str(out)],
                            capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    print(f"\n{rows}")
    assert [(r["controller"], r["velocity"]) for r in rows] == [("seed", 1.5), ("pursuit", 1.5)]
    for r in rows:
        assert set(r) == {"controller", "velocity", "max_error_m", "min_error_m", "avg_error_m", "mean_abs_error_m",
                          "rms_error_m", "settle_time_s", "collided", "clock", "estimated_max_error_m",
                          "estimated_min_error_m", "estimated_avg_error_m", "car_model", "time_to_end_s",
                          "mean_speed_mps"}
        assert r["clock"] == "lockstep" and r["car_model"] == "single_track"  # the packaged car
        # The pass's time and speed: the end zone reached within the time limit (26 m at 1.5 m/s, and
        # 15 s), at a mean speed up to the cruise speed.
        assert 0.0 < r["time_to_end_s"] < 26.0 / 1.5 + 15.0
        assert 0.5 * 1.5 < r["mean_speed_mps"] <= 1.5 + 1e-6
        # As the seed measured: the desired distance minus the follower's own estimate, beside the truth.
        assert 0.0 <= r["estimated_min_error_m"] <= r["estimated_max_error_m"] < 1.0
        assert r["estimated_max_error_m"] != r["max_error_m"]  # a measure of its own, not the truth again
        assert not r["collided"]
    pursuit = rows[1]
    assert pursuit["mean_abs_error_m"] <= 0.05 and pursuit["max_error_m"] <= 0.25
    assert pursuit["max_error_m"] < rows[0]["max_error_m"], "the new controller should beat the seed's worst error"
    for name in ("table1.csv", "table1.md", "fig4_v1.50.png", "fig5_v1.50.png"):
        assert (out / name).stat().st_size > 0, name
    assert "0.52 / 0 / -0.032" in (out / "table1.md").read_text()  # the seed's own row beside ours
    assert "Clock: lockstep" in (out / "table1.md").read_text()


def test_table2_the_seed_threshold_crashes_where_the_report_did_and_the_predictive_stop_never_does(tmp_path):
    out = tmp_path / "table2"
    # The clean sensor (with the realistic one, the predictive stop's figures are docs/experiments/results.md's).
    # 1.5 m/s, where the real car crashed with every T up to 0.9 m and stopped with 1.0: at 1.25 m/s the seed's
    # T = 0.4 is a hair's breadth either way here (crashed, or 4 mm short), as quick as the stack answers.
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "experiment", "table2", "--seed-velocities", "1.5",
                             "--thresholds", "0.4", "1.0", "--velocities", "3.0", "--json",
                             "--lidar-params", "packaged", "--out", str(out)], capture_output=True, text=True,
                            timeout=RUN_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    print(f"\n{rows}")
    assert all(set(r) == {"controller", "velocity", "threshold", "obstacle", "crashed", "stopped_distance_m", "clock"}
               for r in rows)
    seed = {r["threshold"]: r for r in rows if r["controller"] == "seed"}
    assert seed[0.4]["crashed"] and seed[0.4]["stopped_distance_m"] is None  # as on the real car (Table 2)
    assert not seed[1.0]["crashed"] and seed[1.0]["stopped_distance_m"] > 0  # likewise
    new = [r for r in rows if r["controller"] == "predictive"]
    assert {r["obstacle"] for r in new} == {"ahead", "offset", "enters at 1 m", "enters at 2 m"}
    for r in new:
        assert r["threshold"] is None and not r["crashed"], r
        assert 0.2 <= r["stopped_distance_m"] <= 0.4, r  # the target: 0.3 +- 0.1 m from the bumper
    for name in ("table2.csv", "table2.md", "stopped_distance.png"):
        assert (out / name).stat().st_size > 0, name


def test_buildings_subset_never_collides_never_stuck_and_turns_round_at_the_dead_end(tmp_path):
    """Part of `racecar experiment buildings` (realistic LiDAR, the whole stack): the dead end on
    both walls at 2 m/s, in, a multi-point turn at the closed end, and back out of the mouth. (The
    laps of the loop, 45 s each, are left to the experiment itself, to keep pytest under 10
    minutes; the loop is driven in the access, remote and web view tests.)"""
    out = tmp_path / "buildings"
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "experiment", "buildings", "--maps", "dead_end",
                             "--velocities", "2", "--controllers", "pursuit", "--json",
                             "--out", str(out)], capture_output=True, text=True, timeout=2 * RUN_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    print(f"\n{rows}")
    assert [r["route"] for r in rows] == ["dead_end right", "dead_end left"]
    for r in rows:
        assert not r["collided"] and r["stuck_s"] == 0.0, r
        assert r["mean_abs_error_m"] <= 0.08, r  # the target at 1-2 m/s
        assert r["reached_end"], r  # in, turned round, back out of the mouth
    for name in ("buildings.csv", "buildings.md", "path_dead_end_right.png", "path_dead_end_left.png"):
        assert (out / name).stat().st_size > 0, name
