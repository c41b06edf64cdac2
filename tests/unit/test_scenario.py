"""Unit tests of racecar/evaluation/scenario.py (scenario files: validation, parameter
resolution, the map spec) and racecar/evaluation/metrics.py (`scenario_metrics`, `reached`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from racecar.evaluation.metrics import STOPPED_SPEED, reached, scenario_metrics
from racecar.evaluation.scenario import LoadedScenario, ScenarioError, load_scenario
from racecar.fleet.scenario import fleet_world, is_fleet_file, load_fleet
from runtime.params import CarParams, SafetyParams, WallFollowerParams, load
from schemas import VehicleState
from services.sim.courses import COURSES
from services.sim.geometry import Footprint, Pose
from services.sim.maps import load_map
from services.sim.world import World

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"

VALID = """\
map: builtin:u_course
start: {x: 1.5, y: 1.0, yaw: 0.1}
follower: {side: 1, velocity: 2.0, desired_distance: 0.8}
safety: {seed: {threshold: 0.7}}
obstacles: [{x: 3.0, y: 1.0, radius: 0.15}, {x: 5.0, y: 1.2, radius: 0.2}]
end: {x: 2.5, y: 5.0, radius: 1.0}
time_limit: 120
seed: 7
"""

MINIMAL = """\
map: builtin:straight_wall
start: {x: 0.0, y: 1.0}
time_limit: 20
"""


def write(tmp_path: Path, text: str, name: str = "run.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def replace_line(text: str, key: str, line: str | None) -> str:
    """`text` with the top-level line for `key` replaced by `line` (None: removed)."""
    out = [(line if line is not None else None) if ln.startswith(f"{key}:") else ln for ln in text.splitlines()]
    return "\n".join(ln for ln in out if ln is not None) + "\n"


# ------------------------------------------------------------------- valid


def test_valid_scenario_loads_and_resolves_params(tmp_path):
    loaded = load_scenario(write(tmp_path, VALID))
    assert isinstance(loaded, LoadedScenario)
    s = loaded.scenario
    assert (s.start.x, s.start.y, s.start.yaw) == (1.5, 1.0, 0.1)
    assert [(o.x, o.y, o.radius) for o in s.obstacles] == [(3.0, 1.0, 0.15), (5.0, 1.2, 0.2)]
    assert (s.end.x, s.end.y, s.end.radius) == (2.5, 5.0, 1.0)
    assert s.time_limit == 120 and s.seed == 7
    # follower and safety: the scenario's values over the packaged defaults
    defaults_f, defaults_s = load(WallFollowerParams), load(SafetyParams)
    assert isinstance(loaded.follower, WallFollowerParams) and isinstance(loaded.safety, SafetyParams)
    assert (loaded.follower.side, loaded.follower.velocity, loaded.follower.desired_distance) == (1, 2.0, 0.8)
    assert loaded.follower.kp == defaults_f.kp and loaded.follower.kd == defaults_f.kd
    assert loaded.safety.seed.threshold == 0.7
    assert loaded.safety.seed.front_half_angle == defaults_s.seed.front_half_angle
    assert loaded.safety.predictive == defaults_s.predictive
    assert loaded.map_spec == "builtin:u_course"
    assert loaded.path == tmp_path / "run.yaml"


def test_minimal_scenario_uses_defaults(tmp_path):
    loaded = load_scenario(write(tmp_path, MINIMAL))
    s = loaded.scenario
    assert s.start.yaw == 0.0 and s.seed == 0
    assert s.obstacles is None  # None: the course's own obstacles are used
    assert s.end is None
    assert loaded.follower == load(WallFollowerParams)
    assert loaded.safety == load(SafetyParams)
    assert loaded.map_spec == "builtin:straight_wall"


def test_empty_obstacle_list_is_kept_apart_from_none(tmp_path):
    loaded = load_scenario(write(tmp_path, MINIMAL + "obstacles: []\n"))
    assert loaded.scenario.obstacles == []


def write_map(directory: Path, name: str = "room") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    px = np.full((20, 30), 254, dtype=np.uint8)
    px[[0, -1], :] = 0
    px[:, [0, -1]] = 0
    Image.fromarray(px).save(directory / f"{name}.pgm")
    path = directory / f"{name}.yaml"
    path.write_text(f"image: {name}.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    return path


def test_map_path_is_resolved_relative_to_the_scenario(tmp_path, monkeypatch):
    write_map(tmp_path / "maps")
    scen_dir = tmp_path / "scenarios"
    scen_dir.mkdir()
    text = replace_line(MINIMAL, "map", "map: ../maps/room.yaml")
    monkeypatch.chdir(tmp_path / "maps")  # not relative to the working directory
    loaded = load_scenario(write(scen_dir, text))
    spec = loaded.map_spec
    assert Path(spec).is_absolute()
    assert Path(spec) == (tmp_path / "maps" / "room.yaml").resolve()
    assert ".." not in Path(spec).parts
    grid = load_map(spec).static
    assert grid.occupied.shape == (20, 30)


def test_absolute_map_path(tmp_path):
    map_path = write_map(tmp_path / "elsewhere")
    loaded = load_scenario(write(tmp_path, replace_line(MINIMAL, "map", f"map: {map_path}")))
    assert Path(loaded.map_spec) == map_path.resolve()


ONE_CAR = [p for p in sorted(SCENARIO_DIR.glob("*.yaml")) if not is_fleet_file(p)]
FLEETS = [p for p in sorted(SCENARIO_DIR.glob("*.yaml")) if is_fleet_file(p)]


@pytest.mark.parametrize("path", FLEETS, ids=lambda p: p.name)
def test_committed_fleet_scenarios_load_with_every_car_clear(path):
    fleet = fleet_world(load_fleet(path))  # starts clear of the walls and of each other, or ScenarioError
    assert len(fleet.cars) >= 2 and all(gap > 0.0 for gap in fleet.closest.values())


@pytest.mark.parametrize("path", ONE_CAR, ids=lambda p: p.name)
def test_committed_example_scenarios_load(path):
    loaded = load_scenario(path)
    assert loaded.scenario.time_limit > 0
    spec = loaded.map_spec
    if spec.startswith("builtin:"):
        assert spec[len("builtin:"):] in COURSES
    else:
        assert Path(spec).is_file()
    loaded_map = load_map(spec)
    # the start pose is clear of the map and of the obstacles
    car = load(CarParams)
    fp = Footprint(-car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2)
    s = loaded.scenario
    world = loaded_map.world() if s.obstacles is None else World(
        loaded_map.static, [(o.x, o.y, o.radius) for o in s.obstacles])
    assert world.contact(Pose(s.start.x, s.start.y, s.start.yaw), fp) is None


def test_there_are_committed_examples():
    assert len(list(SCENARIO_DIR.glob("*.yaml"))) >= 4


# ----------------------------------------------------------------- invalid


def expect_error(tmp_path: Path, text: str, *fragments: str, name: str = "bad.yaml") -> str:
    path = write(tmp_path, text, name)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    message = str(exc.value)
    assert message.startswith(f"{name}: "), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_missing_map(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "map", None), "map: Field required")


def test_empty_map(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "map", 'map: ""'), "map:")


def test_missing_time_limit(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "time_limit", None), "time_limit: Field required")


def test_missing_start(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "start", None), "start: Field required")


@pytest.mark.parametrize("value", ["0", "-5", ".inf", ".nan", "soon"])
def test_time_limit_must_be_positive_and_finite(tmp_path, value):
    expect_error(tmp_path, replace_line(MINIMAL, "time_limit", f"time_limit: {value}"), "time_limit: ")


@pytest.mark.parametrize("side", ["2", "0", "left"])
def test_follower_side(tmp_path, side):
    expect_error(tmp_path, MINIMAL + f"follower: {{side: {side}}}\n", "follower.side")


def test_follower_unknown_key(tmp_path):
    expect_error(tmp_path, MINIMAL + "follower: {speed: 2.0}\n", "follower.speed")


def test_follower_desired_distance_positive(tmp_path):
    expect_error(tmp_path, MINIMAL + "follower: {desired_distance: 0}\n", "follower.desired_distance")


def test_unknown_top_level_key(tmp_path):
    expect_error(tmp_path, MINIMAL + "speed: 3\n", "speed: Extra inputs are not permitted")


def test_negative_obstacle_radius(tmp_path):
    text = MINIMAL + "obstacles: [{x: 1.0, y: 1.0, radius: 0.1}, {x: 2.0, y: 1.0, radius: 0.2}]\n"
    load_scenario(write(tmp_path, text, "ok.yaml"))
    expect_error(tmp_path, MINIMAL + "obstacles: [{x: 1.0, y: 1.0, radius: -0.1}]\n", "obstacles.0.radius")
    expect_error(tmp_path, text.replace("radius: 0.2", "radius: 0"), "obstacles.1.radius")


def test_end_missing_y(tmp_path):
    expect_error(tmp_path, MINIMAL + "end: {x: 5.0, radius: 1.0}\n", "end.y: Field required")


def test_start_non_finite(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "start", "start: {x: .nan, y: 1.0}"), "start.x")


def test_safety_unknown_parameter(tmp_path):
    expect_error(tmp_path, MINIMAL + "safety: {treshold: 0.5}\n", "safety.treshold")


@pytest.mark.parametrize("value", ["-0.5", "0"])
def test_safety_threshold_must_be_positive(tmp_path, value):
    message = expect_error(tmp_path, MINIMAL + f"safety: {{seed: {{threshold: {value}}}}}\n", "safety.seed.threshold")
    assert "safety.yaml" not in message  # reported against the scenario, not the packaged file


@pytest.mark.parametrize("section, controller", [("follower", "pd"), ("safety", "threshold")])
def test_an_unknown_controller_is_refused_naming_the_registered_ones(tmp_path, section, controller):
    message = expect_error(tmp_path, MINIMAL + f"{section}: {{controller: {controller}}}\n",
                           f"{section}.controller: '{controller}' is not a registered")
    assert ("seed, pursuit" if section == "follower" else "seed, predictive") in message


def test_a_follower_section_may_set_its_controller_tuning(tmp_path):
    loaded = load_scenario(write(tmp_path, MINIMAL + "follower: {controller: seed, pursuit: {lookahead_min: 0.7}}\n"))
    assert loaded.follower.controller == "seed" and loaded.follower.pursuit.lookahead_min == 0.7
    expect_error(tmp_path, MINIMAL + "follower: {pursuit: {lookahead: 0.7}}\n", "follower.pursuit.lookahead: Extra")


def test_safety_not_a_mapping(tmp_path):
    expect_error(tmp_path, MINIMAL + "safety: 0.5\n", "safety")


def test_map_file_that_does_not_exist(tmp_path):
    expect_error(tmp_path, replace_line(MINIMAL, "map", "map: maps/none.yaml"), "map: ", "none.yaml")


def test_map_that_is_a_directory(tmp_path):
    (tmp_path / "maps.yaml").mkdir()
    expect_error(tmp_path, replace_line(MINIMAL, "map", "map: maps.yaml"), "map: ")


def test_negative_seed_is_rejected(tmp_path):
    expect_error(tmp_path, MINIMAL + "seed: -1\n", "seed")


def test_an_accepted_map_file_can_be_loaded(tmp_path):
    source = write_map(tmp_path / "maps")
    source.rename(tmp_path / "maps" / "room.YAML")
    try:
        loaded = load_scenario(write(tmp_path, replace_line(MINIMAL, "map", "map: maps/room.YAML")))
    except ScenarioError:
        return  # rejecting it would be fine too
    assert load_map(loaded.map_spec).static.occupied.shape == (20, 30)


def test_unknown_builtin_course(tmp_path):
    message = expect_error(tmp_path, replace_line(MINIMAL, "map", "map: builtin:nope"), "map: ", "'nope'")
    for name in COURSES:
        assert name in message


@pytest.mark.parametrize("text", ["- map: builtin:u_course\n- time_limit: 5\n", "just a string\n", "42\n"])
def test_file_that_is_not_a_mapping(tmp_path, text):
    expect_error(tmp_path, text, "mapping")


def test_empty_file_names_the_first_missing_field(tmp_path):
    expect_error(tmp_path, "", "map: Field required")


def test_invalid_yaml(tmp_path):
    expect_error(tmp_path, "map: builtin:u_course\nstart: {x: 1.0, y: [\n", "not valid YAML")


def test_unreadable_path(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ScenarioError) as exc:
        load_scenario(missing)
    message = str(exc.value)
    assert message.startswith(str(missing)) and "cannot read" in message
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path)  # a directory


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


# ----------------------------------------------------------------- metrics


def state(stamp: float, x: float = 0.0, y: float = 0.0, speed: float = 1.0, collided: bool = False,
          distance: float = 0.0, right: float | None = None, left: float | None = None,
          mit_right: float | None = None, mit_left: float | None = None, clearance: float | None = None,
          paused: bool = False) -> VehicleState:
    return VehicleState(stamp=stamp, x=x, y=y, yaw=0.0, speed=speed, steering_angle=0.0, collided=collided,
                        distance_driven=distance, wall_distance_left=left, wall_distance_right=right,
                        obstacle_clearance=clearance, mit_mean_abs_y_left=mit_left,
                        mit_mean_abs_y_right=mit_right, paused=paused)


def run_states() -> list[VehicleState]:
    return [
        state(0.0, x=0.0, distance=0.0, right=1.2, mit_right=1.1, left=3.0, mit_left=2.0),
        state(0.5, x=0.5, distance=0.5, right=0.9, mit_right=0.7, clearance=2.0),
        state(1.0, x=1.0, distance=1.0, right=None, mit_right=None, clearance=0.75),
        state(1.5, x=1.5, distance=1.5, right=1.5, mit_right=1.3, clearance=1.25),
        state(2.0, x=2.0, distance=2.0123456, right=1.0, mit_right=1.0),
    ]


def test_scenario_metrics_on_a_run():
    m = scenario_metrics(run_states(), side=-1, desired_distance=1.0, end=(5.0, 0.0, 1.0),
                         realtime_factor=0.98765, late_commands=3)
    assert m["reached_end"] is False
    assert m["collided"] is False
    assert m["time_s"] == 2.0
    assert m["distance_m"] == 2.012
    # right-wall errors 0.2, -0.1, 0.5, 0.0 (the sample with no wall is skipped)
    assert m["mean_abs_error_m"] == pytest.approx(0.2, abs=1e-4)
    assert m["max_abs_error_m"] == pytest.approx(0.5, abs=1e-4)
    # MIT loss: mean |mit_right - d| = (0.1 + 0.3 + 0.3 + 0.0) / 4
    assert m["mit_loss_m"] == pytest.approx(0.175, abs=1e-4)
    assert m["min_obstacle_clearance_m"] == 0.75
    assert m["stopped"] is False
    assert m["realtime_factor"] == 0.988
    assert m["late_commands"] == 3
    assert set(m) == {"reached_end", "collided", "time_s", "distance_m", "mean_abs_error_m", "max_abs_error_m",
                      "mit_loss_m", "min_obstacle_clearance_m", "stopped", "realtime_factor", "late_commands"}


def test_scenario_metrics_uses_the_followed_side():
    m = scenario_metrics(run_states(), side=1, desired_distance=1.0, end=None, realtime_factor=None,
                         late_commands=None)
    # left: only the first sample has a wall (3.0) and an MIT measure (2.0)
    assert m["mean_abs_error_m"] == pytest.approx(2.0) and m["max_abs_error_m"] == pytest.approx(2.0)
    assert m["mit_loss_m"] == pytest.approx(1.0)
    assert m["reached_end"] is False
    assert m["realtime_factor"] is None and m["late_commands"] is None


def test_scenario_metrics_reached_end_and_stopped():
    states = run_states() + [state(2.5, x=4.3, y=0.5, speed=0.0, distance=4.4)]
    m = scenario_metrics(states, -1, 1.0, end=(5.0, 0.0, 1.0), realtime_factor=1.0, late_commands=0)
    assert m["reached_end"] is True
    assert m["stopped"] is True
    assert m["time_s"] == 2.5 and m["distance_m"] == 4.4
    # reached at some point counts, even if the car drove on
    states.append(state(3.0, x=7.0, speed=1.0, distance=7.0))
    m = scenario_metrics(states, -1, 1.0, end=(5.0, 0.0, 1.0), realtime_factor=1.0, late_commands=0)
    assert m["reached_end"] is True and m["stopped"] is False


def test_scenario_metrics_collision_is_not_stopped():
    states = run_states() + [state(2.1, x=2.1, speed=0.0, collided=True, distance=2.1)]
    m = scenario_metrics(states, -1, 1.0, end=None, realtime_factor=1.0, late_commands=0)
    assert m["collided"] is True
    assert m["stopped"] is False


def test_scenario_metrics_stopped_threshold():
    for speed, stopped in ((0.0, True), (STOPPED_SPEED / 2, True), (-STOPPED_SPEED / 2, True),
                           (2 * STOPPED_SPEED, False), (-0.5, False)):
        m = scenario_metrics([state(1.0, speed=speed)], -1, 1.0, None, None, None)
        assert m["stopped"] is stopped, speed


def test_scenario_metrics_with_no_samples():
    m = scenario_metrics([], -1, 1.0, end=(0.0, 0.0, 1.0), realtime_factor=None, late_commands=None)
    assert m["reached_end"] is False and m["collided"] is False and m["stopped"] is False
    assert m["time_s"] == 0.0 and m["distance_m"] == 0.0
    assert m["mean_abs_error_m"] is None and m["max_abs_error_m"] is None
    assert m["mit_loss_m"] is None and m["min_obstacle_clearance_m"] is None


def test_scenario_metrics_negative_clearance_and_rounding():
    states = [state(0.1, clearance=0.123456), state(0.2, clearance=-0.0312345), state(0.3, right=1.0000444)]
    m = scenario_metrics(states, -1, 1.0, None, 2.71828, 0)
    assert m["min_obstacle_clearance_m"] == -0.0312
    assert m["mean_abs_error_m"] == 0.0 and m["max_abs_error_m"] == 0.0
    assert m["realtime_factor"] == 2.718


def test_scenario_metrics_skips_paused_samples_for_wall_error():
    states = [state(0.0, right=5.0, paused=True), state(0.5, right=1.1), state(1.0, right=1.3)]
    m = scenario_metrics(states, -1, 1.0, None, None, None)
    assert m["mean_abs_error_m"] == pytest.approx(0.2) and m["max_abs_error_m"] == pytest.approx(0.3)


def test_scenario_metrics_skips_paused_samples_for_mit_loss():
    states = [state(0.5, right=1.1, mit_right=1.1), state(1.0, right=1.3, mit_right=1.3),
              state(1.0, right=1.3, mit_right=1.3, paused=True)]  # the pause re-publishes the last state
    m = scenario_metrics(states, -1, 1.0, None, None, None)
    assert m["mean_abs_error_m"] == pytest.approx(0.2)
    assert m["mit_loss_m"] == pytest.approx(0.2)


def test_reached():
    end = (5.0, 1.0, 0.5)
    assert reached(state(0.0, x=5.0, y=1.0), end)
    assert reached(state(0.0, x=5.5, y=1.0), end)  # on the circle
    assert reached(state(0.0, x=5.0 + 0.3, y=1.0 - 0.4), end)  # 0.5 away
    assert not reached(state(0.0, x=5.0 + 0.31, y=1.0 - 0.4), end)
    assert not reached(state(0.0, x=0.0, y=0.0), end)
    assert not reached(state(0.0, x=5.0, y=1.0 + 0.5 + 1e-9), end)


def test_scenarios_see_the_realistic_lidar_unless_they_ask_for_the_packaged_one(tmp_path):
    from runtime.params import LidarParams, load
    assert load_scenario(write(tmp_path, MINIMAL)).lidar_spec == "realistic"
    clean = load_scenario(write(tmp_path, MINIMAL + "lidar: packaged\n", "clean.yaml"))
    assert clean.lidar_spec == "packaged"
    assert load(LidarParams, clean.lidar_spec) == load(LidarParams)
    assert load(LidarParams, "realistic") != load(LidarParams)
