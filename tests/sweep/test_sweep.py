"""`racecar sweep` for real: an embedded Ray on this machine runs the smoke spec's two trials, each the
whole stack in lockstep in processes of its own. The same trials give the same figures to the bit
(trial keys, objectives, trajectory hashes) interrupted with Ctrl-C and resumed, and with a trial's
process killed outright (the trial runs again); the best set is written as a ready parameter
file; and nothing is left running (no Ray daemon, no stack)."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from racecar.sweep.spec import load_spec
from runtime.params import WallFollowerParams, load

pytest.importorskip("ray.tune", reason="the sweep extra: pip install -e '.[sweep]'")

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "sweeps" / "smoke.yaml"
SWEEP_TIMEOUT_S = 600.0
EXIT_TIMEOUT_S = 120.0  # a stopped sweep's driver winding down: Tune saves its state, Ray shuts down
INTERRUPTED = 130
# Ray's daemons and the trials' processes (each stops its own stack before it exits); other tests' stacks
# run beside this one, so theirs are not looked for.
LEFTOVERS = ("raylet", "gcs_server", "racecar.sweep.one_trial")
RUN = "u_course_right_2mps"


def command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "racecar.cli", "sweep", str(SPEC), "--out", str(out), "--json", *extra]


def sweep(out: Path, *extra: str) -> dict:
    done = subprocess.run(command(out, *extra), capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "trials done" in done.stderr  # the progress line
    return json.loads(done.stdout.strip().splitlines()[-1])


def running(pattern: str) -> list[str]:
    found = subprocess.run(["pgrep", "-af", pattern], capture_output=True, text=True).stdout.splitlines()
    return [line for line in found if "pgrep" not in line]


def descendants(pid: int) -> dict[int, str]:
    """Every process under `pid`, by pid: its command line."""
    children: dict[int, list[int]] = {}
    lines: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text()
            lines[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (ValueError, OSError):
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry.name))
    out, todo = {}, list(children.get(pid, []))
    while todo:
        p = todo.pop()
        out[p] = lines.get(p, "")
        todo += children.get(p, [])
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(condition, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"not within {timeout_s:g} s: {what}")


def figures(outcome: dict) -> list[dict]:
    return sorted(outcome["trials"], key=lambda t: t["trial"])


def test_a_small_sweep_runs_on_an_embedded_ray_writes_its_best_set_and_leaves_nothing_running(undisturbed):
    out, first = undisturbed  # run again, interrupted, a trial killed, on a cluster: the tests below and beside
    keys = [t["trial"] for t in first["trials"]]
    assert len(keys) == len(load_spec(SPEC).grid()) == 2 and first["errors"] == 0
    for trial in first["trials"]:
        assert not trial[f"{RUN}:collided"] and trial[f"{RUN}:mean_abs_error_m"] < 0.1
        assert trial["objective"] == trial[f"{RUN}:mean_abs_error_m"]  # one run, no penalty
    a, b = (t[f"{RUN}:trajectory_hash"] for t in first["trials"])
    assert a != b  # two parameter sets, two different runs
    best = first["best"]
    assert best["objective"] == min(t["objective"] for t in first["trials"])
    written = load(WallFollowerParams, out / "best" / "wall_follower.yaml")
    assert written.pursuit.lookahead_time == best["wall_follower.pursuit.lookahead_time"]
    with open(out / "trials.csv") as f:
        assert sorted(r["trial"] for r in csv.DictReader(f)) == sorted(keys)
    assert (out / "objective.png").stat().st_size > 10_000
    for name in LEFTOVERS:
        assert running(name) == [], name


def test_a_sweep_stopped_with_ctrl_c_leaves_nothing_running_and_resumes_to_the_same_trials(undisturbed, tmp_path):
    _, reference = undisturbed
    err = open(tmp_path / "stderr", "w+")
    driver = subprocess.Popen(command(tmp_path, "--concurrent", "1"), stdout=subprocess.PIPE, stderr=err,
                              cwd=ROOT, text=True)
    try:
        wait_for(lambda: "1/2 trials done" in (tmp_path / "stderr").read_text(), SWEEP_TIMEOUT_S, "one trial done")
        under = descendants(driver.pid)
        driver.send_signal(signal.SIGINT)  # Ctrl-C
        assert driver.wait(timeout=EXIT_TIMEOUT_S) == INTERRUPTED
    finally:
        driver.kill()
        driver.wait()
    said = (tmp_path / "stderr").read_text()
    assert "1 trial(s) unfinished and 1 done" in said and "--resume" in said, said[-2000:]
    wait_for(lambda: not any(alive(p) for p in under), EXIT_TIMEOUT_S, "every process of the sweep gone")
    resumed = sweep(tmp_path, "--resume", str(tmp_path / SPEC.stem))
    assert resumed["errors"] == 0 and figures(resumed) == figures(reference)


def test_a_trial_whose_process_is_killed_outright_runs_again_and_leaves_nothing_behind(undisturbed, tmp_path):
    _, reference = undisturbed
    err = open(tmp_path / "stderr", "w+")
    driver = subprocess.Popen(command(tmp_path, "--concurrent", "1"), stdout=subprocess.PIPE, stderr=err, cwd=ROOT,
                              text=True)
    try:
        def trial_with_its_stack():  # the trial's process, once its stack runs (a fork server and services)
            under = descendants(driver.pid)
            trial = next((p for p, line in under.items() if "racecar.sweep.one_trial" in line), None)
            return (trial, descendants(trial)) if trial and len(descendants(trial)) >= 3 else None

        trial, stack = wait_for(trial_with_its_stack, SWEEP_TIMEOUT_S, "a trial's stack running")
        os.kill(trial, signal.SIGKILL)  # no chance to stop its stack
        wait_for(lambda: not any(alive(p) for p in stack), EXIT_TIMEOUT_S, "the killed trial's stack gone")
        stdout, _ = driver.communicate(timeout=SWEEP_TIMEOUT_S)
    finally:
        driver.kill()
        driver.wait()
    assert driver.returncode == 0
    assert "failed (its node or its processes lost?) and runs again" in (tmp_path / "stderr").read_text()
    outcome = json.loads(stdout.strip().splitlines()[-1])
    assert outcome["errors"] == 0 and figures(outcome) == figures(reference)  # the killed trial, run again
    for name in LEFTOVERS:
        assert running(name) == [], name
