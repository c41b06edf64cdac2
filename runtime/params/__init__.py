"""Parameters, one YAML file per concern beside this module, each value with
its source in a comment. Models here only validate; the numbers live in the
YAML files so there is exactly one place to change a default.

    load(CarParams)                       # the packaged car.yaml
    load(CarParams, "my_car.yaml")        # a file of your own
    load(CarParams, overrides={"wheelbase": 0.33})
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, Optional, TypeVar

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ModelWrapValidatorHandler,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from schemas import DriveInput
from schemas.messages import beam_angles
from schemas.validation import first_error

PARAM_DIR = Path(__file__).parent
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Angle = Annotated[float, Field(ge=-math.pi, le=math.pi, allow_inf_nan=False)]


class ParamError(ValueError):
    """A parameter file or override that does not validate."""


class Params(BaseModel):
    """A parameter model: frozen; a name it does not declare is refused."""

    model_config = ConfigDict(extra="forbid", frozen=True)


P = TypeVar("P", bound=Params)


def _role_schema(schema: dict[str, Any], model: type[RoleParams]) -> None:
    """A role's JSON Schema as its registry has it now: the controllers' names, each section's model."""
    schema["properties"]["controller"]["enum"] = list(model.controllers())
    for section, tuning in model.tuning_models().items():
        schema["properties"][section] = tuning.model_json_schema()
    schema["additionalProperties"] = False


class RoleParams(Params):
    """The parameters of a role whose controller is chosen by name (a wall follower, a safety
    policy): `controller` names one, and each controller registered with a tuning model has a
    section of the file, named for it, that its model validates (the chosen one's may be left out
    where its model has a default for every value). The names, the models and the sections are the
    role's registry's (runtime/registry.py), filled where the controllers are (services/<role>/,
    whose package registers them when it is imported): nothing here names a controller. Any other
    name is refused, as in every parameter file."""

    model_config = ConfigDict(extra="allow", frozen=True, json_schema_extra=_role_schema)
    role: ClassVar[str] = "controller"  # what a controller of the role is called, in messages
    registered_in: ClassVar[str] = "its service"  # the package whose import registers them, in messages
    registry: ClassVar[Any] = None  # the role's Registry (runtime/registry.py); it sets itself here

    controller: str
    if TYPE_CHECKING:  # extra="allow": every instance has the dict; its values are the sections, validated
        __pydantic_extra__: dict[str, Params]

    @classmethod
    def controllers(cls) -> tuple[str, ...]:
        """The names `controller` may take: the registered controllers, in registration order."""
        return cls.registry.names() if cls.registry is not None else ()

    @classmethod
    def tuning_models(cls) -> dict[str, type[Params]]:
        """The sections a file may have beyond the role's own fields, each with its tuning model."""
        return cls.registry.sections() if cls.registry is not None else {}

    @classmethod
    def unknown(cls, name: str) -> str:
        """Why `name` is refused as a controller."""
        known = cls.controllers()
        if not known:
            return f"{name!r}: no {cls.role} is registered (importing {cls.registered_in} registers them)"
        return f"{name!r} is not a registered {cls.role}: one of {', '.join(known)}"

    def sections(self) -> dict[str, Params]:
        """The tuning sections of these parameters, validated, by name."""
        return dict(self.__pydantic_extra__ or {})

    def section(self, name: str, model: type[P]) -> P:
        """The tuning section `name`, as its model `model` validated it; ParamError if there is none."""
        tuning = self.__pydantic_extra__.get(name)
        if not isinstance(tuning, model):
            raise ParamError(f"no section {name!r} ({model.__name__}) in these parameters")
        return tuning

    @property
    def tuning(self) -> Params | None:
        """The chosen controller's tuning (its section); None if it has no tuning model."""
        section = self.registry.controller(self.controller).section if self.registry is not None else None
        if section is None:
            return None
        tuning = self.sections().get(section)
        if tuning is None:
            raise ParamError(f"{self.controller}: no section {section!r} in these parameters")
        return tuning

    @model_validator(mode="wrap")
    @classmethod
    def _registered(cls, data: Any, handler: ModelWrapValidatorHandler[RoleParams]) -> RoleParams:
        """The role's own fields by their types, then the controller's name and each section by the
        registry; every problem found is raised at once, each at its place (`pursuit.lookahead_min`)."""
        if not isinstance(data, dict):
            return handler(data)
        params = handler({k: v for k, v in data.items() if k in cls.model_fields})
        models, errors, tunings = cls.tuning_models(), [], {}
        chosen = cls.registry.controller(params.controller) if params.controller in cls.controllers() else None
        if chosen is None:
            unknown = PydanticCustomError("unknown_controller", cls.unknown(params.controller))
            errors.append(InitErrorDetails(type=unknown, loc=("controller",), input=params.controller))
        given = {k: v for k, v in data.items() if k not in cls.model_fields}
        if chosen is not None and chosen.section is not None and chosen.section not in given:
            given[chosen.section] = {}  # its model's defaults, or the names it needs
        for name, value in given.items():
            if name not in models:
                errors.append(InitErrorDetails(type="extra_forbidden", loc=(name,), input=value))
                continue
            try:
                tunings[name] = models[name].model_validate(value)
            except ValidationError as exc:  # each of its errors as it was worded, under the section's name
                errors.extend(InitErrorDetails(type=PydanticCustomError(e["type"], e["msg"]), loc=(name, *e["loc"]),
                                               input=e["input"]) for e in exc.errors())
        if errors:
            raise ValidationError.from_exception_data(cls.__name__, errors)
        params.__pydantic_extra__.update(tunings)
        return params


