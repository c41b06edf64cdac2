"""A child process that dies with the thread that started it: Ray runs sweep trials and experiment
rows in worker processes it may kill outright (a trial stopped, a node lost, Ctrl-C); started with the
kernel's parent-death signal, the child gets SIGTERM when its worker goes, and its runner then stops
every process of its stack (racecar/evaluation/runner.py), leaving nothing running."""
from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
from pathlib import Path

PR_SET_PDEATHSIG = 1  # linux/prctl.h


class ChildFailed(RuntimeError):
    """The child exited non-zero; the message names its log."""


def die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the thread that started it exits (Linux)."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)


def run_module(module: str, args: list[str], log: Path) -> str:
    """`python -m module args...` bound to this thread's life, its stderr appended to `log`; its last
    line of output (the JSON it prints), or ChildFailed."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as err:
        done = subprocess.run([sys.executable, "-m", module, *args], stdout=subprocess.PIPE, stderr=err,
                              stdin=subprocess.DEVNULL, preexec_fn=die_with_parent,  # noqa: PLW1509 (one prctl)
                              check=False)
    lines = done.stdout.decode().strip().splitlines()
    if done.returncode != 0 or not lines:
        raise ChildFailed(f"{module} {' '.join(args)[:200]} exited {done.returncode} (log: {log})")
    return lines[-1]
