"""One trial in a process of its own: `python -m racecar.sweep.one_trial SPEC CONFIG_JSON LOG_DIR` runs
it (racecar/sweep/trial.py) and prints its TrialResult as one JSON line; started by `run_in_process`
so that it dies with the Ray worker that started it (racecar/stack/child.py), its stack with it."""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from racecar.evaluation import runner
from racecar.evaluation.runner import RunFailed
from racecar.stack.child import ChildFailed, run_module
from racecar.sweep.spec import load_spec
from racecar.sweep.trial import TrialResult, evaluate


def run_in_process(spec_path: Path, config: dict[str, Any], log_dir: Path) -> TrialResult:
    """The trial in a child process that dies with this thread; RunFailed with its error if it fails."""
    try:
        line = run_module("racecar.sweep.one_trial", [str(spec_path), json.dumps(config), str(log_dir)],
                          log_dir / "trial.log")
    except ChildFailed as exc:
        raise RunFailed(f"trial {config}: {exc}") from None
    return TrialResult(**json.loads(line))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    spec_path, config, log_dir = Path(argv[0]), json.loads(argv[1]), Path(argv[2])
    runner.interrupted.install()  # SIGTERM (its worker gone) or SIGINT: the runner stops the stack
    try:
        result = evaluate(load_spec(spec_path), config, log_dir)
    except RunFailed as exc:
        print(f"racecar sweep: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(dataclasses.asdict(result)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