WHEELBASE_TOLERANCE_M = 1e-3  # the single-track model's lf + lr against the wheelbase: a millimetre


class SingleTrackParams(Params):
    """The CommonRoad single-track model's parameters (services/sim/dynamics.py), as f1tenth_gym names
    them: mass m, yaw inertia I, lf, lr, h_cg, C_Sf, C_Sr, mu, and the speed below which it is the
    kinematic model (f1tenth_gym v_switch)."""

    mass: Positive  # kg
    yaw_inertia: Positive  # kg m^2
    cog_to_front_axle: Positive  # m, lf
    cog_to_rear_axle: Positive  # m, lr
    cog_height: NonNegative  # m, h_cg: longitudinal load transfer
    cornering_front: Positive  # 1/rad, C_Sf: lateral force per slip angle per newton of normal load
    cornering_rear: Positive  # 1/rad, C_Sr
    friction: Positive  # mu: no axle's lateral force exceeds mu times its normal load
    kinematic_below: NonNegative  # m/s


class CarParams(Params):
    """car.yaml: the car's body, its limits, its speed loop and command timing, and how the sim moves
    it (`model`); the sim drives this car and the controllers plan for it."""

    model: Literal["kinematic", "single_track"] = "kinematic"
    single_track: Optional[SingleTrackParams] = None
    wheelbase: Positive
    max_steering_angle: Positive
    max_speed: Positive
    length: Positive
    width: Positive
    rear_axle_to_back: NonNegative
    lidar_x: float = Field(allow_inf_nan=False)
    max_acceleration: Positive
    max_deceleration: Positive
    max_steering_rate: Positive
    speed_loop_gain: Positive  # the VESC speed loop's, as f1tenth_gym's pid(): see car.yaml
    speed_to_erpm_gain: Positive  # ERPM per m/s: the VESC's speed command is whole ERPM
    servo_frame_rate: Positive  # Hz: the servo takes a new position once a frame
    command_delay: NonNegative
    command_timeout: Positive

    @model_validator(mode="after")
    def _single_track_fits(self) -> "CarParams":
        if self.model == "single_track" and self.single_track is None:
            raise ValueError("model single_track needs the single_track section (mass, tires, ...)")
        st = self.single_track  # checked where it is used: a kinematic car of a new wheelbase needs no new axles
        axles = st.cog_to_front_axle + st.cog_to_rear_axle if st is not None else self.wheelbase
        if self.model == "single_track" and abs(axles - self.wheelbase) > WHEELBASE_TOLERANCE_M:
            raise ValueError(f"single_track: cog_to_front_axle + cog_to_rear_axle = {axles:g} m, not the "
                             f"wheelbase {self.wheelbase:g} m")
        return self

    def within_limits(self, speed: float, steering_angle: float) -> tuple[float, float]:
        """A drive command held to the car's speed and steering limits (the VESC and the servo's end stops)."""
        return (max(-self.max_speed, min(self.max_speed, speed)),
                max(-self.max_steering_angle, min(self.max_steering_angle, steering_angle)))

    @property
    def rear_axle_to_front(self) -> float:
        """Distance from the rear axle (the car's reference point) to the front bumper."""
        return self.length - self.rear_axle_to_back

    @property
    def braking_gain(self) -> float:
        """1/s: the speed loop's proportional gain while slowing (f1tenth_gym pid(): k a_brake / v_max)."""
        return self.speed_loop_gain * self.max_deceleration / self.max_speed

    @property
    def accelerating_gain(self) -> float:
        """1/s: the speed loop's proportional gain while speeding up (k a_max / v_max)."""
        return self.speed_loop_gain * self.max_acceleration / self.max_speed

    @property
    def speed_resolution(self) -> float:
        """m/s: one ERPM, the finest speed the VESC is told; the loop has settled within it."""
        return 1.0 / self.speed_to_erpm_gain

    def _braking_profile(self, speed: float) -> tuple[float, float]:
        """(distance, time) from `speed` to rest under the speed loop: at the braking limit down to the
        speed where the loop's demand falls below it (a_brake / gain), then the loop's exponential
        decay until within one ERPM of zero."""
        v, k, resolution = abs(speed), self.braking_gain, self.speed_resolution
        if v <= resolution:
            return 0.0, 0.0
        knee = min(v, self.max_deceleration / k)
        ramp_distance = (v * v - knee * knee) / (2 * self.max_deceleration)
        ramp_time = (v - knee) / self.max_deceleration
        if knee <= resolution:
            return ramp_distance, ramp_time
        return ramp_distance + (knee - resolution) / k, ramp_time + math.log(knee / resolution) / k

    def braking_distance(self, speed: float, delay: float | None = None) -> float:
        """Distance covered from a stop command to rest: v*delay, then the speed loop's braking
        (v^2 / (2 a_brake) at the limit, the loop's decay below its knee)."""
        delay = self.command_delay if delay is None else delay
        return abs(speed) * delay + self._braking_profile(speed)[0]

    def braking_time(self, speed: float) -> float:
        """Seconds from a stop taking effect at `speed` to the car at rest."""
        return self._braking_profile(speed)[1]

    def settle_time(self, start: float, target: float) -> float:
        """Seconds the speed loop takes from `start` to within one ERPM of `target`, for a target of
        the same sign or zero (the same ramp-then-decay as braking, at the acceleration limit when
        |v| grows)."""
        accelerating = target * start >= 0 and abs(target) > abs(start)
        limit, gain = ((self.max_acceleration, self.accelerating_gain) if accelerating
                       else (self.max_deceleration, self.braking_gain))
        error, knee = abs(target - start), limit / gain
        if error <= self.speed_resolution:
            return 0.0
        ramp = max(0.0, error - knee) / limit
        return ramp + max(0.0, math.log(min(error, knee) / self.speed_resolution)) / gain


