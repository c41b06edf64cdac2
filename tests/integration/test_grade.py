"""`racecar grade` end to end: real processes over a router on a free port, in lockstep. The stack's own
follower graded; a follower of your own (the template, started by hand) on the bus in its place, graded
twice to the same scores; and what a missing, crashing or lockstep-deaf follower gets: one line, exit 1."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from racecar.grading import scoring
from racecar.stack.launch import free_port
from tests.conftest import wait_until

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "racecar" / "grading" / "template"
RUN_TIMEOUT_S = 300.0  # a grade of two cases takes 20-40 s here; a loaded 2-core machine, several times that
GONE_TIMEOUT_S = 15.0  # for every process a grade started to be gone once it has exited (launch.py's 10 s + margin)
STOP_TIMEOUT_S = 10.0  # for a follower to exit on SIGINT


MARK = "RACECAR_GRADE_TEST"  # in the environment of every process a test starts, and so of their children


def grade(*args: str, log_dir: Path, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "grade", *args, "--log-dir", str(log_dir)],
                            capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=cwd, env=marked(log_dir))
    print(result.stderr)
    return result


def marked(where: Path, **extra: str) -> dict[str, str]:
    return {**os.environ, MARK: str(where.parent), **extra}


def processes_marked(where: Path) -> list[int]:
    """The processes (and their children: the environment is inherited) a test started in `where`."""
    needle = f"{MARK}={where}".encode() + b"\0"
    found = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            if needle in (proc / "environ").read_bytes():
                found.append(int(proc.name))
        except OSError:  # gone meanwhile, or not ours
            continue
    return found


def assert_all_stopped(tmp_path: Path) -> None:
    wait_until(lambda: not processes_marked(tmp_path), GONE_TIMEOUT_S, f"the processes of {tmp_path} to exit")


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.startswith("racecar:")]
    assert len(lines) == 1, stderr
    return lines[0]


def test_the_stack_s_own_follower_is_graded(tmp_path):
    result = grade("--cases", "straight_left_2mps", "cone_2mps", "--json", log_dir=tmp_path / "logs")
    assert result.returncode == 0, result.stderr
    graded = json.loads(result.stdout)
    print(graded)
    straight, cone = graded["cases"]
    assert (straight["case"], cone["case"]) == ("straight_left_2mps", "cone_2mps")
    assert straight["reached_end"] and not straight["collided"] and straight["stuck_s"] == 0.0
    assert straight["mean_abs_error_m"] < 0.05 and straight["score"] > 60
    assert straight["score"] == scoring.wall_score(straight["mean_abs_error_m"], False, True, 0.0, straight["time_s"])
    # The predictive stop, the follower's own braking off: 0.2-0.4 m short of the cone, as in Table 2.
    assert not cone["collided"] and 0.2 <= cone["stopped_gap_m"] <= 0.4 and cone["score"] == 100.0
    assert cone["safety_stops"] >= 1
    assert graded["scores"] == scoring.summary([scoring.CaseResult(**c) for c in graded["cases"]])
    assert all(len(c["trajectory_hash"]) == 64 for c in graded["cases"])
    assert_all_stopped(tmp_path)


def test_a_follower_of_your_own_on_the_bus_is_graded_and_graded_again_the_same(tmp_path):
    mine = tmp_path / "mine"
    shutil.copytree(TEMPLATE, mine, ignore=shutil.ignore_patterns("__pycache__"))
    port = free_port()
    env = marked(tmp_path / "follower", RACECAR_CONNECT=f"tcp/127.0.0.1:{port}")
    follower = subprocess.Popen([sys.executable, str(mine / "follower.py")], env=env, cwd=mine,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        runs = []
        for i in range(2):  # the same follower process, two grades: one router after the other
            result = grade("--follower", "external", "--port", str(port), "--cases", "corners_left_2mps", "--json",
                           log_dir=tmp_path / f"logs{i}")
            assert result.returncode == 0, result.stderr
            assert f"RACECAR_CONNECT=tcp/127.0.0.1:{port}" in result.stderr  # what to start yours with
            runs.append(json.loads(result.stdout))
        first, again = runs
        print(first)
        assert first["cases"] == again["cases"]  # every figure, the trajectory hashes too
        (corners,) = first["cases"]
        assert corners["reached_end"] and not corners["collided"] and corners["score"] > 50
        assert first["follower"] == "the follower on the bus"
    finally:
        follower.send_signal(signal.SIGINT)
        output = follower.communicate(timeout=STOP_TIMEOUT_S)[0]
    print(output)
    assert follower.returncode == 0, output  # SIGINT closes its Zenoh session and it exits cleanly
    assert_all_stopped(tmp_path)


def test_no_follower_on_the_bus_is_one_line_and_exit_1(tmp_path):
    result = grade("--follower", "external", "--port", "0", "--wait", "2", "--cases", "cone_1mps",
                   log_dir=tmp_path / "logs")
    assert result.returncode == 1
    line = one_line(result.stderr)
    assert "no follower on the bus: nothing declared alive/wall_follower" in line and "within 2 s" in line
    assert "RACECAR_CONNECT=tcp/127.0.0.1:" in line
    assert_all_stopped(tmp_path)


def test_a_follower_that_crashes_is_named_with_its_last_words(tmp_path):
    crashing = tmp_path / "crashing"
    crashing.mkdir()
    shutil.copyfile(TEMPLATE / "wire.py", crashing / "wire.py")
    (crashing / "follower.py").write_text(
        "import wire\n"
        "seen = []\n\n\n"
        "def drive(estimate, params):\n"
        "    seen.append(estimate['stamp'])\n"
        "    if len(seen) > 40:  # a second of driving\n"
        "        raise ZeroDivisionError('the law divided by zero')\n"
        "    return params['velocity'], 0.0\n\n\n"
        "raise SystemExit(wire.run(drive, {'side': -1, 'velocity': 1.0, 'desired_distance': 1.0}, wire.check))\n")
    result = grade("--follower-cmd", f"{sys.executable} {crashing / 'follower.py'}", "--cases", "cone_1mps",
                   log_dir=tmp_path / "logs", cwd=crashing)
    assert result.returncode == 1
    line = one_line(result.stderr)
    assert "cone_1mps: the follower" in line and "exited with code 1" in line
    assert "ZeroDivisionError: the law divided by zero" in line
    assert_all_stopped(tmp_path)


def test_a_follower_that_gives_no_lockstep_account_is_told_so(tmp_path):
    deaf = tmp_path / "deaf"
    shutil.copytree(TEMPLATE, deaf, ignore=shutil.ignore_patterns("__pycache__"))
    # The template, but listening for the lockstep sim's token under another name: it never accounts.
    (deaf / "deaf.py").write_text("import follower\nimport wire\n\n"
                                  "wire.LOCKSTEP_ACTIVE = 'alive/not_the_lockstep_token'\n"
                                  "raise SystemExit(wire.run(follower.drive, follower.PARAMS, follower.check))\n")
    result = grade("--follower-cmd", f"{sys.executable} {deaf / 'deaf.py'}", "--cases", "cone_1mps",
                   log_dir=tmp_path / "logs", cwd=deaf)
    assert result.returncode == 1
    line = one_line(result.stderr)
    assert "the follower gives no lockstep account (no LoopAck on lockstep/wall_follower" in line
    assert "docs/tutorial.md" in line
    assert_all_stopped(tmp_path)

