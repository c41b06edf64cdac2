"""A controller is one module and one registration (runtime/registry.py): a toy wall follower
(constant steering) and a toy safety policy (a stop for anything nearer than a distance, all
round) are registered here, and nowhere else, and the parameters, the services' command lines,
the scenario files, the in-process closed loop and the safety node's core take them; an unknown
name is refused, naming the registered ones, never sent to a default."""
from __future__ import annotations

import argparse

import numpy as np
import pytest
from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from racecar.evaluation.closed_loop import run_loop
from racecar.evaluation.scenario import ScenarioError, load_scenario
from runtime.params import (
    FILES,
    CarParams,
    LidarParams,
    ParamError,
    Params,
    SafetyParams,
    WallFollowerParams,
    load,
    revised,
)
from schemas import FollowerMode, FollowerParamsUpdate, LaserScan, WallEstimate
from services.safety import node as safety_node
from services.safety.assessment import Assessment, Motion
from services.safety.core import SafetyCore
from services.safety.policies import POLICIES, make_policy
from services.sim.courses import get_course
from services.wall_follower import node as follower_node
from services.wall_follower.followers import FOLLOWERS, make_follower
from services.wall_follower.plan import Plan
from services.wall_follower.updates import updated

CAR, LIDAR = load(CarParams), load(LidarParams)


# ------------------------------------------------------------------ the toys: a module's worth each
class ConstantParams(Params):
    """The toy follower's tuning: wall_follower.yaml's `constant` section."""

    steering: float = Field(0.1, ge=-0.34, le=0.34)  # rad, within the car's steering limit


class Constant:
    """Steers one angle at the follower's velocity, whatever the walls."""

    def __init__(self, params: WallFollowerParams, _car: CarParams) -> None:
        self.params = params

    def update(self, _estimate: WallEstimate) -> Plan:
        return Plan(self.params.velocity, self.params.constant.steering, None, None, FollowerMode.FOLLOW)


class NearestParams(Params):
    """The toy policy's tuning: safety.yaml's `nearest` section."""

    distance: float = Field(gt=0.0)  # m, a return nearer than this, anywhere, stops the car


class Nearest:
    """Stops while any return, all round, is nearer than `distance`."""

    def __init__(self, params: SafetyParams, _car: CarParams, _scan_period: float) -> None:
        self.params = params.nearest

    def assess(self, _stamp: float, _angles: np.ndarray, ranges: np.ndarray, _moving: Motion,
               _time_increment: float = 0.0) -> Assessment:
        nearest = None if np.isnan(ranges).all() else float(np.nanmin(ranges))
        engaged = nearest is not None and nearest < self.params.distance
        return Assessment(engaged, f"a return at {nearest} m" if engaged else "clear", nearest)

    def stale(self, _stamp: float) -> None:
        """Nothing remembered."""


@pytest.fixture
def toys():
    """The two toys registered for one test: the registration is all it takes."""
    FOLLOWERS.register("constant", Constant, ConstantParams)
    POLICIES.register("nearest", Nearest, NearestParams)
    yield
    FOLLOWERS.unregister("constant")
    POLICIES.unregister("nearest")


def parser(service) -> argparse.ArgumentParser:
    built = argparse.ArgumentParser(exit_on_error=False)
    service.add_arguments(built)
    return built


def scan(ranges: np.ndarray) -> LaserScan:
    return LaserScan(stamp=1.0, angle_min=LIDAR.angle_min, angle_max=LIDAR.angle_min + LIDAR.angle_increment *
                     (LIDAR.beams - 1), angle_increment=LIDAR.angle_increment, scan_time=1.0 / LIDAR.rate_hz,
                     range_min=LIDAR.range_min, range_max=LIDAR.range_max, ranges=ranges.tolist())


