"""`racecar replay --compare` and the replay's ordering, without a bus: a recording of the pure
cores compares equal; a changed parameter shows as differences, field by field; the report is
deterministic; odometry is replayed in the order the recorded perception paired it."""
from __future__ import annotations

from collections import deque

import pytest

from racecar.cli import main
from racecar.recording import bags
from racecar.recording.replay import Pacer, in_pairing_order, perception_pairing
from racecar.recording.replay_compare import compare, configure, differences, field_name
from runtime import keys
from runtime.params import PerceptionParams, SafetyParams, load
from schemas import Odometry, WallEstimate
from tests.replay_helpers import write_core_recording

pytest.importorskip("mcap")

CORE_S = 3.0  # sim seconds: the car starts, speeds up past the local map's max speed


@pytest.fixture(scope="module")
def core_recording(tmp_path_factory):
    return write_core_recording(tmp_path_factory.mktemp("compare") / "core.mcap", CORE_S)


def test_the_pure_cores_recording_compares_equal(core_recording, capsys):
    assert main(["replay", str(core_recording), "--compare"]) == 0
    out = capsys.readouterr().out
    assert "perception/wall: 120 compared, 120 equal, 0 different" in out
    assert "safety/status: 120 compared, 120 equal, 0 different" in out
    assert out.rstrip().endswith("all equal")
    assert main(["replay", str(core_recording), "--compare"]) == 0
    assert capsys.readouterr().out == out  # the same file, the same report


def test_a_changed_parameter_shows_as_differences(core_recording, tmp_path, capsys):
    changed = tmp_path / "safety.yaml"
    changed.write_text("predictive: {margin: 0.4}\n")  # 0.25 recorded: every stopping distance 0.15 m longer
    assert main(["replay", str(core_recording), "--compare", f"--safety-params={changed}"]) == 1
    out = capsys.readouterr().out
    assert "safety/status: 120 compared, 0 equal, 120 different" in out
    assert "perception/wall: 120 compared, 120 equal, 0 different" in out
    line = next(line for line in out.splitlines() if line.strip().startswith("stop_distance"))
    assert line.split()[1:] == ["120", "0.15"]
    assert "first differing stamps: 0.025 0.050 0.075 0.100 0.125" in out


def test_a_recording_of_the_flat_safety_parameters_is_read_in_their_sections():
    class Older:  # a recording's summary from before each policy had its section in safety.yaml
        def params(self, service):
            return {"controller": "seed", "threshold": 0.7, "margin": 0.3, "stale_timeout": 0.3} \
                if service == "safety" else None

    safety = configure(Older()).safety
    assert (safety.controller, safety.stale_timeout, safety.seed.threshold, safety.predictive.margin) == (
        "seed", 0.3, 0.7, 0.3)
    assert safety.predictive.latency == load(SafetyParams).predictive.latency


def test_a_recording_made_with_other_parameters_differs_from_the_packaged(tmp_path):
    path = write_core_recording(tmp_path / "other.mcap", 1.0,
                                perception=load(PerceptionParams, overrides={"max_fit_range": 2.5}),
                                safety=load(SafetyParams, overrides={"controller": "seed"}))
    summary = bags.inspect(path)
    config = configure(summary)
    assert config.safety.controller == "seed"  # from the recording's metadata
    result = compare(summary, config)
    wall, status = result.tallies
    assert wall.different == wall.compared == 40 and "left.distance" in wall.fields
    assert status.different == 0  # the recording's safety parameters were used


def test_differences_field_by_field():
    a = WallEstimate(stamp=1.0, front_min_range=2.0, odometry=Odometry(stamp=1.0, speed=1.0, steering_angle=0.0))
    b = a.model_copy(update={"front_min_range": 2.5, "odometry": None})
    diff = differences(a, b)
    assert diff["front_min_range"] == 0.5
    assert diff["odometry"] is None and diff["odometry.speed"] is None  # present on one side only
    assert not differences(a, a)
    assert field_name("clearance[3].forward") == "clearance[].forward"


def test_odometry_is_replayed_in_the_order_perception_paired_it(core_recording):
    summary = bags.inspect(core_recording)
    pairing, odometry = perception_pairing(summary)
    recorded = {k: list(v) for k, v in pairing.items()}
    last, checked = None, 0
    for entry in in_pairing_order(bags.messages(summary, [keys.SCAN, keys.ODOM]), pairing, odometry):
        if entry.key == keys.ODOM:
            last = entry.message.stamp
        elif entry.message.stamp in recorded:
            assert recorded[entry.message.stamp][0] == last
            checked += 1
    assert checked == 120


def test_a_pairing_the_recording_reverses_moves_the_odometry():
    def entry(t: int, key: str, stamp: float) -> bags.Entry:
        message = Odometry(stamp=stamp, speed=1.0, steering_angle=0.0) if key == keys.ODOM else \
            WallEstimate(stamp=stamp)  # stands in for a scan: only the stamp matters here
        return bags.Entry(t, key, message)

    # Recorded: scan 1, odom 1 (after it), but perception handled scan 1 with odom 1 (it was busy).
    stream = [entry(0, keys.ODOM, 0.0), entry(1, keys.SCAN, 1.0), entry(2, keys.ODOM, 1.0)]
    odometry = {0.0: stream[0], 1.0: stream[2]}
    out = list(in_pairing_order(stream, {1.0: deque([1.0])}, odometry))
    assert [(e.key, e.message.stamp) for e in out] == [(keys.ODOM, 0.0), (keys.ODOM, 1.0), (keys.SCAN, 1.0)]
    assert out[1].log_time == 1  # moved earlier: due with the scan


def test_the_pacer_divides_recorded_gaps_by_the_rate():
    now = [100.0]
    pacer = Pacer(2.0, clock=lambda: now[0])
    assert pacer.due(5_000_000_000) == 100.0
    assert pacer.due(6_000_000_000) == 100.5
    pacer.hold(0.25)
    assert pacer.due(7_000_000_000) == 101.25
    now[0] = 101.0
    assert pacer.achieved() == pytest.approx(2.0)
