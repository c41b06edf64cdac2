"""Unit tests of `updated()` in services/wall_follower/updates.py: run-time
parameter changes of the wall follower (wall_follower/params)."""
from __future__ import annotations

import pytest
from pydantic import ValidationError

from runtime.params import WallFollowerParams, load
from schemas import FollowerParamsUpdate
from services.wall_follower.updates import updated

WF = load(WallFollowerParams)


def changed_fields(before: WallFollowerParams, after: WallFollowerParams) -> dict[str, set[str]]:
    """Top-level fields that differ, and within `pursuit` the keys that differ."""
    a, b = before.model_dump(), after.model_dump()
    top = {k for k in a if k != "pursuit" and a[k] != b[k]}
    nested = {k for k in a["pursuit"] if a["pursuit"][k] != b["pursuit"][k]}
    return {"top": top, "pursuit": nested}


def test_empty_update_changes_nothing():
    assert updated(WF, FollowerParamsUpdate()) == WF


def test_side_only():
    new = updated(WF, FollowerParamsUpdate(side=1))
    assert isinstance(new, WallFollowerParams)
    assert new.side == 1
    assert changed_fields(WF, new) == {"top": {"side"}, "pursuit": set()}


def test_desired_distance_only():
    new = updated(WF, FollowerParamsUpdate(desired_distance=0.75))
    assert new.desired_distance == 0.75
    assert changed_fields(WF, new) == {"top": {"desired_distance"}, "pursuit": set()}


def test_nested_pursuit_values_change_only_those_keys():
    new = updated(WF, FollowerParamsUpdate(pursuit={"lookahead_min": 0.8, "blind_speed": 0.5}))
    assert new.pursuit.lookahead_min == 0.8
    assert new.pursuit.blind_speed == 0.5
    assert changed_fields(WF, new) == {"top": set(), "pursuit": {"lookahead_min", "blind_speed"}}


def test_combined_partial_update():
    update = FollowerParamsUpdate(side=1, desired_distance=0.6, velocity=1.5, controller="seed",
                                  pursuit={"fillet_radius": 1.2})
    new = updated(WF, update)
    assert (new.side, new.desired_distance, new.velocity, new.controller) == (1, 0.6, 1.5, "seed")
    assert new.pursuit.fillet_radius == 1.2
    assert changed_fields(WF, new) == {"top": {"side", "desired_distance", "velocity", "controller"},
                                       "pursuit": {"fillet_radius"}}


def test_updates_compose_and_do_not_touch_the_input():
    first = updated(WF, FollowerParamsUpdate(pursuit={"lookahead_min": 0.8}))
    second = updated(first, FollowerParamsUpdate(pursuit={"lookahead_time": 0.5}))
    assert second.pursuit.lookahead_min == 0.8  # kept from the first update
    assert second.pursuit.lookahead_time == 0.5
    assert WF == load(WallFollowerParams)  # the original is untouched
    assert WF.pursuit.lookahead_min != 0.8


def test_zero_is_accepted_where_non_negative():
    new = updated(WF, FollowerParamsUpdate(pursuit={"blind_speed": 0.0, "apex_shift": 0.0}))
    assert new.pursuit.blind_speed == 0.0 and new.pursuit.apex_shift == 0.0


def test_update_from_json_payload():
    update = FollowerParamsUpdate.model_validate_json('{"side": 1, "pursuit": {"corner_range": 4}}')
    new = updated(WF, update)
    assert new.side == 1 and new.pursuit.corner_range == 4.0
    assert changed_fields(WF, new) == {"top": {"side"}, "pursuit": {"corner_range"}}


# ------------------------------------------------------------------ invalid


def test_dotted_names_are_the_sections_they_name():
    new = updated(WF, FollowerParamsUpdate(**{"pursuit.lookahead_min": 0.8, "recovery.speed": 0.4}))
    assert (new.pursuit.lookahead_min, new.recovery.speed) == (0.8, 0.4)
    assert changed_fields(WF, new) == {"top": {"recovery"}, "pursuit": {"lookahead_min"}}


@pytest.mark.parametrize("value", [0.0, -0.5])
def test_non_positive_desired_distance_is_refused_naming_it(value):
    with pytest.raises(ValueError, match=r"^desired_distance:"):
        updated(WF, FollowerParamsUpdate(desired_distance=value))


@pytest.mark.parametrize("name", ["gain", "pursuit.gain", "seed"])
def test_an_unknown_name_is_refused_naming_it(name):
    """The message carries any names (the registered followers decide which there are); the
    follower refuses what its parameters do not have."""
    with pytest.raises(ValueError, match=rf"^{name}: Extra inputs are not permitted"):
        updated(WF, FollowerParamsUpdate(**{name: 1.0}))


def test_an_unregistered_controller_is_refused_naming_the_registered_ones():
    with pytest.raises(ValueError, match=r"^controller: 'pd' is not a registered wall follower: one of seed, pursuit"):
        updated(WF, FollowerParamsUpdate(controller="pd"))


@pytest.mark.parametrize("payload", ['{"velocity": [1.0]}', '{"velocity": null}', '[{"velocity": 1.0}]',
                                     '{"pursuit": {"lookahead_min": {"a": {"b": 1}}}}'])
def test_what_is_no_parameter_value_is_refused_by_the_message(payload):
    with pytest.raises(ValidationError):
        FollowerParamsUpdate.model_validate_json(payload)


def test_unknown_pursuit_key_raises_naming_it():
    with pytest.raises(ValueError, match=r"pursuit\.lookahead_minimum"):
        updated(WF, FollowerParamsUpdate(pursuit={"lookahead_minimum": 0.5}))


@pytest.mark.parametrize("value", [-0.1, 0.0])
def test_non_positive_lookahead_min_raises_naming_it(value):
    with pytest.raises(ValueError, match=r"pursuit\.lookahead_min\b"):
        updated(WF, FollowerParamsUpdate(pursuit={"lookahead_min": value}))


@pytest.mark.parametrize("key", ["stop_margin", "min_speed", "blind_speed", "apex_shift", "span_margin",
                                 "processing_latency"])
def test_negative_non_negative_pursuit_values_raise(key):
    with pytest.raises(ValueError, match=rf"pursuit\.{key}"):
        updated(WF, FollowerParamsUpdate(pursuit={key: -0.01}))


def test_invalid_update_raises_a_plain_value_error():
    """The node turns the error into a refusal; it must be a ValueError, not a pydantic error."""
    with pytest.raises(ValueError) as info:
        updated(WF, FollowerParamsUpdate(pursuit={"fillet_radius": -1.0}))
    assert not isinstance(info.value, ValidationError)
    assert str(info.value).startswith("pursuit.fillet_radius:")


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_pursuit_values_are_rejected(value):
    with pytest.raises(ValidationError, match="pursuit"):
        FollowerParamsUpdate(pursuit={"lookahead_min": value})


@pytest.mark.parametrize("value", [0.0, -1.0])
def test_updated_itself_rejects_a_non_positive_desired_distance(value):
    """Even an update that skipped the message's validation is checked when applied."""
    update = FollowerParamsUpdate.model_construct(desired_distance=value)
    with pytest.raises(ValueError, match=r"^desired_distance:"):
        updated(WF, update)