class LidarParams(Params):
    """lidar.yaml: the LiDAR's beams, field of view, rate, range and noise, and the real sensor's
    artifacts ray casting does not have (off unless a profile sets them)."""

    beams: Annotated[int, Field(ge=2)]
    field_of_view: Annotated[float, Field(gt=0.0, le=2 * math.pi)]
    rate_hz: Positive
    range_min: NonNegative
    range_max: Positive
    noise_std: NonNegative
    range_resolution: NonNegative
    # What ray casting does not do (services/sim/lidar_artifacts.py); 0 turns each off.
    dropout: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    grazing_start: Annotated[float, Field(ge=0.0, lt=math.pi / 2)] = 1.2217304763960306
    grazing_dropout: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    edge_jump: Positive = 0.3
    mixed_pixel_probability: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    latency: NonNegative = 0.0
    # A spinning head takes its beams one after another: one turn a scan, each beam 1/rate of a turn
    # per angle_increment after the last (ROS LaserScan time_increment), the scan stamped at its first.
    sweep: bool = False

    @property
    def time_increment(self) -> float:
        """s between two beams (0: all at one instant)."""
        return self.angle_increment / (2 * math.pi) / self.rate_hz if self.sweep else 0.0

    @property
    def sweep_duration(self) -> float:
        """s from the first beam to the last."""
        return self.time_increment * (self.beams - 1)

    @property
    def angle_min(self) -> float:
        """rad, the first beam's: the field of view is centred on the heading."""
        return -self.field_of_view / 2

    @property
    def angle_increment(self) -> float:
        """rad between neighbouring beams."""
        return self.field_of_view / (self.beams - 1)

    @property
    def beam_angles(self) -> np.ndarray:
        """Each beam's angle, rad, as sensor_msgs/LaserScan defines them."""
        return beam_angles(self.angle_min, self.angle_increment, self.beams)


