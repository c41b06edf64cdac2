"""One row of the buildings experiment in a process of its own, for its Ray tasks:
`python -m racecar.experiments.buildings_row JOB_JSON CLOCKING_JSON LOG_DIR [CAR_PARAMS] [FOLLOWER_PARAMS]`
prints {"row": ..., "trace": ...} as one JSON line (racecar/experiments/on_ray.py starts it)."""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from racecar.evaluation import runner
from racecar.evaluation.runner import Clocking, RunFailed
from racecar.experiments.buildings import Job, routes, run_one


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    job, clocking, log_dir = Job(**json.loads(argv[0])), Clocking(**json.loads(argv[1])), Path(argv[2])
    car_params, follower_params = (Path(a) if a else None for a in (argv[3:] + ["", ""])[:2])
    runner.interrupted.install()  # SIGTERM (its Ray worker gone) or SIGINT: the runner stops the stack
    try:
        # The floors are generated where the row runs: the same seed, the same floor, on any node.
        row, trace = run_one(job, routes(log_dir / "floors"), clocking, log_dir, car_params, follower_params)
    except RunFailed as exc:
        print(f"racecar experiment buildings: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({"row": dataclasses.asdict(row), "trace": trace}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
