"""Scenario files: one YAML file describes a run (map, start, follower and
safety parameters, obstacles, end zone, time limit, seed).

    map: path/to/map.yaml          # relative to the scenario file, or builtin:NAME
    start: {x: -4.0, y: -5.4, yaw: 0.0}
    follower: {side: -1, velocity: 2.0, desired_distance: 1.0}   # also controller: seed | pursuit | ...
    safety: {}                     # optional parameters of the safety controller (e.g. controller: seed)
    obstacles: [{x: 3.0, y: -5.0, radius: 0.15}]   # optional
    end: {x: 5.0, y: -5.0, radius: 1.0}             # optional
    time_limit: 120                # simulated seconds
    seed: 0
    lidar: realistic               # optional, the default: lidar_realistic.yaml; `packaged`: lidar.yaml's
                                   #   clean sensor; or a LiDAR parameter file of your own
    clock: lockstep                # optional, the default (deterministic); realtime: on the wall clock

A built-in course's own obstacles are used unless `obstacles` is given. `follower` and `safety` take
any name of wall_follower.yaml and safety.yaml, each section of a registered controller's tuning
among them (`follower: {controller: seed}`, `safety: {controller: seed, seed: {threshold: 0.7}}`),
validated as those files are.
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

import services.safety  # noqa: F401  (registers the safety policies `safety` may name)
import services.wall_follower  # noqa: F401  (registers the wall followers `follower` may name)
from runtime.params import LidarParams, ParamError, SafetyParams, WallFollowerParams, load, names_a_file, read_mapping
from schemas.validation import first_error
from services.sim.courses import COURSES
from services.sim.maps import builtin_name

# Experiments and scenarios see the sensor as it behaves unless they ask for the clean one.
DEFAULT_LIDAR = "realistic"
Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class ScenarioError(ValueError):
    """A scenario file that does not validate; the message names the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Start(_Strict):
    x: Finite
    y: Finite
    yaw: Finite = 0.0


class Follower(_Strict):
    """The follower's parameters the run asks for; any other name of wall_follower.yaml (a
    controller's section) is taken too, and validated with them (`load_scenario`)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    controller: Optional[str] = None  # beyond the format: which wall follower
    side: Optional[Literal[-1, 1]] = None
    velocity: Optional[Finite] = None
    desired_distance: Optional[Positive] = None


class Circle(_Strict):
    x: Finite
    y: Finite
    radius: Positive


class Scenario(_Strict):
    map: str = Field(min_length=1)
    start: Start
    follower: Follower = Follower()
    safety: dict[str, Any] = Field(default_factory=dict)
    obstacles: Optional[list[Circle]] = None
    end: Optional[Circle] = None
    time_limit: Positive
    seed: int = Field(0, ge=0)
    clock: Optional[Literal["lockstep", "realtime"]] = Field(
        None, description="lockstep (the default: deterministic, as fast as the CPUs allow) or realtime")
    lidar: str = Field(DEFAULT_LIDAR, min_length=1,
                       description="a LiDAR parameter file (relative to the scenario) or a packaged profile: "
                                   "realistic (the default: the sensor as it behaves), packaged (lidar.yaml's "
                                   "clean sensor)")


class LoadedScenario:
    """A validated scenario with its parameters resolved against the defaults."""

    def __init__(self, path: Path, scenario: Scenario, follower: WallFollowerParams, safety: SafetyParams) -> None:
        self.path = path
        self.scenario = scenario
        self.follower = follower
        self.safety = safety

    @property
    def lidar_spec(self) -> str:
        """The LiDAR parameters as the sim takes them: a profile name, or an absolute path."""
        return _beside(self.path, self.scenario.lidar)

    @property
    def map_spec(self) -> str:
        """The map as the sim takes it: builtin:NAME, or an absolute path."""
        spec = self.scenario.map
        if builtin_name(spec) is not None:
            return spec
        return str((self.path.parent / spec).resolve())


def load_scenario(path: str | Path) -> LoadedScenario:
    path = Path(path)
    name = path.name
    try:
        data = read_mapping(path)
    except ParamError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(f"{name}: {first_error(exc)}") from None
    course = builtin_name(scenario.map)
    if course is None:
        map_path = path.parent / scenario.map
        if not map_path.is_file():
            raise ScenarioError(f"{name}: map: no map file at {map_path}")
    else:
        if course not in COURSES:
            raise ScenarioError(f"{name}: map: unknown built-in course {course!r}; "
                                f"built-in courses: {', '.join(sorted(COURSES))}")
    try:
        load(LidarParams, _beside(path, scenario.lidar))
    except ParamError as exc:
        raise ScenarioError(f"{name}: lidar: {exc}") from None
    follower = _params(name, "follower", WallFollowerParams, scenario.follower.model_dump(exclude_none=True))
    safety = _params(name, "safety", SafetyParams, scenario.safety)
    return LoadedScenario(path, scenario, follower, safety)


def _params(name: str, section: str, model: type, values: dict[str, Any]):
    try:
        return load(model, overrides=values)
    except ParamError as exc:
        # "safety.yaml: seed.threshold: ..." -> "scenario.yaml: safety.seed.threshold: ..."
        detail = str(exc).split(": ", 1)[1]
        raise ScenarioError(f"{name}: {section}.{detail}") from None


def _beside(scenario: Path, spec: str) -> str:
    """A file named in a scenario is relative to it; a bare name is a packaged profile."""
    if names_a_file(spec):
        return str((scenario.parent / spec).resolve())
    return spec
