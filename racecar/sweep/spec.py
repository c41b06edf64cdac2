"""Sweep specs: which scenarios, which parameters over which values, what to minimise, how to search.

    scenarios:
      files: [../scenarios/u_course_right.yaml]    # scenario files, relative to the spec, and/or
      buildings: {maps: [levine, floor_1]}         # the buildings suite's routes (all its maps if none named)
      velocities: [3.0, 4.0]                       # each run at each of these follower speeds (buildings:
                                                   #   needed; files: optional, else each file's own)
    parameters:                                    # any wall_follower.* or safety.* parameter, dotted
      wall_follower.pursuit.lookahead_time: {values: [0.3, 0.4, 0.5]}
      wall_follower.desired_distance: {range: [0.8, 1.2]}   # random and optuna only
    objective:
      metric: mean_abs_error_m      # a metric of `racecar scenario`'s JSON, averaged over the runs
      mode: min
      collision_penalty: 1.0        # added per run that collided (or, with mode max, taken off)
      stuck_penalty: 1.0            # per run that stopped short of its end zone for good
    search: grid                    # grid (every combination of `values`), random, or optuna (TPE)
    samples: 1                      # grid: repeats of the grid; random, optuna: trials
    seed: 0                         # the random and optuna searches' seed
    cpus_per_trial: 1.0             # Ray resources a trial asks for (its stack's processes share them)

`load_spec` checks it whole: every parameter path exists and every value validates against its
parameter file's model (runtime/params), so a typo fails before a trial starts."""
from __future__ import annotations

import itertools
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from racecar.evaluation.scenario import ScenarioError, load_scenario
from racecar.experiments.buildings import MAPS
from runtime.params import ParamError, SafetyParams, WallFollowerParams, load, read_mapping
from schemas.validation import first_error
from services.wall_follower.followers import FOLLOWERS

SERVICES = {"wall_follower": WallFollowerParams, "safety": SafetyParams}  # whose parameters a trial may set
METRICS = ("mean_abs_error_m", "max_abs_error_m", "mit_loss_m", "time_s", "safety_stops", "distance_m")
MAX_TRIALS = 10_000  # a grid this large is a typo, not a sweep


Speed = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]  # m/s, forward: a follower's cruise speed


class SweepError(ValueError):
    """A sweep spec that does not validate; the message names the spec and the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Buildings(_Strict):
    """The buildings experiment's routes (racecar/experiments/buildings.py): both walls of each map."""
    maps: Optional[list[str]] = Field(None, min_length=1)
    controller: str = "pursuit"  # a registered wall follower

    @field_validator("controller")
    @classmethod
    def registered(cls, name: str) -> str:
        if name not in FOLLOWERS:
            raise ValueError(WallFollowerParams.unknown(name))
        return name

    @model_validator(mode="after")
    def known_maps(self) -> "Buildings":
        unknown = sorted(set(self.maps or ()) - set(MAPS))
        if unknown:
            raise ValueError(f"maps: {', '.join(unknown)} not in the buildings suite ({', '.join(MAPS)})")
        return self

    @property
    def chosen(self) -> tuple[str, ...]:
        return tuple(self.maps) if self.maps else MAPS


class Scenarios(_Strict):
    files: list[str] = Field(default_factory=list)
    buildings: Optional[Buildings] = None
    velocities: Optional[list[Speed]] = Field(None, min_length=1)

    @model_validator(mode="after")
    def something_to_run(self) -> "Scenarios":
        if not self.files and self.buildings is None:
            raise ValueError("name scenario files (files: [...]) or the buildings suite (buildings: {...})")
        if self.buildings is not None and not self.velocities:
            raise ValueError("buildings: needs velocities: [...] (the suite's routes have no speed of their own)")
        return self


class Dimension(_Strict):
    values: Optional[list[Any]] = Field(None, min_length=1)
    range: Optional[tuple[float, float]] = None
    log: bool = False

    @model_validator(mode="after")
    def one_kind(self) -> "Dimension":
        if (self.values is None) == (self.range is None):
            raise ValueError("give either values: [...] or range: [low, high]")
        if self.range is not None and not self.range[0] < self.range[1]:
            raise ValueError(f"range: low {self.range[0]} must be below high {self.range[1]}")
        return self


