"""One trial of a sweep: the spec's scenarios (files, and the buildings suite's routes) run through the
whole multi-process stack in lockstep with the trial's parameters (racecar/evaluation/runner.py), so its result is
the same whichever machine ran it and however loaded it was; the objective over its runs."""
from __future__ import annotations

import hashlib
import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from racecar.evaluation.runner import Clocking, run_scenario
from racecar.evaluation.scenario import load_scenario
from racecar.experiments import buildings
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
            for name in ("mean_abs_error_m", "max_abs_error_m", "collided", "stuck", "stuck_s", "safety_stops",
                         "time_s", "trajectory_hash"):
                row[f"{tag}:{name}"] = run.get(name)
        return row


@dataclass(frozen=True)
class Run:
    """One run of a trial: a scenario file (at a speed of the spec's, or its own) or a buildings route."""
    tag: str  # its name in the results: file stem or route label, @speed
    velocity: float | None
    file: Path | None = None
    route: buildings.Route | None = None


def runs(loaded: LoadedSpec, floor_dir: Path | None = None) -> list[Run]:
    """The runs of a trial: each scenario file at each of the spec's velocities (or its own speed), then
    each buildings route at each (its generated floors written to `floor_dir`)."""
    s = loaded.spec.scenarios
    speeds = s.velocities or [None]
    out = [Run(f.stem + (f"@{v:g}" if v is not None else ""), v, file=f) for f in loaded.scenario_files for v in speeds]
    if s.buildings is not None:
        table = buildings.routes(floor_dir)
        out += [Run(f"{route.label.replace(' ', '_')}@{v:g}", v, route=route)
                for m in s.buildings.chosen for route in table[m] for v in s.velocities]
    return out


def run_file(run: Run, overrides: dict[str, dict[str, Any]], log_dir: Path) -> dict:
    scenario = load_scenario(run.file)
    follower = overrides.get("wall_follower", {}) | ({"velocity": run.velocity} if run.velocity is not None else {})
    scenario.follower = apply("wall_follower", scenario.follower, follower)
    scenario.safety = apply("safety", scenario.safety, overrides.get("safety", {}))
    m = run_scenario(scenario, Clocking(lockstep=True), log_dir).metrics
    has_end = scenario.scenario.end is not None
    return {**m, "stuck": has_end and not m["reached_end"] and not m["collided"]}


def run_route(run: Run, controller: str, overrides: dict[str, dict[str, Any]], log_dir: Path) -> dict:
    """A buildings route, judged as the buildings experiment judges it (corridor error, stuck time)."""
    scenario = buildings.scenario(run.route, controller, run.velocity)
    scenario.follower = apply("wall_follower", scenario.follower, overrides.get("wall_follower", {}))
    scenario.safety = apply("safety", scenario.safety, overrides.get("safety", {}))
    record = run_scenario(scenario, Clocking(lockstep=True), log_dir)
    row = buildings.row(run.route, controller, run.velocity, record)
    return {"mean_abs_error_m": row.mean_abs_error_m, "max_abs_error_m": row.max_abs_error_m,
            "mit_loss_m": row.mit_loss_m, "collided": row.collided, "stuck_s": row.stuck_s,
            "stuck": row.stuck_s > 0.0 or row.reached_end is False, "safety_stops": row.safety_stops,
            "time_s": record.metrics["time_s"], "distance_m": row.distance_m,
            "trajectory_hash": record.metrics["trajectory_hash"]}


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
    """Run the trial with parameters `config` ({"wall_follower.x": value, ...}); RunFailed if a run fails.
    A run's velocity is the spec's; a swept `wall_follower.velocity` sets the files' speed where the spec
    names none."""
    overrides = split(config)
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="racecar-trial-"))
    results = []
    for i, run in enumerate(runs(loaded, log_dir / "floors")):
        if run.route is not None:
            result = run_route(run, loaded.spec.scenarios.buildings.controller, overrides, log_dir / f"run{i}")
        else:
            result = run_file(run, overrides, log_dir / f"run{i}")
        results.append({"run": run.tag, **result})
    return TrialResult(trial_key(config), dict(config), objective(loaded, results), results)