class PerceptionParams(Params):
    """perception.yaml: the seed's wall fit windows, the robust fits, the openings past a side wall's
    end, the free lane ahead, and the local map (`local_map`)."""

    window_near: Angle = Field(description="window edge toward the front, for the left wall (mirrored for the right)")
    window_far: Angle = Field(description="window edge toward the side, for the left wall")
    max_fit_range: Positive
    min_points: Annotated[int, Field(ge=2)]
    front_half_angle: Annotated[float, Field(gt=0.0, le=math.pi)]
    robust_side_window: tuple[Angle, Angle]
    robust_max_range: Positive
    robust_front_half_angle: Annotated[float, Field(gt=0.0, le=math.pi)]
    robust_front_range: Positive
    max_side_angle: Annotated[float, Field(gt=0.0, lt=math.pi / 2)]
    inlier_distance: Positive
    ransac_pair_gap: Annotated[int, Field(ge=2)]
    ransac_stride: Annotated[int, Field(ge=1)]
    segment_gap: Positive
    free_ahead_half_width: Positive
    opening_step: Positive
    opening_check_length: Positive
    opening_tolerance: Positive
    local_map: LocalMapParams
    path_clearance: PathClearanceParams


class PathClearanceParams(Params):
    """perception.yaml's `path_clearance` (services/perception/path_clearance.py): the steering
    commands the free travel is worked out for, and how far."""

    steerings: Annotated[int, Field(ge=3)]
    horizon: Positive
    step: Positive


class LocalMapParams(Params):
    """perception.yaml's `local_map` (services/perception/local_map.py): the scans it keeps and the
    steering arcs it checks for free travel, forward and in reverse, at low speed."""

    keyframes: Annotated[int, Field(ge=1)]
    keyframe_spacing: Positive
    keyframe_turn: Positive
    arcs: Annotated[int, Field(ge=3)]
    forward_horizon: Positive
    reverse_horizon: Positive
    step: Positive
    margin: NonNegative
    outline_spacing: Positive
    tolerance: Positive
    contact_tolerance: Positive
    max_speed: Positive


class PursuitParams(Params):
    """The pursuit follower's tuning (services/wall_follower/pursuit.py): wall_follower.yaml's `pursuit`."""

    commanded_speeds: ClassVar[tuple[str, ...]] = ("min_speed", "blind_speed")  # held to the car's (limits.py)
    lookahead_min: Positive
    lookahead_time: Positive
    processing_latency: NonNegative
    corner_range: Positive
    max_lateral_acceleration: Positive
    planning_deceleration: Positive
    stop_margin: NonNegative
    clearance_margin: NonNegative
    steering_band: NonNegative
    scan_latency: NonNegative
    max_steering_aside: NonNegative
    min_speed: NonNegative
    blind_speed: NonNegative
    fillet_radius: Positive
    apex_shift: NonNegative
    apex_blend: Positive
    path_step: Positive
    path_length: Positive
    parallel_tolerance: Positive
    span_margin: NonNegative
    obstacle_braking: bool
    min_wall_length: Positive
    min_opening_width: Positive
    min_opening_depth: Positive
    opening_view_fraction: Positive
    wrap_radius_factor: Positive
    wrap_range: Positive
    wrap_hold: NonNegative
    bridge_tolerance: Positive
    dead_end_margin: Positive


class RecoveryParams(Params):
    """wall_follower.yaml's `recovery`: when the car counts as stuck, and the multi-point turn that
    gets it out (services/wall_follower/recovery.py), round every follower."""

    stuck_time: Positive
    progress_distance: Positive
    watch_gap: Positive
    stopped_speed: Positive
    dead_end_clearance: Positive
    speed: Positive
    leg_length: Positive
    stop_clearance: NonNegative
    reverse_stop_clearance: NonNegative
    min_turn: Positive
    escape_clearance: Positive
    max_legs: Annotated[int, Field(ge=1)]


