"""The operator's tools against a running stack, as a user types them: `racecar echo` takes the key a
ROS user types (`/drive/out`), says so when nothing is published on a key (like `ros2 topic echo`)
and keeps waiting, and `racecar param` reaches every service that has parameters."""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from racecar.operate.echo import SILENCE_NOTICE_S
from tests.conftest import wait_until
from tests.integration.terminal import Terminal

TIMEOUT_S = 30.0
NARROW = 80  # columns: the classic terminal's
NOTICE_MARGIN_S = 10.0  # the interpreter's start and the session's open, on top of the notice's delay


def racecar(stack, *argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "racecar.cli", *argv, f"--connect={stack.spec.endpoint}"],
                          capture_output=True, text=True, timeout=TIMEOUT_S)


def test_echo_reads_a_key_typed_with_a_leading_slash(stack_factory):
    with stack_factory() as (stack, _mon):
        echoed = racecar(stack, "echo", "/drive/out", "--count", "2")
    assert echoed.returncode == 0, echoed.stderr
    assert [json.loads(line)["source"] for line in echoed.stdout.splitlines()] in (["nav_0"] * 2, ["mux"] * 2,
                                                                                   ["mux", "nav_0"])
    assert "keys have no leading or trailing '/': reading drive/out" in echoed.stderr
    refused = racecar(stack, "echo", "drive//out")
    assert refused.returncode == 2 and "'drive//out' is not a key expression" in refused.stderr


def test_echo_of_a_key_nobody_publishes_says_so_and_keeps_waiting(stack_factory):
    with stack_factory() as (stack, _mon):
        echo = subprocess.Popen([sys.executable, "-m", "racecar.cli", "echo", "drive/outt",
                                 f"--connect={stack.spec.endpoint}"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        started = time.monotonic()
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(echo.stderr), daemon=True)  # until echo exits
        reader.start()
        try:
            notice = wait_until(lambda: next((line for line in lines if "drive/outt" in line), None),
                                SILENCE_NOTICE_S + NOTICE_MARGIN_S, "echo's notice")
            assert time.monotonic() - started >= SILENCE_NOTICE_S
            assert "not a key of the stack (did you mean drive/out" in notice, lines
            assert echo.poll() is None, "echo should keep waiting"
        finally:
            echo.send_signal(signal.SIGINT)
            code = echo.wait(timeout=TIMEOUT_S)
    assert code == 0 and echo.stdout.read() == ""


def test_param_reaches_perception(stack_factory):
    with stack_factory() as (stack, _mon):
        read = racecar(stack, "param", "get", "perception", "max_fit_range", "min_points")
        assert read.returncode == 0, read.stderr
        assert json.loads(read.stdout) == {"max_fit_range": 3.0, "min_points": 10}
        changed = racecar(stack, "param", "set", "perception", "max_fit_range=2.5")
        assert changed.returncode == 0, changed.stderr
        assert json.loads(racecar(stack, "param", "get", "perception", "max_fit_range").stdout) == \
            {"max_fit_range": 2.5}
        refused = racecar(stack, "param", "set", "perception", "min_points=-3")
        assert refused.returncode == 1 and "min_points" in refused.stderr, refused.stderr


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (.ci/run installs it)")
def test_up_status_line_stays_one_line_in_an_80_column_terminal():
    """A status line wider than the terminal wraps, and a carriage return rewrites only its last part:
    every refresh used to add a line (97 characters in 80 columns)."""
    term = Terminal(f"up80-{os.getpid()}", [sys.executable, "-m", "racecar.cli", "up", "--port", "0"],
                    columns=NARROW)
    try:
        def status_lines() -> list[str]:
            return [line for line in term.screen().splitlines() if " m/s " in line]
        first = wait_until(lambda: status_lines() and status_lines()[0].split(" s ")[0], TIMEOUT_S * 2,
                           "racecar up's status line")
        # A few refreshes later (the sim's time has moved on twice), still one line, within the width.
        wait_until(lambda: status_lines() and status_lines()[0].split(" s ")[0] != first, TIMEOUT_S, "a refresh")
        second = status_lines()[0].split(" s ")[0]
        wait_until(lambda: status_lines() and status_lines()[0].split(" s ")[0] != second, TIMEOUT_S, "a refresh")
        screen = term.screen()
        assert len(status_lines()) == 1, screen
        assert all(len(line) <= NARROW for line in screen.splitlines())
        assert "mux nav_0" in status_lines()[0] or "mux stop" in status_lines()[0], screen
        term.keys("C-c")
        wait_until(lambda: "EXITED 0" in term.screen(), TIMEOUT_S, "racecar up to stop on Ctrl-C")
    finally:
        term.close()


def test_keys_and_nodes_show_the_running_graph(stack_factory):
    with stack_factory() as (stack, _mon):
        listed = racecar(stack, "keys", "--window", "2", "--json")
        # Two and a half health periods: one late report under a loaded machine still lands in the window.
        nodes = racecar(stack, "nodes", "--window", "2.5", "--json")
        pids = {name: process.pid for name, process in stack.processes.items()}
    assert listed.returncode == 0, listed.stderr
    by_key = {row["key"]: row for row in json.loads(listed.stdout)}
    scan = by_key["scan"]
    assert 30.0 <= scan["rate_hz"] <= 45.0  # 40 Hz on the wall clock at time scale 1 (a real-time figure)
    assert scan["publishers"] == ["sim"] and {"perception", "safety"} <= set(scan["subscribers"])
    assert by_key["drive/out"]["publishers"] == ["mux"] and by_key["drive/out"]["subscribers"] == ["sim"]
    assert by_key["drive/teleop"]["rate_hz"] == 0.0 and by_key["drive/teleop"]["subscribers"] == ["mux"]
    assert 4000 < scan["mean_bytes"] < 5000  # 1081 float32 ranges and the header
    assert nodes.returncode == 0, nodes.stderr
    rows = {row["node"]: row for row in json.loads(nodes.stdout)}
    assert set(rows) == {"sim", "perception", "wall_follower", "safety", "mux"}
    for name, row in rows.items():
        assert row["alive"] and row["pid"] == pids[name] and row["host"] == socket.gethostname()
        assert row["health_age_s"] is not None and row["health_age_s"] < 3.0


def test_record_into_a_pipe_writes_whole_lines_and_no_log_chatter(stack_factory, tmp_path):
    with stack_factory() as (stack, _mon):
        recorded = racecar(stack, "record", str(tmp_path / "run.mcap"), "--duration", "2.5")
        read = racecar(stack, "param", "get", "safety", "seed.threshold")
    assert recorded.returncode == 0, recorded.stderr
    assert "\r" not in recorded.stderr and "INFO" not in recorded.stderr, recorded.stderr
    lines = recorded.stderr.splitlines()
    assert lines[-1].startswith("recorded ") and all(line.startswith("record") for line in lines), lines
    assert read.returncode == 0 and read.stderr == "", read.stderr  # no INFO line at its end any more
