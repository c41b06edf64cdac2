"""`racecar experiment buildings --ray`: the experiment's rows as Ray tasks on an embedded Ray, each in
a process of its own, give the table the experiment gives without Ray, row for row (lockstep), with a
parameter file of the follower's (`--follower-params`, a sweep's best set) in force in both; nothing
of Ray or of the rows' stacks is left running."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="the sweep extra: pip install -e '.[sweep]'")

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT_S = 600.0
ROW_PROCESSES = ("raylet", "gcs_server", "racecar.experiments.buildings_row")  # no other test here runs Ray
ROWS = ["--maps", "dead_end", "--velocities", "3", "--controllers", "pursuit"]  # two routes: in, turn, out


def buildings(tmp_path: Path, *extra: str) -> list[dict]:
    follower = tmp_path / "wall_follower.yaml"
    follower.write_text("pursuit: {lookahead_time: 0.25}\n")  # not today's 0.31: the file must be in force
    done = subprocess.run([sys.executable, "-m", "racecar.cli", "experiment", "buildings", *ROWS, "--json",
                           "--follower-params", str(follower), *extra], capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_buildings_rows_on_ray_are_the_rows_without_it(tmp_path):
    on_ray, here = buildings(tmp_path, "--ray"), buildings(tmp_path)
    assert [r["route"] for r in on_ray] == ["dead_end right", "dead_end left"]
    assert on_ray == here  # every figure of every row
    assert all(r["reached_end"] and not r["collided"] and r["clock"] == "lockstep" for r in on_ray)
    for name in ROW_PROCESSES:
        found = subprocess.run(["pgrep", "-af", name], capture_output=True, text=True).stdout.splitlines()
        assert [line for line in found if "pgrep" not in line] == [], name
