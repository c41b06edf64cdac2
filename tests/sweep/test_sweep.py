"""`racecar sweep` for real: an embedded Ray on this machine runs the smoke spec's two trials, each the
whole stack in lockstep in processes of its own, twice; the same trials give the same figures to the
bit (trial keys, objectives, trajectory hashes), the best set is written as a ready parameter file,
and nothing is left running (no Ray daemon, no stack)."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from racecar.sweep.spec import load_spec
from runtime.params import WallFollowerParams, load

pytest.importorskip("ray.tune", reason="the sweep extra: pip install -e '.[sweep]'")

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "sweeps" / "smoke.yaml"
SWEEP_TIMEOUT_S = 600.0
# Ray's daemons and the trials' processes (each stops its own stack before it exits); other tests' stacks
# run beside this one, so theirs are not looked for.
LEFTOVERS = ("raylet", "gcs_server", "racecar.sweep.one_trial")


def sweep(out: Path) -> dict:
    done = subprocess.run([sys.executable, "-m", "racecar.cli", "sweep", str(SPEC), "--out", str(out), "--json"],
                          capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "trials done" in done.stderr  # the progress line
    return json.loads(done.stdout.strip().splitlines()[-1])


def running(pattern: str) -> list[str]:
    found = subprocess.run(["pgrep", "-af", pattern], capture_output=True, text=True).stdout.splitlines()
    return [line for line in found if "pgrep" not in line]


def test_a_small_sweep_runs_on_an_embedded_ray_the_same_twice_and_leaves_nothing_running(tmp_path):
    first, second = sweep(tmp_path / "a"), sweep(tmp_path / "b")
    keys = [t["trial"] for t in first["trials"]]
    assert len(keys) == len(load_spec(SPEC).grid()) == 2 and first["errors"] == 0
    assert first["trials"] == second["trials"]  # every figure, every trajectory hash
    run = "u_course_right_2mps"
    for trial in first["trials"]:
        assert not trial[f"{run}:collided"] and trial[f"{run}:mean_abs_error_m"] < 0.1
        assert trial["objective"] == trial[f"{run}:mean_abs_error_m"]  # one run, no penalty
    a, b = (t[f"{run}:trajectory_hash"] for t in first["trials"])
    assert a != b  # two parameter sets, two different runs
    best = first["best"]
    assert best["objective"] == min(t["objective"] for t in first["trials"])
    written = load(WallFollowerParams, tmp_path / "a" / "best" / "wall_follower.yaml")
    assert written.pursuit.lookahead_time == best["wall_follower.pursuit.lookahead_time"]
    with open(tmp_path / "a" / "trials.csv") as f:
        assert sorted(r["trial"] for r in csv.DictReader(f)) == sorted(keys)
    for name in LEFTOVERS:
        assert running(name) == [], name