# ------------------------------------------------------------------ the choices
@pytest.mark.usefixtures("toys")
def test_a_registered_controller_is_a_choice_of_the_parameters_and_of_the_command_lines():
    assert WallFollowerParams.controllers() == ("seed", "pursuit", "constant")
    assert SafetyParams.controllers() == ("seed", "predictive", "nearest")
    schema = WallFollowerParams.model_json_schema()
    assert schema["properties"]["controller"]["enum"] == ["seed", "pursuit", "constant"]
    assert schema["properties"]["constant"]["properties"]["steering"]["maximum"] == 0.34
    assert SafetyParams.model_json_schema()["properties"]["controller"]["enum"] == ["seed", "predictive", "nearest"]
    assert parser(follower_node).parse_args(["--controller", "constant"]).controller == "constant"
    assert parser(safety_node).parse_args(["--controller", "nearest"]).controller == "nearest"


def test_an_unregistered_controller_is_no_choice():
    assert "constant" not in WallFollowerParams.controllers() and "nearest" not in SafetyParams.controllers()
    with pytest.raises(argparse.ArgumentError, match="invalid choice: 'constant'"):
        parser(follower_node).parse_args(["--controller", "constant"])


# ------------------------------------------------------------------ the YAML sections
@pytest.mark.usefixtures("toys")
def test_its_yaml_section_is_validated_by_its_tuning_model(tmp_path):
    mine = tmp_path / "mine.yaml"
    mine.write_text("controller: constant\nconstant: {steering: -0.2}\n")
    params = load(WallFollowerParams, mine)
    assert params.tuning == params.constant == ConstantParams(steering=-0.2)
    assert params.pursuit == load(WallFollowerParams).pursuit  # the other sections as packaged
    assert load(WallFollowerParams, overrides={"controller": "constant"}).constant.steering == 0.1  # its defaults
    for section, error in (("{steering: 1.0}", "constant.steering: Input should be less than or equal to 0.34"),
                           ("{steer: 0.1}", "constant.steer: Extra inputs are not permitted")):
        mine.write_text(f"controller: constant\nconstant: {section}\n")
        with pytest.raises(ParamError, match=f"^mine.yaml: {error}"):
            load(WallFollowerParams, mine)
    policy = load(SafetyParams, overrides={"controller": "nearest", "nearest": {"distance": 0.4}})
    assert policy.tuning == NearestParams(distance=0.4)
    with pytest.raises(ParamError, match=r"^safety.yaml: nearest.distance: Field required"):
        load(SafetyParams, overrides={"controller": "nearest"})  # no default: the file must give it


class OrderedParams(Params):
    """A tuning with a check of its own, of a kind pydantic does not know."""

    low: float = 0.0
    high: float = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> "OrderedParams":
        if self.low > self.high:
            raise PydanticCustomError("unordered", "low {low} above high {high}", {"low": self.low, "high": self.high})
        return self


def test_a_tuning_model_s_own_check_is_reported_under_its_section():
    FOLLOWERS.register("ordered", Constant, OrderedParams)
    try:
        with pytest.raises(ParamError, match=r"^wall_follower.yaml: ordered: low 2.0 above high 1.0$"):
            load(WallFollowerParams, overrides={"controller": "ordered", "ordered": {"low": 2.0}})
    finally:
        FOLLOWERS.unregister("ordered")


@pytest.mark.usefixtures("toys")
def test_a_run_time_change_of_its_section_is_validated_by_its_tuning_model():
    params = load(WallFollowerParams, overrides={"controller": "constant"})
    assert revised(params, {"constant.steering": 0.05}).constant.steering == 0.05
    assert updated(params, FollowerParamsUpdate(constant={"steering": -0.05})).constant.steering == -0.05
    with pytest.raises(ParamError, match=r"^constant.steering: Input should be greater than or equal to -0.34"):
        updated(params, FollowerParamsUpdate(**{"constant.steering": -1.0}))


