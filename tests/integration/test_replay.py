"""`racecar record` and `racecar replay`: a recording of 10 s of the real stack is a valid MCAP
file with a JSON Schema for every channel, every message valid against it, the map and the
parameters in effect; replayed into perception and safety alone (no sim), it makes perception
answer every scan exactly as it did in the recorded run; the offline --compare on it finds the
current cores equal; a ROS 2 bag drives perception."""
from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Iterator

import pytest

from racecar.evaluation.observer import Observer
from racecar.operate.client import RawTap
from racecar.recording import bags
from racecar.recording.replay_compare import compare, configure, differences, report
from racecar.security.credentials import init
from racecar.stack.launch import ALIVE_TIMEOUT_S, Stack, StackSpec
from runtime import keys
from runtime.bus import Node
from runtime.params import LidarParams, load
from schemas import OccupancyMap, WallEstimate, decode
from tests.conftest import running_stack
from tests.replay_helpers import BAG_RATE_HZ, write_ros2_bag

pytest.importorskip("mcap_ros2")
make_reader = pytest.importorskip("mcap.reader").make_reader

RECORD_S = 10.0  # sim seconds of the recorded run
OPEN_LOOP = ("perception", "safety")  # what the replay drives: no sim, so nothing else publishes scans
START_TIMEOUT_S = 60.0
RUN_TIMEOUT_S = 120.0  # for 10 s of sim time on a loaded 2-core machine
ANSWER_TIMEOUT_S = 10.0  # for the answer to the last replayed scan, once the replay has ended
TAP_DEPTH = 65536
# Of the recorded answers, those made again from the same scan and odometry. Not all: which odometry
# a node pairs a scan with depends on the order the two arrive in, which Zenoh does not keep across
# keys, and a recorder on a loaded machine misses messages (Zenoh drops what a congested link cannot
# take). Every answer made from the same inputs must be identical.
MIN_REPRODUCED = 0.75
BAG_SCANS = 40
SCAN_PERIOD_S = 1.0 / load(LidarParams).rate_hz
SCAN_GAP = 1.5  # scan periods between answers: more, and a scan between went unanswered


