"""Run-time parameter changes of any service (runtime.params.revised, the
`<service>/params/set` path) and the `racecar param` command line's parsing."""
from __future__ import annotations

import math

import pytest

from racecar.operate.param import UsageError, assignments_to_values, pick
from runtime.params import MuxParams, ParamError, SafetyParams, WallFollowerParams, load, revised
from schemas import ParamsUpdate, WireError, decode

WF = load(WallFollowerParams)


def test_a_revision_changes_only_what_it_names_nested_included():
    new = revised(WF, {"velocity": 1.5, "pursuit": {"lookahead_min": 0.6}})
    assert (new.velocity, new.pursuit.lookahead_min) == (1.5, 0.6)
    assert new.pursuit.lookahead_time == WF.pursuit.lookahead_time and new.side == WF.side
    assert revised(load(SafetyParams), {"seed": {"threshold": 0.4}}).seed.threshold == 0.4


def test_a_dotted_name_is_the_nesting_it_names():
    new = revised(WF, {"pursuit.lookahead_min": 0.6, "pursuit": {"lookahead_time": 0.4}, "recovery.speed": 0.4})
    assert (new.pursuit.lookahead_min, new.pursuit.lookahead_time, new.recovery.speed) == (0.6, 0.4, 0.4)
    assert revised(load(SafetyParams), {"seed.threshold": 0.4}) == revised(load(SafetyParams),
                                                                           {"seed": {"threshold": 0.4}})


@pytest.mark.parametrize("values, field", [({"velocty": 1.0}, "velocty"), ({"velocity": math.nan}, "velocity"),
                                           ({"velocity": "fast"}, "velocity"), ({"side": 0}, "side"),
                                           ({"pursuit": 3}, "pursuit"), ({"controller": "pd"}, "controller"),
                                           ({"pursuit.lookahead": 1.0}, "pursuit.lookahead"),
                                           ({"pursuit": {"lookahead_min": -1}}, "pursuit.lookahead_min")])
def test_a_bad_revision_names_the_field_and_leaves_the_parameters_as_they_were(values, field):
    with pytest.raises(ParamError, match=field.replace(".", r"\.")):
        revised(WF, values)
    assert WF == load(WallFollowerParams)


def test_a_revision_of_the_mux_is_validated_as_a_whole():
    with pytest.raises(ParamError, match="unique"):
        revised(load(MuxParams), {"inputs": [load(MuxParams).inputs[0].model_dump()] * 2})


@pytest.mark.parametrize("payload", [b'{"values": {}}', b'{"values": 3}', b'{}', b'{"values": {"a": 1}, "b": 2}'])
def test_malformed_updates_are_refused_on_the_wire(payload):
    with pytest.raises(WireError):
        decode(ParamsUpdate, payload)


def test_assignments_become_nested_yaml_values():
    assert assignments_to_values(["velocity=1.5", "side=-1", "controller=seed", "pursuit.lookahead_min=0.6",
                                  "pursuit.obstacle_braking=false"]) == {
        "velocity": 1.5, "side": -1, "controller": "seed",
        "pursuit": {"lookahead_min": 0.6, "obstacle_braking": False}}


@pytest.mark.parametrize("bad", [["velocity"], ["=1"], ["pursuit=1", "pursuit.lookahead_min=2"], ["a=[1"]])
def test_bad_assignments_are_usage_errors(bad):
    with pytest.raises(UsageError):
        assignments_to_values(bad)


def test_pick_reads_dotted_names():
    params = WF.model_dump()
    assert pick(params, ["velocity", "pursuit.lookahead_min"]) == {"velocity": 1.0, "pursuit.lookahead_min": 0.56}
    assert pick(params, []) == params
    with pytest.raises(UsageError, match="no parameter"):
        pick(params, ["pursuit.nothing"])
