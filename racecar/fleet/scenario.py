"""Fleet scenario files: several cars in one world, each with its name (its namespace on the bus),
its car, its start and its follower; the world, time limit, seed, LiDAR and clock as in a
one-car scenario file (racecar/evaluation/scenario.py).

    map: builtin:loop
    time_limit: 60
    cars:
      - name: car1                  # letters, digits, _ and -: the car's key prefix, car1/scan ...
        start: {x: 1.5, y: 1.0, yaw: 0.0}
        follower: {side: -1, velocity: 2.0, desired_distance: 1.0}
      - name: car2
        car: f1tenth                # optional: a car profile (runtime/params/cars/) or a car file
        start: {x: 6.0, y: 1.0, yaw: 0.0}
        follower: {side: -1, velocity: 1.5}

`load_fleet` checks it whole (names, cars, followers, the map) and `fleet_world` puts the cars in
the world (services/sim/fleet.py), refusing starts that overlap a wall, an obstacle or another car.
`racecar scenario FILE` runs it (racecar/fleet/runner.py)."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

from pydantic import Field, ValidationError

from racecar.evaluation.scenario import DEFAULT_LIDAR, Circle, Follower, ScenarioError, Start, _beside, _params, _Strict
from runtime.params import CarParams, LidarParams, ParamError, WallFollowerParams, load, load_car, read_mapping
from schemas.messages import CarName
from schemas.validation import first_error
from services.sim.fleet import CarSpec, Fleet
from services.sim.geometry import Pose
from services.sim.maps import MapError, load_map
from services.sim.world import World
from services.wall_follower.limits import check_speeds

MAX_CARS = 16  # f1tenth_gym's worlds are a handful of agents; more is a typo, not a race


class FleetCar(_Strict):
    name: CarName
    car: Optional[str] = Field(None, min_length=1, description="a car profile name or a car file (default: car.yaml)")
    start: Start
    follower: Follower = Follower()


class FleetScenario(_Strict):
    map: str = Field(min_length=1)
    cars: list[FleetCar] = Field(min_length=1, max_length=MAX_CARS)
    obstacles: Optional[list[Circle]] = None
    time_limit: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    seed: int = Field(0, ge=0)
    lidar: str = Field(DEFAULT_LIDAR, min_length=1)


class LoadedCar:
    def __init__(self, name: str, car: CarParams, lidar: LidarParams, start: Pose,
                 follower: WallFollowerParams) -> None:
        self.name, self.car, self.lidar, self.start, self.follower = name, car, lidar, start, follower


class LoadedFleet:
    def __init__(self, path: Path, scenario: FleetScenario, cars: list[LoadedCar]) -> None:
        self.path, self.scenario, self.cars = path, scenario, cars

    def first(self, n: int, time_limit: float | None = None) -> "LoadedFleet":
        """This fleet's first `n` cars (a smaller fleet in the same world), for `time_limit` if given."""
        update = {"cars": self.scenario.cars[:n]} | ({"time_limit": time_limit} if time_limit is not None else {})
        return LoadedFleet(self.path, self.scenario.model_copy(update=update), self.cars[:n])


def is_fleet_file(path: str | Path) -> bool:
    """Whether the scenario file at `path` is a fleet's (it lists `cars`); ScenarioError if unreadable."""
    try:
        return "cars" in read_mapping(Path(path))
    except ParamError as exc:
        raise ScenarioError(str(exc)) from None


def load_fleet(path: str | Path) -> LoadedFleet:
    """The fleet file at `path`, validated whole; ScenarioError naming the file and the field."""
    path = Path(path)
    name = path.name
    try:
        data = read_mapping(path)
        scenario = FleetScenario.model_validate(data)
    except ParamError as exc:
        raise ScenarioError(str(exc)) from None
    except ValidationError as exc:
        raise ScenarioError(f"{name}: {first_error(exc)}") from None
    names = [c.name for c in scenario.cars]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ScenarioError(f"{name}: cars: each car needs its own name (its namespace); given twice: {twice}")
    try:
        default_lidar = load(LidarParams, _beside(path, scenario.lidar))
    except ParamError as exc:
        raise ScenarioError(f"{name}: lidar: {exc}") from None
    cars = []
    for i, c in enumerate(scenario.cars):
        car, lidar = load(CarParams), default_lidar
        if c.car is not None:
            try:
                profile = load_car(_beside(path, c.car))
            except ParamError as exc:
                raise ScenarioError(f"{name}: cars[{i}] ({c.name}).car: {exc}") from None
            car = profile.car
        follower = _params(name, f"cars[{i}] ({c.name}).follower", WallFollowerParams,
                           c.follower.model_dump(exclude_none=True))
        try:
            check_speeds(follower, car)  # within this car's limits, as its follower would insist
        except ParamError as exc:
            raise ScenarioError(f"{name}: cars[{i}] ({c.name}).follower: {exc}") from None
        cars.append(LoadedCar(c.name, car, lidar, Pose(c.start.x, c.start.y, c.start.yaw), follower))
    return LoadedFleet(path, scenario, cars)


def fleet_world(loaded: LoadedFleet) -> Fleet:
    """The loaded fleet's cars in its world, at their starts; ScenarioError for a missing map, a start on
    a wall or obstacle or out of the LiDAR's sight of any wall, or two cars that overlap."""
    name, s = loaded.path.name, loaded.scenario
    try:
        world_map = load_map(_beside(loaded.path, s.map))  # builtin:NAME passes through as it is
    except (MapError, KeyError, ValueError, OSError) as exc:
        raise ScenarioError(f"{name}: map: {exc}") from None
    world = world_map.world()
    if s.obstacles is not None:
        world = World(world.static, [(o.x, o.y, o.radius) for o in s.obstacles])
    try:
        fleet = Fleet(world, [CarSpec(c.name, c.car, c.lidar, c.start) for c in loaded.cars], seed=s.seed)
    except ValueError as exc:
        raise ScenarioError(f"{name}: cars: {exc}") from None
    for c in loaded.cars:
        try:
            fleet.cars[c.name].check_start(c.start)
        except ValueError as exc:
            raise ScenarioError(f"{name}: cars: car {c.name}: {exc}") from None
    return fleet
