"""One trial in a process of its own: `python -m racecar.sweep.one_trial SPEC CONFIG_JSON [LOG_DIR]` runs
it (racecar/sweep/trial.py) and prints its TrialResult as one JSON line. Ray runs trials in worker
processes it may kill outright (a trial stopped, a node lost, Ctrl-C); started with the kernel's
parent-death signal (`die_with_parent`), this process gets SIGTERM when its worker goes, and its
runner then stops every process of the trial's stack, leaving nothing running."""
from __future__ import annotations

import ctypes
import dataclasses
import json
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from racecar import runner
from racecar.runner import RunFailed
from racecar.sweep.spec import load_spec
from racecar.sweep.trial import TrialResult, evaluate

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the thread that started it exits (Linux)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)


def run_in_process(spec_path: Path, config: dict[str, Any], log_dir: Path) -> TrialResult:
    """The trial in a child process that dies with this thread; RunFailed with its error if it fails."""
    log_dir.mkdir(parents=True, exist_ok=True)
    with open(log_dir / "trial.log", "ab") as log:
        done = subprocess.run([sys.executable, "-m", "racecar.sweep.one_trial", str(spec_path), json.dumps(config),
                               str(log_dir)], stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL,
                              preexec_fn=die_with_parent, check=False)  # noqa: PLW1509 (one prctl call)
    if done.returncode != 0:
        raise RunFailed(f"trial {config} exited {done.returncode} (log: {log_dir / 'trial.log'})")
    return TrialResult(**json.loads(done.stdout.decode().strip().splitlines()[-1]))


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
