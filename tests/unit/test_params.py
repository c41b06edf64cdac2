"""Unit tests of racecar/params: packaged YAML, validation errors, whole_steps."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from runtime.params import (
    FILES,
    PARAM_DIR,
    CarParams,
    LidarParams,
    MuxParams,
    ParamError,
    PerceptionParams,
    SafetyParams,
    SimParams,
    WallFollowerParams,
    load,
    whole_steps,
)


def packaged(model) -> dict:
    return yaml.safe_load((PARAM_DIR / FILES[model]).read_text())


def write(tmp_path, name: str, data) -> str:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return str(path)


# ----------------------------------------------------------- packaged files


@pytest.mark.parametrize("model", list(FILES), ids=lambda m: m.__name__)
def test_every_packaged_yaml_loads(model):
    params = load(model)
    assert isinstance(params, model)
    assert params.model_dump() == model.model_validate(packaged(model)).model_dump()


def test_every_yaml_file_is_registered_or_a_profile_of_one():
    on_disk = {p.name for p in PARAM_DIR.glob("*.yaml")}
    assert set(FILES.values()) <= on_disk
    stems = {Path(name).stem: model for model, name in FILES.items()}
    for extra in on_disk - set(FILES.values()):
        stem, _, name = Path(extra).stem.partition("_")
        assert stem in stems and name, f"{extra} is neither a concern's file nor a profile of one"
        assert isinstance(load(stems[stem], name), stems[stem])


def test_realistic_lidar_profile_changes_only_what_it_names():
    ideal, real = load(LidarParams), load(LidarParams, "realistic")
    assert real.noise_std > ideal.noise_std and real.mixed_pixel_probability > 0 and real.grazing_dropout > 0
    assert (real.beams, real.field_of_view, real.rate_hz) == (ideal.beams, ideal.field_of_view, ideal.rate_hz)


def test_an_unknown_profile_is_refused_with_the_known_ones():
    with pytest.raises(ParamError, match="profiles: realistic"):
        load(LidarParams, "glossy")


def test_packaged_values_hang_together():
    car, lidar, sim = load(CarParams), load(LidarParams), load(SimParams)
    assert car.rear_axle_to_front == pytest.approx(car.length - car.rear_axle_to_back)
    assert 0 < car.lidar_x < car.rear_axle_to_front  # the LiDAR is on the car
    assert lidar.angle_min == pytest.approx(-math.radians(135))
    assert lidar.angle_increment == pytest.approx(math.radians(0.25))
    assert lidar.range_min < lidar.range_max
    # the sim's periods are whole physics steps, as sim.yaml promises
    assert whole_steps(1 / lidar.rate_hz, sim.physics_dt, "scan period") == 5
    assert whole_steps(sim.clock_period, sim.physics_dt, "clock period") == 2
    mux = load(MuxParams)
    assert all(i.timeout > mux.heartbeat_period for i in mux.inputs)
    assert load(WallFollowerParams).side in (-1, 1)
    pp = load(PerceptionParams)
    assert pp.window_near < pp.window_far
    assert load(SafetyParams).seed.front_half_angle == pytest.approx(pp.front_half_angle)


def test_params_are_frozen():
    car = load(CarParams)
    with pytest.raises(ValidationError):
        car.wheelbase = 1.0  # type: ignore[misc]


# --------------------------------------------------------------- overrides


def test_overrides_apply():
    car = load(CarParams, overrides={"model": "kinematic", "wheelbase": 0.33, "max_speed": 2.0})
    assert car.wheelbase == 0.33 and car.max_speed == 2.0
    assert car.width == load(CarParams).width


def test_none_overrides_are_skipped():
    assert load(CarParams, overrides={"wheelbase": None}) == load(CarParams)


def test_bad_override_names_file_and_field():
    with pytest.raises(ParamError) as exc:
        load(CarParams, overrides={"wheelbase": -0.3})
    msg = str(exc.value)
    assert msg.startswith("car.yaml: wheelbase: ")
    assert "greater than 0" in msg


# -------------------------------------------------------------- bad values


@pytest.mark.parametrize(
    "model,field,value",
    [
        (CarParams, "wheelbase", -0.325),
        (CarParams, "max_speed", 0.0),
        (CarParams, "wheelbase", "long"),
        (CarParams, "lidar_x", float("inf")),
        (CarParams, "rear_axle_to_back", -0.1),
        (LidarParams, "beams", 1),
        (LidarParams, "field_of_view", 7.0),
        (LidarParams, "noise_std", float("nan")),
        (PerceptionParams, "window_far", 4.0),
        (PerceptionParams, "min_points", 1),
        (WallFollowerParams, "side", 0),
        (WallFollowerParams, "kp", float("nan")),
        (SafetyParams, "stale_timeout", 0.0),
        (SafetyParams, "seed", {"threshold": 0.0, "front_half_angle": 0.5}),
        (SafetyParams, "controller", "threshold"),
        (WallFollowerParams, "controller", "seed_pd"),
        (WallFollowerParams, "pursuit", {"lookahead_min": -0.5}),
        (MuxParams, "inputs", [{"name": "teleop", "key": "a", "priority": 1, "timeout": 0.2},
                               {"name": "teleop", "key": "b", "priority": 2, "timeout": 0.2}]),
        (MuxParams, "inputs", [{"name": "autopilot", "key": "a", "priority": 1, "timeout": 0.2}]),
        (SimParams, "truth_fan_beams", 2),
        (SimParams, "course", ["not", "a", "string"]),
    ],
)
def test_bad_value_names_file_and_field(tmp_path, model, field, value):
    data = packaged(model)
    data[field] = value
    path = write(tmp_path, "custom_" + FILES[model], data)
    with pytest.raises(ParamError) as exc:
        load(model, path)
    msg = str(exc.value)
    assert msg.startswith(f"custom_{FILES[model]}: {field}")


def test_a_file_of_your_own_may_give_only_some_values(tmp_path):
    data = packaged(CarParams)
    del data["lidar_x"]
    car = load(CarParams, write(tmp_path, "car.yaml", {**data, "max_speed": 3.0}))
    assert car.max_speed == 3.0 and car.lidar_x == load(CarParams).lidar_x


def test_nested_values_merge_over_the_packaged_ones(tmp_path):
    mine = load(WallFollowerParams, write(tmp_path, "gains.yaml", {"pursuit": {"lookahead_min": 0.9}}))
    assert mine.pursuit.lookahead_min == 0.9
    assert mine.pursuit.fillet_radius == load(WallFollowerParams).pursuit.fillet_radius


def test_duplicate_mux_input_message():
    inputs = [{"name": name, "key": f"drive/{k}", "priority": k, "timeout": 0.2}
              for k, name in enumerate(["nav_0", "safety", "nav_0"])]
    with pytest.raises(ParamError, match="each name must be unique"):
        load(MuxParams, overrides={"inputs": inputs})


@pytest.mark.parametrize("what", ["key", "priority"])
def test_mux_inputs_need_their_own_key_and_priority(what):
    inputs = [{"name": "nav_0", "key": "drive/nav_0", "priority": 1, "timeout": 0.2},
              {"name": "safety", "key": "drive/safety", "priority": 2, "timeout": 0.2}]
    inputs[1][what] = inputs[0][what]
    with pytest.raises(ParamError, match=f"each {what} must be unique"):
        load(MuxParams, overrides={"inputs": inputs})


def test_param_error_is_a_value_error():
    assert issubclass(ParamError, ValueError)


# ------------------------------------------------------------- unknown keys


def test_unknown_key_in_file_rejected(tmp_path):
    data = packaged(CarParams)
    data["wheelbaze"] = 0.3
    with pytest.raises(ParamError, match=r"typo\.yaml: wheelbaze: Extra inputs are not permitted"):
        load(CarParams, write(tmp_path, "typo.yaml", data))


def test_unknown_override_rejected():
    with pytest.raises(ParamError, match="safety.yaml: distance"):
        load(SafetyParams, overrides={"distance": 1.0})


# ---------------------------------------------------------- unreadable files


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    with pytest.raises(ParamError) as exc:
        load(CarParams, path)
    assert str(path) in str(exc.value)
    assert "cannot read" in str(exc.value)


def test_directory_is_unreadable(tmp_path):
    with pytest.raises(ParamError, match="cannot read"):
        load(CarParams, tmp_path)


def test_invalid_yaml(tmp_path):
    path = write(tmp_path, "broken.yaml", "wheelbase: [0.3,\n  max_speed: 4")
    with pytest.raises(ParamError) as exc:
        load(CarParams, path)
    assert "broken.yaml" in str(exc.value) and "not valid YAML" in str(exc.value)


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "42\n", "just a string\n"])
def test_non_mapping_yaml(tmp_path, text):
    path = write(tmp_path, "list.yaml", text)
    with pytest.raises(ParamError) as exc:
        load(CarParams, path)
    assert "list.yaml" in str(exc.value)
    assert "expected a mapping" in str(exc.value)


def test_empty_file_means_the_packaged_values(tmp_path):
    path = write(tmp_path, "empty.yaml", "# nothing here\n")
    assert load(SafetyParams, path) == load(SafetyParams)


def test_empty_file_with_overrides_loads(tmp_path):
    path = write(tmp_path, "empty.yaml", "")
    params = load(SafetyParams, path, overrides={"seed": {"threshold": 0.7, "front_half_angle": 0.4}})
    seed = load(SafetyParams).seed.model_copy(update={"threshold": 0.7, "front_half_angle": 0.4})
    assert params == load(SafetyParams).model_copy(update={"seed": seed})


def test_own_file_is_used(tmp_path):
    data = packaged(CarParams)
    data["max_speed"] = 2.5
    assert load(CarParams, write(tmp_path, "mine.yaml", data)).max_speed == 2.5


# -------------------------------------------------------------- whole_steps


@pytest.mark.parametrize("period,dt,steps", [(0.025, 0.005, 5), (0.01, 0.005, 2), (0.005, 0.005, 1),
                                             (1.0, 0.001, 1000), (0.1, 0.01, 10)])
def test_whole_steps(period, dt, steps):
    assert whole_steps(period, dt, "x") == steps


@pytest.mark.parametrize("period,dt", [(0.0123, 0.005), (0.0026, 0.005), (0.001, 0.005), (0.0, 0.005), (0.0075, 0.005)])
def test_whole_steps_rejects_fractions(period, dt):
    with pytest.raises(ParamError) as exc:
        whole_steps(period, dt, "scan period")
    assert "scan period" in str(exc.value)
    assert "whole number of physics steps" in str(exc.value)


def test_a_new_wheelbase_on_the_single_track_car_asks_for_its_axles():
    """The packaged car is single-track: its axles must add up to a wheelbase given on its own."""
    with pytest.raises(ParamError, match="not the wheelbase 0.33"):
        load(CarParams, overrides={"wheelbase": 0.33})