class Objective(_Strict):
    metric: Literal[METRICS]  # type: ignore[valid-type]
    mode: Literal["min", "max"] = "min"
    collision_penalty: float = Field(1.0, ge=0.0)
    stuck_penalty: float = Field(1.0, ge=0.0)


class SweepSpec(_Strict):
    scenarios: Scenarios
    parameters: dict[str, Dimension] = Field(min_length=1)
    objective: Objective
    search: Literal["grid", "random", "optuna"] = "grid"
    samples: int = Field(1, ge=1, le=MAX_TRIALS)
    seed: int = Field(0, ge=0)
    cpus_per_trial: float = Field(1.0, gt=0.0)


class LoadedSpec:
    def __init__(self, path: Path, spec: SweepSpec, scenario_files: list[Path]) -> None:
        self.path, self.spec, self.scenario_files = path, spec, scenario_files

    @property
    def name(self) -> str:
        return self.path.stem

    def grid(self) -> list[dict[str, Any]]:
        """Every combination of the parameters' values, in the spec's order (grid search)."""
        names = list(self.spec.parameters)
        return [dict(zip(names, combo))
                for combo in itertools.product(*(self.spec.parameters[n].values for n in names))]


def apply(service: str, base: BaseModel, overrides: dict[str, Any]) -> BaseModel:
    """`base` with the dotted `overrides` (relative to the service) set, validated whole."""
    data = base.model_dump()
    for dotted, value in overrides.items():
        node = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            if not isinstance(node.get(part), dict):
                raise KeyError(f"{service}.{dotted}: {part} is not a section of {service}.yaml")
            node = node[part]
        if leaf not in node or isinstance(node[leaf], dict):
            raise KeyError(f"{service}.{dotted}: no such parameter in {service}.yaml")
        node[leaf] = value
    return type(base).model_validate(data)


def split(config: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """{"wall_follower.pursuit.x": 1} -> {"wall_follower": {"pursuit.x": 1}}."""
    out: dict[str, dict[str, Any]] = {}
    for dotted, value in config.items():
        service, _, rest = dotted.partition(".")
        out.setdefault(service, {})[rest] = value
    return out


def _check_parameter(name: str, dim: Dimension) -> None:
    service, _, rest = name.partition(".")
    if service not in SERVICES or not rest:
        raise SweepError(f"parameters: {name}: name a parameter as wall_follower.NAME or safety.NAME")
    samples = dim.values if dim.values is not None else list(dim.range)
    for value in samples:
        try:
            apply(service, load(SERVICES[service]), {rest: value})
        except KeyError as exc:
            raise SweepError(f"parameters: {exc.args[0]}") from None
        except ValidationError as exc:
            raise SweepError(f"parameters: {name} = {value!r}: {first_error(exc)}") from None


def load_spec(path: str | Path) -> LoadedSpec:
    """The sweep spec at `path`, validated whole; SweepError naming the file and the field."""
    path = Path(path)
    try:
        spec = SweepSpec.model_validate(read_mapping(path))
    except ParamError as exc:
        raise SweepError(str(exc)) from None
    except ValidationError as exc:
        raise SweepError(f"{path.name}: {first_error(exc)}") from None
    try:
        for name, dim in spec.parameters.items():
            _check_parameter(name, dim)
    except SweepError as exc:
        raise SweepError(f"{path.name}: {exc}") from None
    if spec.search == "grid":
        ranged = [n for n, d in spec.parameters.items() if d.values is None]
        if ranged:
            raise SweepError(f"{path.name}: search: grid needs values: [...] for {', '.join(ranged)} (range: is for "
                             "random and optuna)")
    if spec.scenarios.velocities:
        try:
            _check_parameter("wall_follower.velocity", Dimension(values=spec.scenarios.velocities))
        except SweepError as exc:
            raise SweepError(f"{path.name}: scenarios.velocities: {exc}") from None
    files = []
    for f in spec.scenarios.files:
        file = (path.parent / f).resolve()
        try:
            load_scenario(file)
        except (ScenarioError, OSError) as exc:
            raise SweepError(f"{path.name}: scenarios.files: {exc}") from None
        files.append(file)
    loaded = LoadedSpec(path, spec, files)
    if spec.search == "grid" and len(loaded.grid()) * spec.samples > MAX_TRIALS:
        raise SweepError(f"{path.name}: the grid has {len(loaded.grid()) * spec.samples} trials, over {MAX_TRIALS}")
    return loaded
