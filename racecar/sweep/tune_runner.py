"""A sweep on Ray Tune: its trials scheduled on this machine's cores (an embedded Ray, started and shut
down here) or on a cluster (`address`), each trial the whole stack in a process of its own
(racecar/sweep/one_trial.py), the search Tune's grid or random variant generator or Optuna's TPE."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from racecar.evaluation.ray_cluster import connected
from racecar.sweep.spec import LoadedSpec

OBJECTIVE = "objective"
TRIAL_RETRIES = 1  # a trial whose node or processes were lost runs once more; failing twice, it is an error


@dataclass
class SweepOutcome:
    experiment_dir: Path
    rows: list[dict[str, Any]]  # one per trial: its key, parameters, objective and per-run figures
    errors: int  # trials that failed (their logs in the experiment directory)
    unfinished: int = 0  # trials stopped before they finished (the sweep interrupted): --resume runs them


def search_space(loaded: LoadedSpec) -> tuple[dict[str, Any], Any]:
    """Tune's param_space and search algorithm for the spec."""
    from ray import tune
    from ray.tune.search.basic_variant import BasicVariantGenerator

    spec = loaded.spec
    if spec.search == "grid":
        return {n: tune.grid_search(d.values) for n, d in spec.parameters.items()}, None
    space = {}
    for n, d in spec.parameters.items():
        if d.values is not None:
            space[n] = tune.choice(d.values)
        else:
            space[n] = (tune.loguniform if d.log else tune.uniform)(*d.range)
    if spec.search == "random":
        return space, BasicVariantGenerator(random_state=spec.seed)
    from ray.tune.search.optuna import OptunaSearch
    return space, OptunaSearch(seed=spec.seed)


def trainable_for(spec_path: Path) -> Callable[[dict], None]:
    """The function Tune runs per trial: the trial in a process of its own, its figures reported once."""
    def trainable(config: dict) -> None:
        from ray import tune

        from racecar.sweep.one_trial import run_in_process
        trial_dir = Path(tune.get_context().get_trial_dir())
        result = run_in_process(spec_path, dict(config), trial_dir / "logs")
        tune.report(result.flat())
    return trainable


def progress_callback(total: int | None, mode: str, out=sys.stderr):
    """A Tune callback printing one line per trial finished (or failed): done, running, best so far."""
    from ray.tune import Callback

    class Progress(Callback):
        def __init__(self) -> None:
            self.best: float | None = None
            self.finished: set[str] = set()
            self.failed = 0
            self.started = time.monotonic()

        def on_trial_result(self, iteration, trials, trial, result, **info) -> None:  # noqa: ARG002 (Tune's)
            value = result.get(OBJECTIVE)
            if value is not None and (self.best is None or (value < self.best if mode == "min" else value > self.best)):
                self.best = value

        def on_trial_complete(self, iteration, trials, trial, **info) -> None:  # noqa: ARG002 (Tune's)
            self.finished.add(trial.trial_id)
            self.line(trials, trial)

        def on_trial_recover(self, iteration, trials, trial, **info) -> None:  # noqa: ARG002 (Tune's)
            print(f"racecar sweep: trial {trial.trial_id} failed (its node or its processes lost?) and runs again "
                  f"(logs: {trial.path})", file=out, flush=True)

        def on_trial_error(self, iteration, trials, trial, **info) -> None:  # noqa: ARG002 (Tune's)
            self.failed += 1
            self.line(trials, trial)

        def line(self, trials, trial) -> None:
            running = sum(t.status == "RUNNING" and t is not trial for t in trials)
            best = f"{self.best:.4f}" if self.best is not None else "-"
            print(f"racecar sweep: {len(self.finished)}/{total or len(trials)} trials done, {running} running, "
                  f"{self.failed} failed, best {best} ({time.monotonic() - self.started:.0f} s)", file=out, flush=True)

    return Progress()


def run_sweep(loaded: LoadedSpec, storage: Path, address: str | None = None, concurrent: int | None = None,
              resume: Path | None = None, node_ip: str | None = None) -> SweepOutcome:
    """Run (or resume) the sweep with Ray Tune, its experiment directory under `storage`. `node_ip`: this
    machine's address on the cluster's network, where Ray's guess (the default route's) is not it."""
    from ray import tune

    spec = loaded.spec
    with connected(address, node_ip):
        trainable = tune.with_resources(trainable_for(loaded.path.resolve()), {"cpu": spec.cpus_per_trial})
        total = len(loaded.grid()) * spec.samples if spec.search == "grid" else spec.samples
        run_config = tune.RunConfig(name=loaded.name, storage_path=str(storage.resolve()), verbose=0,
                                    callbacks=[progress_callback(total, spec.objective.mode)],
                                    failure_config=tune.FailureConfig(max_failures=TRIAL_RETRIES))
        if resume is not None:
            tuner = tune.Tuner.restore(str(resume.resolve()), trainable=trainable, resume_errored=True)
        else:
            space, search_alg = search_space(loaded)
            tuner = tune.Tuner(trainable, param_space=space, run_config=run_config, tune_config=tune.TuneConfig(
                metric=OBJECTIVE, mode=spec.objective.mode, search_alg=search_alg, num_samples=spec.samples,
                max_concurrent_trials=concurrent))
        grid = tuner.fit()
        rows = [dict(r.metrics) for r in grid if r.error is None and "trial" in (r.metrics or {})]
        keep = {"trial", "node_ip"} | set(spec.parameters) | {OBJECTIVE}  # node_ip: Tune's, where it ran
        rows = [{k: v for k, v in row.items() if k in keep or ":" in k} for row in rows]
        return SweepOutcome(Path(grid.experiment_path), sorted(rows, key=lambda r: r["trial"]), grid.num_errors,
                            unfinished=len(grid) - len(rows) - grid.num_errors)