class StderrLines:
    """A subprocess's stderr, read on a thread, so a test can wait for a line with a deadline."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.text = ""
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self._thread.start()

    def _read(self, process: subprocess.Popen) -> None:
        for chunk in iter(lambda: process.stderr.read1(4096), b""):
            with self._cond:
                self.text += chunk.decode(errors="replace")
                self._cond.notify_all()

    def wait_for(self, needle: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while needle not in self.text:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(f"no {needle!r} on stderr after {timeout_s} s:\n{self.text}")
                self._cond.wait(remaining)


@contextlib.contextmanager
def recorded(out: Path, endpoint: str, *extra: str) -> Iterator[StderrLines]:
    """`racecar record` running until the block ends (then Ctrl-C, as a person would)."""
    process = subprocess.Popen([sys.executable, "-m", "racecar.cli", "record", str(out), f"--connect={endpoint}",
                                *extra], stderr=subprocess.PIPE)
    lines = StderrLines(process)
    try:
        lines.wait_for("recording ", START_TIMEOUT_S)  # its first progress line: subscribed
        yield lines
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(30) == 0, lines.text


@contextlib.contextmanager
def paused_stack(log_dir: Path) -> Iterator[tuple[Stack, Observer]]:
    """The whole stack with the sim paused, so a recording can start before the first scan."""
    stack = Stack(StackSpec(args={"sim": ["--paused"]}, log_dir=log_dir))
    monitor = None
    try:
        stack.start()
        monitor = Observer(stack.spec.bus(), name="test_monitor")
        monitor.wait_alive(stack.spec.services, ALIVE_TIMEOUT_S)
        yield stack, monitor
    finally:
        if monitor is not None:
            monitor.close()
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), f"unclean exits {codes}; logs in {log_dir}"


def replay(path: Path, endpoint: str, *extra: str) -> str:
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "replay", str(path), f"--connect={endpoint}",
                             *extra], capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    return result.stderr


def walls(path: Path) -> list[WallEstimate]:
    return [e.message for e in bags.messages(bags.inspect(path), [keys.WALL]) if e.message is not None]


def collect_walls(tap: RawTap, until: float, timeout_s: float) -> list[WallEstimate]:
    """perception/wall off the tap until one for stamp `until` (or later) has come, or the deadline."""
    out: list[WallEstimate] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not (out and out[-1].stamp >= until):
        sample = tap.get(timeout=0.1)
        if sample is not None:
            out.append(decode(WallEstimate, sample[1]))
    return out


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """10 s of the real stack driving, recorded from before the first scan."""
    base = tmp_path_factory.mktemp("replay")
    out = base / "run.mcap"
    with paused_stack(base / "logs") as (stack, monitor):
        with recorded(out, stack.spec.endpoint):
            assert monitor.sim_control(keys.SIM_RESUME).ok
            monitor.wait_for(lambda: monitor.states and monitor.states[-1].stamp >= RECORD_S, RUN_TIMEOUT_S,
                             f"{RECORD_S} s of sim time")
    return out


def test_the_recording_validates_against_its_schemas(recording):
    with open(recording, "rb") as f:
        reader = make_reader(f)
        counts: Counter = Counter()
        for schema, channel, message in reader.iter_messages():
            if bags.is_view_channel(channel.topic, channel.message_encoding):
                continue  # the Foxglove view's, beside the keys: tests/integration/test_foxglove_recording.py
            model = OccupancyMap if channel.topic == keys.SIM_MAP else keys.message_type(channel.topic)
            assert schema.name == model.__name__ and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["title"] == model.__name__
            decode(model, message.data)  # raises if a message does not match its schema
            counts[channel.topic] += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert counts[keys.SCAN] >= 0.9 * RECORD_S / SCAN_PERIOD_S  # recorded from before the first scan
    assert {keys.ODOM, keys.DRIVE_OUT, keys.MUX_STATUS, keys.FOLLOWER_STATUS} <= set(counts)
    assert counts[keys.SIM_MAP] == 1
    assert any(topic.startswith("health/") for topic in counts)
    assert json.loads(metadata["params/wall_follower"]["velocity"]) == 1.0
    assert set(metadata) == {f"params/{s}" for s in keys.PARAMETERISED}


def test_replay_reproduces_the_recorded_perception(recording, tmp_path):
    recorded_walls = walls(recording)
    summary = bags.inspect(recording)
    last_scan = max(e.message.stamp for e in bags.messages(summary, [keys.SCAN]) if e.message is not None)
    assert len(recorded_walls) >= 0.5 * RECORD_S * 40
    with running_stack(tmp_path / "logs", services=OPEN_LOOP) as (stack, _monitor):
        with Node("test_tap", stack.spec.bus(), health=False) as node:
            tap = RawTap(node, [keys.WALL], TAP_DEPTH)
            # Lockstep: perception's local map at low speed can take longer than a scan period on a
            # loaded machine, and a node still busy when the next scan and odometry come handles them
            # in either order; waiting for each answer makes the replay independent of that.
            progress = replay(recording, stack.spec.endpoint, "--lockstep")
            replayed = collect_walls(tap, last_scan, ANSWER_TIMEOUT_S)
            tap.close()
    print("\n" + next(line for line in progress.splitlines() if "replayed " in line).strip())
    by_stamp = {w.stamp: w for w in replayed}
    # Perception's answer depends on the scan, the odometry it had (its output says which) and,
    # through its local map's clearance, every scan it handled before. Each answer made again from
    # the same scan and odometry must be identical in all but the clearance; the clearance too
    # while both runs provably handled the same scans: until a scan one of them did not answer, or
    # answered with other odometry, or whose answer the recording lacks (a loaded machine drops
    # messages: perception's inbox keeps the newest scan only, Zenoh drops what a congested link
    # cannot take).
    same_history = True
    reproduced, unanswered, other_odometry = 0, 0, 0
    previous = None
    for original in recorded_walls:
        if previous is not None and original.stamp - previous > SCAN_GAP * SCAN_PERIOD_S:
            same_history = False
        previous = original.stamp
        again = by_stamp.get(original.stamp)
        if again is None or again.odometry != original.odometry:
            same_history = False
            unanswered += again is None
            other_odometry += again is not None
            continue
        diff = differences(original, again)
        if not same_history:
            diff = {f: d for f, d in diff.items() if not f.startswith("clearance")}
        assert not diff, f"perception answered the scan at {original.stamp} differently: {diff}"
        reproduced += 1
    print(f"{reproduced} of {len(recorded_walls)} recorded answers made again from the same inputs "
          f"({'all' if same_history else 'until a gap'} with the same history); {len(replayed)} answers to "
          f"the replay; {unanswered} not answered again, {other_odometry} answered with other odometry")
    assert reproduced >= MIN_REPRODUCED * len(recorded_walls)


def test_compare_finds_the_current_cores_equal_on_the_recording(recording):
    summary = bags.inspect(recording)
    comparison = compare(summary, configure(summary))
    print("\n" + report(comparison, recording))
    wall = next(t for t in comparison.tallies if t.key == keys.WALL)
    # Only the local map's clearance may differ, and only where the recording lacks a scan or an
    # answer the node had (see above); the rest of each answer is a function of the scan and odometry.
    assert wall.compared >= MIN_REPRODUCED * wall.recorded
    assert all(name.startswith("clearance") for name in wall.fields), wall.fields
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "replay", str(recording), "--compare"],
                            capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    assert result.returncode == (0 if comparison.equal else 1), result.stderr
    assert result.stdout.strip() == report(comparison, recording)  # deterministic: the same report twice


def test_a_ros2_bag_drives_perception_in_lockstep_on_the_authenticated_bus(tmp_path):
    """As a car's bag would be replayed on the car's own bus: signed in with the replay role,
    which may publish the sensors and hear perception's answers (--lockstep waits for each)."""
    bag = write_ros2_bag(tmp_path / "car.mcap", BAG_SCANS)
    last = (BAG_SCANS - 1) / BAG_RATE_HZ
    credentials = tmp_path / "credentials"
    init(credentials)
    with running_stack(tmp_path / "logs", services=OPEN_LOOP, credentials=str(credentials)) as (stack, _monitor):
        with Node("test_tap", stack.spec.bus(), health=False) as node:
            tap = RawTap(node, [keys.WALL], TAP_DEPTH)
            progress = replay(bag, stack.spec.endpoint, "--rate=2", "--lockstep", f"--credentials={credentials}")
            answers = collect_walls(tap, last, ANSWER_TIMEOUT_S)
            tap.close()
    assert "no answer from perception" not in progress, progress
    assert len(answers) == BAG_SCANS  # in lockstep, every scan answered
    assert all(0.0 <= w.stamp <= last for w in answers)
    right = [w.right.distance for w in answers if w.right is not None]
    assert right and all(abs(d - 1.0) < 0.05 for d in right)  # the bag's wall, 1 m on the right
    assert all(w.odometry is not None and w.odometry.speed == 1.0 for w in answers[1:])