class WallFollowerParams(RoleParams):
    """wall_follower.yaml: `controller` names a wall follower registered in
    services/wall_follower/followers.py, whose tuning is the section of its name (`pursuit`). The
    seed's gains stay at the top, as the seed had them (they change at run time, as side and
    velocity do, without starting the follower over); the supervisor's `recovery` is every
    follower's."""

    role: ClassVar[str] = "wall follower"
    registered_in: ClassVar[str] = "services.wall_follower"
    side: Literal[-1, 1]
    velocity: float = Field(allow_inf_nan=False)
    desired_distance: Positive
    kp: float = Field(allow_inf_nan=False)
    kd: float = Field(allow_inf_nan=False)
    ki: float = Field(allow_inf_nan=False)
    recovery: RecoveryParams


class ThresholdParams(Params):
    """The seed's stop rule (services/safety/policy.py): safety.yaml's `seed`."""

    threshold: Positive
    front_half_angle: Annotated[float, Field(gt=0.0, le=math.pi)]


class PredictiveParams(Params):
    """The predictive stop (services/safety/predictive.py, moving.py): safety.yaml's `predictive`."""

    margin: NonNegative
    latency: NonNegative
    sweep_step: Positive
    release_margin: NonNegative
    min_hold: NonNegative
    max_check_distance: Positive
    track_moving: bool
    moving_baseline: Positive
    moving_min_speed: Positive
    moving_max_speed: Positive
    moving_cluster_gap: Positive
    moving_max_extent: Positive
    moving_line_thickness: Positive
    moving_extent_change: NonNegative
    moving_static_tolerance: Positive
    moving_sample_step: Positive
    moving_may_hold_speed: bool


class SafetyParams(RoleParams):
    """safety.yaml: `controller` names a safety policy registered in services/safety/policies.py,
    whose tuning is the section of its name (`seed`, `predictive`); the fail-safe's `stale_timeout`
    is every policy's (services/safety/core.py)."""

    role: ClassVar[str] = "safety policy"
    registered_in: ClassVar[str] = "services.safety"
    stale_timeout: Positive


class MuxInputParams(Params):
    """One mux input, as an ackermann_cmd_mux `subscribers` entry."""

    name: DriveInput = Field(description="the `source` its commands carry")
    key: str = Field(min_length=1, description="key expression it listens on, relative to the namespace")
    priority: int = Field(description="higher wins")
    timeout: Positive = Field(description="s of sim time a command stays valid")


class MuxLockParams(Params):
    """A heartbeat lock, as twist_mux's locks: engaged while its key is silent."""

    name: str = Field(min_length=1)
    key: str = Field(min_length=1, description="key whose messages are the heartbeat (its schema from keys.py)")
    priority: int = Field(description="while engaged, inputs of lower priority are masked")
    timeout: Positive = Field(description="s of sim time without a message before it engages")


class MuxParams(Params):
    """mux.yaml: the mux's inputs and heartbeat locks, the crawl speed a lock holds to, and how often
    it re-publishes its output."""

    inputs: list[MuxInputParams] = Field(min_length=1)
    locks: list[MuxLockParams] = Field(default_factory=list)
    crawl_speed: NonNegative = Field(description="m/s: while a lock is engaged, what it does not mask is held to this")
    heartbeat_period: Positive

    @field_validator("inputs", "locks")
    @classmethod
    def _unique(cls, items: list) -> list:
        for what in ("name", "key", "priority"):
            values = [getattr(i, what) for i in items]
            if len(set(values)) != len(values):
                raise ValueError(f"each {what} must be unique, got {values}")
        return items

    def by_priority(self) -> list[MuxInputParams]:
        """The inputs, highest priority first."""
        return sorted(self.inputs, key=lambda i: -i.priority)

    def input(self, name: str) -> MuxInputParams:
        """The input named `name`; KeyError naming the inputs otherwise."""
        for i in self.inputs:
            if i.name == name:
                return i
        raise KeyError(f"no mux input {name!r}; inputs: {[i.name for i in self.inputs]}")

    def with_timeout(self, timeout: float | None) -> dict[str, Any]:
        """Overrides that give every input `timeout` (None: none)."""
        if timeout is None:
            return {}
        return {"inputs": [{**i.model_dump(), "timeout": timeout} for i in self.inputs]}


class SimParams(Params):
    """sim.yaml: the physics step, the clock (its period, realtime or lockstep, the time scale), the
    maps, and the ground truth's beams."""

    physics_dt: Positive
    clock_period: Positive
    map: str
    map_view_resolution: Positive
    demo_map: str
    time_scale: Positive
    truth_fan_beams: Annotated[int, Field(ge=3)]
    max_lag: Positive
    clock: Literal["realtime", "lockstep"]