@pytest.mark.usefixtures("toys")
def test_a_scenario_file_may_choose_it_and_tune_it(tmp_path):
    path = tmp_path / "toys.yaml"
    path.write_text("map: builtin:straight_wall\nstart: {x: 0.0, y: 1.0}\ntime_limit: 5\n"
                    "follower: {controller: constant, constant: {steering: 0.2}}\n"
                    "safety: {controller: nearest, nearest: {distance: 0.3}}\n")
    loaded = load_scenario(path)
    assert (loaded.follower.controller, loaded.follower.constant.steering) == ("constant", 0.2)
    assert (loaded.safety.controller, loaded.safety.nearest.distance) == ("nearest", 0.3)


# ------------------------------------------------------------------ run
@pytest.mark.usefixtures("toys")
def test_the_in_process_closed_loop_runs_it():
    course = get_course("straight_wall")
    follower = load(WallFollowerParams, overrides={"controller": "constant", "velocity": 1.0,
                                                   "constant": {"steering": 0.2}})
    result = run_loop(course.world(), course.starts["right"], follower, 3.0)
    assert set(result.modes) == {FollowerMode.FOLLOW}
    last = result.states[-1]
    assert last.steering_angle == pytest.approx(0.2) and not last.collided
    assert last.yaw > 1.0  # a left turn of about a metre and a half's radius: away from the wall, round
    assert make_follower(follower, CAR).inner.__class__ is Constant


@pytest.mark.usefixtures("toys")
def test_the_safety_nodes_core_runs_it():
    core = SafetyCore(load(SafetyParams, overrides={"controller": "nearest", "nearest": {"distance": 0.6}}),
                      CAR, 1.0 / LIDAR.rate_hz)
    behind = np.full(LIDAR.beams, 5.0)
    behind[0] = 0.5  # at -135 degrees: no front cone, no swept path would see it; this policy does
    status = core.on_scan(scan(behind))
    assert status.engaged and status.controller == "nearest" and status.min_range == 0.5
    assert not core.on_scan(scan(np.full(LIDAR.beams, 5.0))).engaged


# ------------------------------------------------------------------ unknown names
@pytest.mark.parametrize("model, registered", [(WallFollowerParams, "seed, pursuit"),
                                               (SafetyParams, "seed, predictive")])
def test_an_unknown_name_is_refused_naming_the_registered_ones(model, registered):
    role = "wall follower" if model is WallFollowerParams else "safety policy"
    expected = rf"'constant' is not a registered {role}: one of {registered}$"
    with pytest.raises(ParamError, match=rf"^{FILES[model]}: controller: {expected}"):
        load(model, overrides={"controller": "constant"})
    with pytest.raises(ParamError, match="constant: Extra inputs are not permitted"):
        load(model, overrides={"constant": {"steering": 0.1}})  # nobody's section
    unknown = load(model).model_copy(update={"controller": "constant"})  # past validation: still no default
    with pytest.raises(ParamError, match=f"^{expected}"):
        make_follower(unknown, CAR) if model is WallFollowerParams else make_policy(unknown, CAR, 0.025)


def test_an_unknown_name_in_a_scenario_is_refused(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("map: builtin:straight_wall\nstart: {x: 0.0, y: 1.0}\ntime_limit: 5\n"
                    "safety: {controller: nearest}\n")
    with pytest.raises(ScenarioError, match=r"^typo.yaml: safety.controller: 'nearest' is not a registered safety"):
        load_scenario(path)


def test_a_name_or_a_section_is_registered_once():
    with pytest.raises(ValueError, match="registered already"):
        FOLLOWERS.register("seed", Constant)
    with pytest.raises(ValueError, match="'side' is a name of WallFollowerParams"):
        FOLLOWERS.register("constant", Constant, ConstantParams, section="side")
    with pytest.raises(ValueError, match="'pursuit' is read by PursuitParams"):
        FOLLOWERS.register("constant", Constant, ConstantParams, section="pursuit")
    with pytest.raises(ValueError, match="letters, digits and _"):
        POLICIES.register("near-est", Nearest, NearestParams)
    assert FOLLOWERS.names() == ("seed", "pursuit") and POLICIES.names() == ("seed", "predictive")  # unchanged
