"""`racecar record`: a recording of the running stack is a valid MCAP file with
a JSON Schema for every channel, every message valid against its schema, and
the parameters in effect as metadata."""
from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter

import pytest

from runtime import keys
from runtime.params import LidarParams, load
from schemas import OccupancyMap, decode

mcap_reader = pytest.importorskip("mcap.reader")

DURATION_S = 10.0  # the 10 s run


def test_a_recording_of_the_running_car_validates_against_its_schemas(stack_factory, tmp_path):
    out = tmp_path / "run.mcap"
    with stack_factory() as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].speed > 0.5, 30.0, "the car driving")
        result = subprocess.run([sys.executable, "-m", "racecar.cli", "record", str(out), f"--duration={DURATION_S}",
                                 f"--connect={stack.spec.endpoint}"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    print("\n" + next(line for line in result.stderr.splitlines() if "recorded" in line).strip())
    with open(out, "rb") as f:
        reader = mcap_reader.make_reader(f)
        counts: Counter = Counter()
        for schema, channel, message in reader.iter_messages():
            model = OccupancyMap if channel.topic == keys.SIM_MAP else keys.message_type(channel.topic)
            assert schema.name == model.__name__ and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["title"] == model.__name__
            decode(model, message.data)  # raises if a message does not match its schema
            counts[channel.topic] += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    rate = load(LidarParams).rate_hz
    assert counts[keys.SCAN] >= 0.5 * rate * DURATION_S  # at real time, about rate * duration
    assert {keys.ODOM, keys.DRIVE_OUT, keys.MUX_STATUS, keys.FOLLOWER_STATUS} <= set(counts)
    assert counts[keys.SIM_MAP] == 1
    assert any(topic.startswith("health/") for topic in counts)
    assert json.loads(metadata["params/wall_follower"]["velocity"]) == 1.0
    assert set(metadata) == {f"params/{s}" for s in keys.PARAMETERISED}
