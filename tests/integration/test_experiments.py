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
                             "--json", "--time-scale", "2", "--out", str(out)],
                            capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    print(f"\n{rows}")
    assert [(r["controller"], r["velocity"]) for r in rows] == [("seed", 1.5), ("pursuit", 1.5)]
    for r in rows:
        assert set(r) == {"controller", "velocity", "max_error_m", "min_error_m", "avg_error_m", "mean_abs_error_m",
                          "rms_error_m", "settle_time_s", "collided"}
        assert not r["collided"]
    pursuit = rows[1]
    assert pursuit["mean_abs_error_m"] <= 0.05 and pursuit["max_error_m"] <= 0.25
    assert pursuit["max_error_m"] < rows[0]["max_error_m"], "the new controller should beat the seed's worst error"
    for name in ("table1.csv", "table1.md", "fig4_v1.50.png", "fig5_v1.50.png"):
        assert (out / name).stat().st_size > 0, name
    assert "0.52 / 0 / -0.032" in (out / "table1.md").read_text()  # the seed's own row beside ours