class LockstepParams(Params):
    """lockstep.yaml: the services the lockstep clock waits for after each scan, and how long (wall
    s) it waits for an answer and for their first accounts."""

    services: Annotated[tuple[str, ...], Field(min_length=1)]
    answer_timeout: Positive
    start_timeout: Positive


def whole_steps(period: float, dt: float, what: str) -> int:
    """How many physics steps of `dt` make `period`; it must be a whole number."""
    steps = round(period / dt)
    if steps < 1 or abs(steps * dt - period) > 1e-9:
        raise ParamError(f"{what} ({period:g} s) must be a whole number of physics steps ({dt:g} s)")
    return steps


class TeleopParams(Params):
    """teleop.yaml: the keyboard teleop's steps per key press, its dead-man time and rates
    (racecar/operate/teleop.py)."""

    speed_step: Positive
    steering_step: Positive
    deadman: Positive
    publish_rate: Positive
    rtt_period: Positive


Port = Annotated[int, Field(ge=0, le=65535)]


class ViewParams(Params):
    """view.yaml: where `racecar view`'s Foxglove server and web page listen, and what the page is
    sent, how often."""

    host: str
    foxglove_port: Port
    web_port: Port
    web_rate_hz: Positive
    web_status_hz: Positive
    web_scan_beams: Annotated[int, Field(ge=2)]
    web_trail_poses: Annotated[int, Field(ge=1)]


RosTopic = Annotated[str, Field(pattern=r"^(/[A-Za-z_][A-Za-z0-9_]*)+$",
                                description="a fully qualified ROS 2 topic name, /like/this")]
Ros2Layout = Literal["bridge", "rmw_zenoh"]


class Ros2Params(Params):
    """How the ros2_bridge service reaches a ROS 2 car over Zenoh (services/ros2_bridge)."""

    layout: Ros2Layout = Field(description="bridge: zenoh-bridge-ros2dds's keys; rmw_zenoh: ROS 2's Zenoh middleware")
    bridge_prefix: str = Field(pattern=r"^([A-Za-z0-9_]+(/[A-Za-z0-9_]+)*)?$",
                               description="the zenoh-bridge-ros2dds keys' prefix (its Zenoh `namespace`); "
                                           "empty: none, which collides with our keys and is refused at start")
    domain_id: Annotated[int, Field(ge=0, le=232)]
    distro: Literal["humble", "jazzy", "kilted"]
    scan_topic: RosTopic
    odom_topic: RosTopic
    clock_topic: Optional[RosTopic] = None
    drive_topic: RosTopic
    drive_frame_id: str = Field(min_length=1)
    odom_wheelbase: Positive
    steering_min_speed: Positive
    guard_window: Positive
    clock_period: Positive
    clock_window: Positive


class CarProfile(Params):
    """One real car (runtime/params/cars/NAME.yaml): its body, its LiDAR and its ROS 2 topics, each
    section merged over the packaged car.yaml, lidar.yaml and ros2.yaml."""

    car: CarParams
    lidar: LidarParams
    ros2: Ros2Params


class HostParams(Params):
    """host.yaml: what a process asks of the machine it runs on (runtime/host_tuning.py): the CPUs'
    wake-up latency, and each process's SCHED_FIFO priority."""

    cpu_wake_latency_us: Optional[Annotated[int, Field(ge=0, le=2**31 - 1)]]
    # SCHED_FIFO priorities are 1..99 (sched(7)); a process not named runs under the normal scheduler.
    realtime_priority: dict[str, Optional[Annotated[int, Field(ge=1, le=99)]]] = Field(default_factory=dict)


FILES: dict[type[Params], str] = {
    CarParams: "car.yaml",
    LidarParams: "lidar.yaml",
    PerceptionParams: "perception.yaml",
    WallFollowerParams: "wall_follower.yaml",
    SafetyParams: "safety.yaml",
    MuxParams: "mux.yaml",
    SimParams: "sim.yaml",
    LockstepParams: "lockstep.yaml",
    TeleopParams: "teleop.yaml",
    ViewParams: "view.yaml",
    Ros2Params: "ros2.yaml",
    HostParams: "host.yaml",
}
CARS_DIR = PARAM_DIR / "cars"  # one file per real car (CarProfile)


