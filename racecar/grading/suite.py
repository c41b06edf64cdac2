"""The grading suite as data: a YAML file of cases (the packaged one is suite.yaml beside this
module), validated here, each case turned into the scenario a lockstep run takes (pure: no process
is started here).

    name: my suite
    cases:
      - name: straight_left_2mps        # letters, digits, _ and -: the case's name in tables and logs
        part: wall                      # wall (scored on the MIT loss) or safety (on the stop)
        about: a straight corridor      # one line for the tables
        map: builtin:corridor           # builtin:NAME or a map_server YAML file, relative to the suite file
        start: {x: 1.5, y: 1.5, yaw: 0.0}
        side: 1                         # +1 the left wall, -1 the right
        speed: 2.0                      # m/s, the follower's velocity
        desired_distance: 1.0           # m
        obstacles: []                   # optional: cones {x, y, radius}; a built-in course's own are not used
        end: {x: 17.0, y: 1.5, radius: 1.0}   # optional for safety cases: reaching it ends the run
        time_limit: 14                  # sim s
        end_at_rest: 5.0                # optional: the run ends once the car has been at rest this long
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from racecar.evaluation.scenario import DEFAULT_LIDAR, Circle, LoadedScenario, Positive, Scenario, Start
from runtime.params import LidarParams, ParamError, SafetyParams, WallFollowerParams, load, read_mapping
from schemas.validation import first_error
from services.sim.courses import COURSES
from services.sim.maps import builtin_name

PACKAGED = Path(__file__).resolve().parent / "suite.yaml"
WALL, SAFETY = "wall", "safety"
CaseName = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{1,64}$")]  # a directory name for its logs


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)  # a misspelt field is an error, not ignored


class SuiteError(ValueError):
    """A suite file that does not validate; the message names the file and the field."""


class Case(_Strict):
    name: CaseName
    part: Literal["wall", "safety"]
    about: str = ""
    map: str = Field(min_length=1)
    start: Start
    side: Literal[-1, 1]
    speed: Positive
    desired_distance: Positive
    obstacles: list[Circle] = Field(default_factory=list)
    end: Optional[Circle] = None
    time_limit: Positive
    end_at_rest: Optional[Positive] = None
    lidar: str = Field(DEFAULT_LIDAR, min_length=1, description="the LiDAR as in a scenario file: realistic, "
                                                                 "packaged, or a LiDAR parameter file")

    @model_validator(mode="after")
    def _wall_cases_end_somewhere(self) -> "Case":
        if self.part == WALL and self.end is None:
            raise ValueError("a wall case needs an end zone (end: {x, y, radius}): reaching it is the case")
        return self


class Suite(_Strict):
    name: str = Field(min_length=1)
    cases: list[Case] = Field(min_length=1)

    @model_validator(mode="after")
    def _names_unique(self) -> "Suite":
        names = [c.name for c in self.cases]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"case names must be unique: {', '.join(twice)}")
        return self


class LoadedSuite:
    def __init__(self, path: Path, suite: Suite) -> None:
        self.path = path
        self.suite = suite

    @property
    def cases(self) -> list[Case]:
        return self.suite.cases

    def select(self, names: list[str] | None) -> list[Case]:
        """The cases named (in the suite's order), all of them for None; SuiteError for a name it lacks."""
        if not names:
            return list(self.cases)
        known = {c.name for c in self.cases}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise SuiteError(f"{self.path.name}: no case {', '.join(unknown)}; its cases: {', '.join(sorted(known))}")
        return [c for c in self.cases if c.name in names]

    def scenario(self, case: Case, follower: WallFollowerParams | None = None,
                 safety: SafetyParams | None = None) -> LoadedScenario:
        """The case as a scenario. `follower`: the stack's own follower's parameters (its controller,
        its gains) to run it with, the case's side, speed and desired distance on top; in a safety case
        its obstacle braking is off, so the safety controller alone stops the car."""
        scenario = Scenario(map=case.map, start=case.start,
                            follower={"side": case.side, "velocity": case.speed,
                                      "desired_distance": case.desired_distance},
                            obstacles=case.obstacles, end=case.end, time_limit=case.time_limit, seed=0,
                            lidar=case.lidar)
        base = (follower or load(WallFollowerParams)).model_dump()
        overrides = {"side": case.side, "velocity": case.speed, "desired_distance": case.desired_distance}
        if case.part == SAFETY and "pursuit" in base:  # the seed's PD has no braking of its own to turn off
            overrides["pursuit"] = {**base["pursuit"], "obstacle_braking": False}
        params = WallFollowerParams.model_validate({**base, **overrides})
        return LoadedScenario(self.path, scenario, params, safety or load(SafetyParams))


def load_suite(path: str | Path | None = None) -> LoadedSuite:
    """The packaged suite, or the file at `path`; SuiteError naming the field of the first problem."""
    path = Path(path) if path is not None else PACKAGED
    try:
        data = read_mapping(path)
    except ParamError as exc:
        raise SuiteError(str(exc)) from None
    try:
        suite = Suite.model_validate(data)
    except ValidationError as exc:
        raise SuiteError(f"{path.name}: {first_error(exc)}") from None
    loaded = LoadedSuite(path, suite)
    for i, case in enumerate(suite.cases):
        _check_case(loaded, case, i)
    return loaded


def _check_case(loaded: LoadedSuite, case: Case, index: int) -> None:
    """What a scenario file's loader checks of its map and LiDAR (racecar.evaluation.scenario), named
    by the case: a known built-in course or an existing map file, a LiDAR profile or file that loads."""
    where = f"{loaded.path.name}: cases.{index} ({case.name})"
    course = builtin_name(case.map)
    if course is None:
        if not (loaded.path.parent / case.map).is_file():
            raise SuiteError(f"{where}: map: no map file at {loaded.path.parent / case.map}")
    elif course not in COURSES:
        raise SuiteError(f"{where}: map: unknown built-in course {course!r}; built-in courses: "
                         f"{', '.join(sorted(COURSES))}")
    try:
        load(LidarParams, loaded.scenario(case).lidar_spec)
    except ParamError as exc:
        raise SuiteError(f"{where}: lidar: {exc}") from None
