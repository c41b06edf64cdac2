"""One trial of a sweep: the spec's scenarios run through the whole multi-process stack in lockstep
with the trial's parameters (racecar/runner.py), so its result is the same whichever machine ran it
and however loaded it was; the objective over its runs."""
from __future__ import annotations

import hashlib
import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from racecar.runner import Clocking, run_scenario
from racecar.scenario import load_scenario
from racecar.sweep.spec import LoadedSpec, apply, split


def trial_key(config: dict[str, Any]) -> str:
    """A trial's name from its parameters alone: the same set, the same key, on any node, in any run."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:12]


@dataclass
class TrialResult:
    key: str
    params: dict[str, Any]
    objective: float
    runs: list[dict] = field(default_factory=list)  # per scenario and speed: its metrics

    def flat(self) -> dict[str, Any]:
        """One row: the key, the parameters, the objective, and per run its judged figures."""
        row: dict[str, Any] = {"trial": self.key, **self.params, "objective": self.objective}
        for run in self.runs:
            tag = run["run"]
            for name in ("mean_abs_error_m", "max_abs_error_m", "collided", "stuck", "safety_stops", "time_s",
                         "trajectory_hash"):
                row[f"{tag}:{name}"] = run.get(name)
        return row


def runs(loaded: LoadedSpec) -> list[tuple[Path, float | None]]:
    """The runs of a trial: each scenario file, at each of the spec's velocities if it names any."""
    speeds = loaded.spec.scenarios.velocities or [None]
    return [(f, v) for f in loaded.scenario_files for v in speeds]


def objective(loaded: LoadedSpec, results: list[dict]) -> float:
    """The spec's metric averaged over the runs, with its penalties for a collision or a run stuck short
    of its end zone (a metric missing from a run counts as the worst: the penalty)."""
    o = loaded.spec.objective
    sign = 1.0 if o.mode == "min" else -1.0
    values = []
    for r in results:
        value = r.get(o.metric)
        if value is None or not math.isfinite(float(value)):
            value = sign * (o.collision_penalty + o.stuck_penalty)
        value = float(value) + sign * (o.collision_penalty * bool(r.get("collided"))
                                       + o.stuck_penalty * bool(r.get("stuck")))
        values.append(value)
    return round(sum(values) / len(values), 6)


def evaluate(loaded: LoadedSpec, config: dict[str, Any], log_dir: Path | None = None) -> TrialResult:
    """Run the trial with parameters `config` ({"wall_follower.x": value, ...}); RunFailed if a run fails."""
    overrides = split(config)
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="racecar-trial-"))
    results = []
    for i, (file, velocity) in enumerate(runs(loaded)):
        scenario = load_scenario(file)
        follower = overrides.get("wall_follower", {}) | ({"velocity": velocity} if velocity is not None else {})
        scenario.follower = apply("wall_follower", scenario.follower, follower)
        scenario.safety = apply("safety", scenario.safety, overrides.get("safety", {}))
        record = run_scenario(scenario, Clocking(lockstep=True), log_dir / f"run{i}")
        m = record.metrics
        has_end = scenario.scenario.end is not None
        results.append({"run": file.stem + (f"@{velocity:g}" if velocity is not None else ""), **m,
                        "stuck": has_end and not m["reached_end"] and not m["collided"]})
    return TrialResult(trial_key(config), dict(config), objective(loaded, results), results)