def read_mapping(source: Path) -> dict[str, Any]:
    """A YAML file that must hold a mapping; ParamError naming the file otherwise."""
    try:
        data = yaml.safe_load(source.read_text()) or {}
    except OSError as exc:
        raise ParamError(f"{source}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ParamError(f"{source.name}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ParamError(f"{source.name}: expected a mapping of names to values")
    return data


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in top.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def nested(values: dict[str, Any]) -> dict[str, Any]:
    """`values` with each dotted name (`pursuit.lookahead_min`) as the nesting it stands for
    ({"pursuit": {"lookahead_min": ...}}), merged with what is given nested."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        *parents, leaf = name.split(".")
        tree = {leaf: nested(value) if isinstance(value, dict) else value}
        for part in reversed(parents):
            tree = {part: tree}
        out = _merge(out, tree)
    return out


def revised(params: P, values: dict[str, Any]) -> P:
    """`params` with `values` (nested as in its file, or dotted: `pursuit.lookahead_min`) merged
    in, validated as a whole; ParamError naming the first bad field, or an unknown name."""
    try:
        return type(params).model_validate(_merge(params.model_dump(), nested(values)))
    except ValidationError as exc:
        raise ParamError(first_error(exc)) from None


YAML_SUFFIXES = (".yaml", ".yml")


def names_a_file(spec: str | Path) -> bool:
    """Whether a spec on the command line or in a file is a YAML file's path
    (it has a directory or a .yaml suffix), not a name (a packaged profile, a
    built-in course)."""
    text = str(spec)
    return "/" in text or Path(text).suffix.lower() in YAML_SUFFIXES


PACKAGED_PROFILE = "packaged"  # the name of the packaged file itself, as a profile (`lidar: packaged`)


def profile(model: type[Params], path: str | Path) -> Path:
    """A parameter file: a path, or the name of a packaged profile (`realistic` is
    lidar_realistic.yaml beside lidar.yaml; `packaged` the packaged file itself)."""
    text = str(path)
    if names_a_file(text):
        return Path(path)
    if text == PACKAGED_PROFILE:
        return PARAM_DIR / FILES[model]
    stem = Path(FILES[model]).stem
    packaged = PARAM_DIR / f"{stem}_{text}.yaml"
    if not packaged.is_file():
        known = sorted(p.stem[len(stem) + 1:] for p in PARAM_DIR.glob(f"{stem}_*.yaml"))
        raise ParamError(f"{text!r} is neither a parameter file nor a packaged {stem} profile "
                         f"(profiles: {', '.join(known) or 'none'})")
    return packaged


def load(model: type[P], path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> P:
    """Load `model` from its packaged YAML, with the values of the file at
    `path` (which may give only some of them) and then `overrides` on top
    (None values are skipped, so argparse results can be passed straight in)."""
    packaged = PARAM_DIR / FILES[model]
    data = read_mapping(packaged)
    source = packaged
    if path is not None:
        source = profile(model, path)
        data = _merge(data, read_mapping(source))
    data = _merge(data, {k: v for k, v in (overrides or {}).items() if v is not None})
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ParamError(f"{source.name}: {first_error(exc)}") from None


def car_profile_path(spec: str | Path) -> Path:
    """A car file: a path, or the name of a packaged one (runtime/params/cars/NAME.yaml)."""
    if names_a_file(spec):
        return Path(spec)
    path = CARS_DIR / f"{spec}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in CARS_DIR.glob("*.yaml"))
        raise ParamError(f"{spec!r} is neither a car file nor a packaged car (cars: {', '.join(known) or 'none'})")
    return path


def load_car(spec: str | Path) -> CarProfile:
    """A car's profile: each section (car, lidar, ros2) over its packaged file; ParamError naming the file."""
    source = car_profile_path(spec)
    data = read_mapping(source)
    unknown = set(data) - set(CarProfile.model_fields)
    if unknown:
        raise ParamError(f"{source.name}: unknown sections {sorted(unknown)} (sections: car, lidar, ros2)")
    merged = {}
    for section, model in (("car", CarParams), ("lidar", LidarParams), ("ros2", Ros2Params)):
        merged[section] = _merge(read_mapping(PARAM_DIR / FILES[model]), data.get(section) or {})
    try:
        return CarProfile.model_validate(merged)
    except ValidationError as exc:
        raise ParamError(f"{source.name}: {first_error(exc)}") from None
