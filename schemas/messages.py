"""Message models. Field names follow the ROS messages they replace
(sensor_msgs/LaserScan, ackermann_msgs/AckermannDrive) so ROS users read them
without a glossary. Times are seconds of *simulated* time (`stamp`), the time
the sim publishes on `clock`; nothing on the wire carries the wall clock
except `NodeHealth`.
"""
from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, StrictBool, StrictInt, StrictStr, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
Stamp = Annotated[float, Field(ge=0.0, allow_inf_nan=False, description="simulated time, s")]
# Who may send a drive command: the mux inputs (runtime/params/mux.yaml gives each its key,
# priority and timeout) and the mux itself, for the stop it commands with no valid input.
DriveInput = Literal["teleop", "safety", "nav_0"]
DriveSource = Literal[DriveInput, "mux"]


def beam_angles(angle_min: float, angle_increment: float, count: int) -> np.ndarray:
    """The angle of each beam of a scan, as sensor_msgs/LaserScan defines them."""
    return angle_min + angle_increment * np.arange(count)


MAX_PATH_POINTS = 256  # FollowerStatus.path: ours reports about 25 (6 m at 0.25 m), a denser planner fits
MAX_BEAMS = 16384  # beams a scan may have: ours has 1081, 2-D scanners on the market up to a few thousand


class _Derived:
    """A value computed from a message's fields and kept beside them (never one of them): every
    holder equals every other, so it takes no part in the message's equality."""

    __slots__ = ("value",)

    def __init__(self) -> None:
        self.value: Any = None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Derived)

    __hash__ = None  # type: ignore[assignment]


class Message(BaseModel):
    """Every message on the bus: frozen. Unknown fields are ignored so a newer publisher can add
    fields without breaking older subscribers; missing or mistyped fields are errors."""

    model_config = ConfigDict(extra="ignore", frozen=True)


class Clock(Message):
    """The sim's time base (like ROS /clock); every service computes with it."""

    stamp: Stamp
    time_scale: Finite = Field(1.0, description="requested sim seconds per wall second; 0 = as fast as possible")


class ScanHeader(Message):
    """A scan's fields but its ranges, with LaserScan's checks on them. `LaserScan` is the message;
    `ScanFrame` is how the control loop reads one (its ranges kept as the float32 array off the
    wire). What reads ranges (`ranges_raw`, `ranges_array`) reads them from either."""

    stamp: Stamp
    frame_id: str = "laser"
    angle_min: Finite
    angle_max: Finite
    angle_increment: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    time_increment: Finite = 0.0
    scan_time: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    range_min: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    range_max: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    _ranges_array: _Derived = PrivateAttr(default_factory=_Derived)  # ranges_array(), once computed
    if TYPE_CHECKING:  # a model with private attributes: pydantic gives each instance a dict of them
        __pydantic_private__: dict[str, Any]

    @model_validator(mode="after")
    def _ordered(self) -> "ScanHeader":
        if self.angle_max <= self.angle_min:
            raise ValueError(f"angle_max ({self.angle_max}) must exceed angle_min ({self.angle_min})")
        if self.range_max <= self.range_min:
            raise ValueError(f"range_max ({self.range_max}) must exceed range_min ({self.range_min})")
        self.beam_count(self.angle_min, self.angle_max, self.angle_increment)  # ValueError past MAX_BEAMS
        return self

    @staticmethod
    def beam_count(angle_min: float, angle_max: float, angle_increment: float) -> int:
        """How many beams the angles imply; ValueError past MAX_BEAMS. Finite angles can still imply
        an infinite count (a span of 3e308, an increment of 5e-324), which int() cannot take."""
        steps = (angle_max - angle_min) / angle_increment
        if not steps < MAX_BEAMS:  # inf and NaN included
            raise ValueError(f"the angles imply {steps:.4g} beams, more than {MAX_BEAMS}")
        return int(round(steps)) + 1

    def beams(self) -> int:
        """How many ranges the angles imply (how many a valid scan has)."""
        return self.beam_count(self.angle_min, self.angle_max, self.angle_increment)

    def beam_mismatch(self, count: int) -> str | None:
        """Why `count` ranges do not fit the angles; None if they do."""
        expected = self.beams()
        return None if count == expected else f"ranges has {count} beams but the angles imply {expected}"

    def angles(self) -> np.ndarray:
        """Each beam's angle, rad, as many as the angles imply."""
        return beam_angles(self.angle_min, self.angle_increment, self.beams())

    def ranges_raw(self) -> np.ndarray:
        """Ranges as sent, as a fresh float64 array, no return as NaN, nothing else masked: for a consumer
        that masks them itself on the way to something else (perception's beams, in one pass)."""
        raise NotImplementedError("a header has no ranges: LaserScan and ScanFrame do")

    def ranges_array(self) -> np.ndarray:
        """Ranges as float64 with every invalid return (null, NaN, inf, out of
        [range_min, range_max]) set to NaN, as REP 117 asks consumers to treat them
        (a fresh array each call: the caller may change it). Computed on first use, so on the
        node's thread rather than in the decoder on Zenoh's."""
        derived = self.__pydantic_private__["_ranges_array"]  # directly: `self._x` is a Python-level lookup
        if derived.value is None:
            r = self.ranges_raw()
            # Out of [range_min, range_max] (inf included) -> NaN; a NaN fails both tests and stays NaN.
            r[(r < self.range_min) | (r > self.range_max)] = np.nan
            derived.value = r
        return derived.value.copy()


class LaserScan(ScanHeader):
    """sensor_msgs/LaserScan. A range outside [range_min, range_max], or null
    (how JSON carries inf/NaN), means no valid return for that beam."""

    # 1081 beams are about 9 KB of JSON; a 4096-beam scanner's would be under 100 KB.
    max_payload_bytes: ClassVar[int] = 256 * 1024

    # Checked while parsing, so a payload of 85,000 bad entries costs one error, not one per entry.
    ranges: list[Optional[float]] = Field(max_length=MAX_BEAMS)
    _ranges_source: _Derived = PrivateAttr(default_factory=_Derived)  # the binary decoder's float32 ranges

    @model_validator(mode="after")
    def _consistent(self) -> "LaserScan":
        mismatch = self.beam_mismatch(len(self.ranges))
        if mismatch is not None:
            raise ValueError(mismatch)
        return self

    def ranges_raw(self) -> np.ndarray:
        """Ranges as sent, as a fresh float64 array (null as NaN): from the binary decoder's float32
        ranges if it kept them, else from the list."""
        source = self.__pydantic_private__["_ranges_source"].value
        return np.array(self.ranges, dtype=np.float64) if source is None else source.astype(np.float64)

    def keep_ranges_source(self, ranges: np.ndarray) -> None:
        """Start ranges_array() from `ranges` (one per beam, as `ranges` holds them; float32 as the
        binary decoder reads them, schemas/wire.py) rather than from the list: one numpy cast instead
        of reading a thousand Python floats. Kept as it is (a read-only view of the payload will do)."""
        self.__pydantic_private__["_ranges_source"].value = ranges  # as in ranges_array: no pydantic lookup


class ScanFrame(ScanHeader):
    """A LaserScan as the control loop reads it (schemas.wire.decode_scan_frame): the header validated
    as LaserScan's, the ranges the float32 array off the wire, never the list of a thousand Python
    floats that building a LaserScan costs (most of a scan's decoding). Not a message of its own:
    `message()` is the LaserScan it was read from."""

    _ranges: _Derived = PrivateAttr(default_factory=_Derived)  # one per beam; NaN: no return

    def __eq__(self, other: object) -> bool:
        """The same header and the same ranges (NaN where the other has NaN)."""
        if not isinstance(other, ScanFrame):
            return NotImplemented
        mine, theirs = self.__pydantic_private__["_ranges"].value, other.__pydantic_private__["_ranges"].value
        return super().__eq__(other) and np.array_equal(mine, theirs, equal_nan=True)

    __hash__ = None  # type: ignore[assignment]  # the ranges are an array: a frame is compared, not hashed

    @classmethod
    def of(cls, header: dict[str, Any], ranges: np.ndarray) -> "ScanFrame":
        """The frame of a header's fields and its ranges (float32 or float64, NaN for no return, kept
        as they are: a read-only view of a payload will do). pydantic's ValidationError for a bad
        header, ValueError if the ranges' count does not fit its angles."""
        frame = cls.model_validate(header)
        mismatch = frame.beam_mismatch(len(ranges))
        if mismatch is not None:
            raise ValueError(mismatch)
        frame.__pydantic_private__["_ranges"].value = ranges
        return frame

    @classmethod
    def of_message(cls, scan: LaserScan) -> "ScanFrame":
        """The frame of a LaserScan: its header, and its ranges as sent (null as NaN)."""
        return cls.of(scan.model_dump(exclude={"ranges"}), scan.ranges_raw())

    def ranges_raw(self) -> np.ndarray:
        """Ranges as sent, as a fresh float64 array (NaN: no return)."""
        return self.__pydantic_private__["_ranges"].value.astype(np.float64)

    def message(self) -> LaserScan:
        """The LaserScan (NaN ranges stay NaN: valid floats, and JSON's null)."""
        return LaserScan.model_validate({**self.model_dump(), "ranges": self.ranges_raw().tolist()})


class DriveCommand(Message):
    """ackermann_msgs/AckermannDrive, reduced to what the car obeys."""

    stamp: Stamp
    speed: Finite = Field(description="m/s, forward positive")
    steering_angle: Finite = Field(description="rad, left positive")
    source: DriveSource


class VehicleState(Message):
    """Ground truth from the sim. Wall distances are from the LiDAR to the
    nearest wall in that half-plane (left: y > 0 in the laser frame), computed
    from the map with no noise; None when no wall is within the LiDAR range."""

    stamp: Stamp
    x: Finite
    y: Finite
    yaw: Finite
    speed: Finite
    steering_angle: Finite
    collided: bool
    collision_point: Optional[tuple[Finite, Finite]] = None
    distance_driven: Finite
    wall_distance_left: Optional[Finite] = None
    wall_distance_right: Optional[Finite] = None
    obstacle_clearance: Optional[Finite] = Field(
        None, description="smallest gap between the footprint and an obstacle since the last state, m")
    mit_mean_abs_y_left: Optional[Finite] = Field(
        None, description="MIT wall_follower test measure: mean |y| of noise-free beams with y > 0, 0 < x < 1.5 m")
    mit_mean_abs_y_right: Optional[Finite] = Field(None, description="the same for y < 0")
    paused: bool = False
    watchdog: bool = Field(False, description="the car-side watchdog is braking: no fresh drive command")
    # The body's motion (car.yaml `model`; the kinematic model's wheels never slip: slip angle 0):
    slip_angle: Finite = Field(0.0, description="rad, between the heading and the velocity at the centre of gravity")
    yaw_rate: Finite = Field(0.0, description="rad/s, left positive")
    lateral_acceleration: Finite = Field(0.0, description="m/s^2, left positive")
    sliding: bool = Field(False, description="an axle's tires at their friction limit: the car slides")

    def wall_distance(self, side: int) -> Optional[float]:
        """The true distance from the LiDAR to the nearest wall on `side` (+1 left, -1 right), m; None: none."""
        return self.wall_distance_left if side > 0 else self.wall_distance_right

    def mit_mean_abs_y(self, side: int) -> Optional[float]:
        """The MIT test measure on `side` (+1 left, -1 right): mean |y| of its noise-free beams, m."""
        return self.mit_mean_abs_y_left if side > 0 else self.mit_mean_abs_y_right


class WallLine(Message):
    """A wall fitted as the line y = slope*x + intercept in the laser frame."""

    distance: Finite = Field(description="perpendicular distance from the LiDAR to the line, m")
    slope: Finite
    intercept: Finite
    angle: Finite = Field(description="atan(slope): the wall's direction relative to the car's heading, rad")
    points: int = Field(ge=0, description="beams used in the fit")
    rms_residual: Finite


class Opening(Message):
    """Free space past the forward end of a side wall (perception/openings.py)."""

    start: Finite = Field(description="where the wall ends, m ahead of the normal's foot along the wall")
    width: Finite = Field(description="length of the gap along the wall's line before the wall resumes or "
                                      "something stands in it, m (at most perception's opening_check_length)")
    depth: Finite = Field(description="free depth behind the line seen through the gap (90th percentile over its "
                                      "beams), along the line's normal, m")


class LineFeature(Message):
    """A wall found by the robust fit: the line n.p = distance in the laser
    frame, n the unit normal from the LiDAR toward the wall."""

    normal: tuple[Finite, Finite]
    distance: Finite = Field(description="perpendicular distance from the LiDAR, m")
    angle: Finite = Field(description="the wall's direction relative to the heading, rad, in (-pi/2, pi/2]")
    inliers: int = Field(ge=0)
    along_min: Finite = Field(description="extent of the inliers along the wall's direction (-n_y, n_x), "
                                          "measured from the foot of the normal, m")
    along_max: Finite
    rms_residual: Finite
    opening: Optional[Opening] = Field(None, description="side walls: the opening past their forward end, if any")


class Odometry(Message):
    """What the car measures of itself (the VESC's speed, the servo's angle), with every scan."""

    stamp: Stamp
    speed: Finite
    steering_angle: Finite


class ArcClearance(Message):
    """How far the car may drive along one steering arc, from perception's local map."""

    curvature: Finite = Field(description="of the rear axle's path, 1/m, + to the left")
    forward: Finite = Field(description="free travel driving forward, m (at most the map's forward horizon)")
    reverse: Finite = Field(description="free travel in reverse through space seen free, m (at most the reverse "
                                        "horizon)")


class PathClearance(Message):
    """How far the car may drive, as the predictive safety controller judges it, if it is steered to one
    steering angle now: its footprint swept from the steering at the scan, turning toward `steering` at
    the servo's rate (runtime/swept.py), to the first LiDAR return."""

    steering: Finite = Field(description="the steering angle commanded, rad, + to the left")
    distance: Finite = Field(description="rear-axle travel to the first contact, m (at most perception's horizon)")


class WallEstimate(Message):
    """Perception's view of the walls, per scan: the seed's least-squares fits
    (`left`, `right`), the robust fits (`left_robust`, `right_robust`, and the
    wall across the path ahead, `front`), the nearest return in the front cone
    and the free length of the car-wide lane straight ahead. None where too few
    beams support a fit."""

    stamp: Stamp
    left: Optional[WallLine] = None
    right: Optional[WallLine] = None
    left_robust: Optional[LineFeature] = None
    right_robust: Optional[LineFeature] = None
    front: Optional[LineFeature] = None
    front_min_range: Optional[Finite] = None
    free_ahead: Optional[Finite] = None
    odometry: Optional[Odometry] = Field(None, description="the car's measured motion when the scan came")
    clearance: Optional[list[ArcClearance]] = Field(
        None, description="free travel along steering arcs, forward and in reverse (at low speed only)")
    path_clearance: Optional[list[PathClearance]] = Field(
        None, description="free travel per steering command, as the safety controller sweeps it, from "
                          "full right to full left lock")

    def wall(self, side: int) -> Optional[WallLine]:
        """The seed's fit of the wall on `side` (+1 left, -1 right)."""
        return self.left if side > 0 else self.right

    def robust(self, side: int) -> Optional[LineFeature]:
        """The robust fit of the wall on `side` (+1 left, -1 right)."""
        return self.left_robust if side > 0 else self.right_robust


class FollowerMode(StrEnum):
    """What the wall follower is doing (FollowerStatus.mode, the `Plan` of services/wall_follower/plan.py);
    on the wire, the value."""

    SEED = "seed"  # the seed's PD law (services/wall_follower/controller.py)
    # pursuit's (services/wall_follower/pursuit.py):
    FOLLOW = "follow"  # along the followed wall, desired_distance off it
    CORNER = "corner"  # round a concave corner, onto the wall ahead
    WRAP = "wrap"  # round the end of the followed wall, into an opening (the left-hand rule)
    DEAD_END = "dead_end"  # a corner with no way out: no turn planned, braking
    CENTRE = "centre"  # a corridor narrower than twice desired_distance: its middle
    OTHER_WALL = "other_wall"  # the followed wall lost: the lane held against the other wall
    BLIND = "blind"  # no wall seen: straight ahead, at blind_speed
    # the supervisor's, round any follower (services/wall_follower/recovery.py):
    TURN_ROUND = "turn_round"  # stuck: a multi-point turn
    TRAPPED = "trapped"  # stuck, and no leg can move the car: waiting


class SpeedLimit(StrEnum):
    """Which limit set the follower's speed (FollowerStatus.speed_limit; services/wall_follower/speed_plan.py);
    on the wire, the value."""

    CRUISE = "cruise"  # the top speed asked for: wall_follower.yaml `velocity`
    CURVATURE = "curvature"  # the lateral acceleration on the arc steered
    CORNER = "corner"  # braking in time for a corner's arc ahead
    BRAKING = "braking"  # stopping within the free travel ahead, before the safety controller would
    BLIND = "blind"  # no wall seen: blind_speed
    MINIMUM = "minimum"  # the slowest the curve limits may make the car: min_speed


class FollowerStatus(Message):
    """What the wall follower estimated and decided, per scan."""

    stamp: Stamp
    controller: str = Field(description="the wall follower that decided (wall_follower.yaml `controller`)")
    side: int
    desired_distance: Finite
    estimated_distance: Optional[Finite] = Field(None, description="the controller's own wall distance estimate, m")
    speed: Finite
    steering_angle: Finite
    mode: FollowerMode
    speed_limit: Optional[SpeedLimit] = Field(None, description="pursuit: which limit set `speed`; None: the "
                                                                "follower does not say (seed, a manoeuvre)")
    path: Optional[list[tuple[Finite, Finite]]] = Field(
        None, max_length=MAX_PATH_POINTS,
        description="pursuit: the planned path, a point every few decimetres from the car's foot point on, in the "
                    "base_link frame (rear axle, x forward) of the scan's time, m; None: no path (seed, blind, "
                    "a manoeuvre)")


# A parameter's value in a run-time change: a scalar, or a section's mapping of them, which may hold
# sections of its own, one level (no lists: the parameters changed this way have none; NaN and the
# infinities are no parameter's value).
ParamScalar = Union[StrictBool, StrictInt, Finite, StrictStr]
ParamValue = Union[ParamScalar, dict[str, Union[ParamScalar, dict[str, ParamScalar]]]]


class FollowerParamsUpdate(Message):
    """A change of the wall follower's parameters (wall_follower/params), as `ros2 param set` does them:
    each name as in wall_follower.yaml, at the top (`{"velocity": 1.5}`), as a section's mapping
    (`{"pursuit": {"lookahead_min": 0.6}}`) or dotted (`{"pursuit.lookahead_min": 0.6}`); names left
    out stay as they are. Which names there are depends on the controllers the follower has
    registered (each with its section), so the follower checks them: it validates the result as a
    whole and refuses an unknown name or a bad value with the reason (ParamsReply)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    __pydantic_extra__: dict[str, ParamValue] = Field(init=False)

    @property
    def values(self) -> dict[str, Any]:
        """The names to change and their new values, as given."""
        return dict(self.__pydantic_extra__ or {})


class ParamsUpdate(Message):
    """A change of a service's parameters (`<service>/params/set`, like `ros2 param set`): the
    names to change and their new values, nested as in the service's parameter file; the rest
    stay as they are. The service validates the result as a whole and refuses it if invalid."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    values: dict[str, Any] = Field(min_length=1)


class ParamsReply(Message):
    """The answer to a parameter query (`<service>/params/get|set`, wall_follower/params): done or
    refused, why, and the parameters in force after it."""

    ok: bool
    message: str
    params: dict


class SafetyStatus(Message):
    """The safety controller's verdict (safety/status): on each scan, and the fail-safe's stop
    while no scan comes; stopping or not, why, and what it was judged on."""

    stamp: Stamp
    controller: str = "seed"
    engaged: bool = Field(description="True while the safety controller is publishing stops")
    reason: str
    min_range: Optional[Finite] = None
    threshold: Optional[Finite] = Field(None, description="the seed controller's fixed threshold, m")
    stop_distance: Optional[Finite] = Field(None, description="predictive: distance needed to stop now, m")
    path_distance: Optional[Finite] = Field(
        None, description="predictive: arc length to the first contact of the swept footprint, m (None: clear)")
    ittc: Optional[Finite] = Field(None, description="F1TENTH's instantaneous time to collision, min over beams, s")


class MuxStatus(Message):
    """What the mux forwarded and why (mux/status), with every output: the input in force, each
    input's age, the locks engaged and the limits held to."""

    stamp: Stamp
    active: Optional[DriveSource] = Field(
        description="the input whose command is being forwarded; None = no valid input, stopping")
    output: DriveCommand
    input_age: dict[str, Optional[Finite]] = Field(
        description="seconds since each input's last message; None = never heard")
    locked: list[str] = Field(default_factory=list, description="the mux locks engaged now (mux.yaml `locks`)")
    lock_reason: Optional[str] = Field(None, description="why inputs are masked; None: no lock engaged")
    limited: bool = Field(False, description="the output's speed is held to the crawl speed by a lock")
    clamped: bool = Field(False, description="the forwarded command asked for more speed or steering than the car's "
                                             "limits (car.yaml) and was held to them")
    clamped_total: int = Field(0, ge=0, description="outputs held to the car's limits since the mux started")


class NodeHealth(Message):
    """Published by every node about once a second: what it received,
    rejected and dropped, so a remote monitor sees bad input being counted."""

    service: str
    wall_time: Finite
    counters: dict[str, int]
    # Who it is and what it uses, for `racecar nodes` and `racecar keys` (like `ros2 node info`):
    role: Optional[str] = Field(None, description="the role it authenticated as (runtime/access.py)")
    host: Optional[str] = Field(None, description="the host name of the machine it runs on")
    pid: Optional[int] = Field(None, ge=0, description="its process id there")
    publishes: list[str] = Field(default_factory=list, description="keys it publishes on, relative to the namespace")
    subscribes: list[str] = Field(default_factory=list, description="keys it subscribes to, relative to the namespace")


class Pose2D(Message):
    """A pose in the map frame, of the rear axle (sim/reset, like ROS /initialpose)."""

    x: Finite
    y: Finite
    yaw: Finite = 0.0


class Obstacle(Message):
    """A round obstacle (a cone, a person) in the map frame (sim/obstacles/add)."""

    x: Finite
    y: Finite
    radius: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class ObstacleId(Message):
    """Which obstacle to remove (sim/obstacles/remove)."""

    id: int


class PlacedObstacle(Obstacle):
    """An obstacle in the sim's world (SimStatus.obstacles), with the id that removes it."""

    id: int


class SimControlReply(Message):
    """The sim's answer to a control query (sim/pause, resume, reset, obstacles/add|remove): done or
    refused, why, and the sim time and pause state after it; an added obstacle's id."""

    ok: bool
    message: str
    stamp: Stamp
    paused: bool
    obstacle_id: Optional[int] = None


MAX_RECENT_RESTS = 8  # SimStatus.recent_rests: a fault's stop, and the stops of a few restarts after it


class SimStatus(Message):
    """The sim's own account of a run, about twice a second (wall clock)."""

    stamp: Stamp
    map: str
    paused: bool
    time_scale: Finite
    realtime_factor: Optional[Finite] = Field(description="sim seconds per wall second achieved while running")
    scans: int
    late_commands: int = Field(description="scans whose drive command had not arrived by the next scan")
    overruns: int = Field(description="times the sim fell too far behind its schedule to catch up")
    watchdog_stops: int = Field(0, description="times the car-side watchdog braked the car: drive commands stopped")
    watchdog_engaged: bool = Field(False, description="braking, or at rest, for want of a fresh drive command")
    watchdog_tripped_at: Optional[Finite] = Field(None, description="sim time the watchdog last braked the car")
    came_to_rest_at: Optional[Finite] = Field(None, description="sim time the car last stopped moving")
    distance_at_rest: Optional[Finite] = Field(None, description="distance driven when it did, m")
    recent_rests: list[tuple[Finite, Finite]] = Field(
        default_factory=list, max_length=MAX_RECENT_RESTS,
        description="(sim time, distance driven in m) of the car's last stops, oldest first")
    obstacles: list[PlacedObstacle]
    clock: Literal["realtime", "lockstep"] = Field(
        "realtime", description="realtime: steps on the wall clock at time_scale; lockstep: steps as soon as the "
                                "control loop has answered each scan (deterministic)")
    states: int = Field(0, description="sim/state messages published so far")
    trajectory_hash: Optional[str] = Field(
        None, description="SHA-256 over the run's own states (each scan's and the last), not those sent on a "
                          "query: equal hashes, equal runs")
    lockstep_error: Optional[str] = Field(None, description="why a lockstep run stopped: who did not answer")
    end_reason: Optional[str] = Field(None, description="why the sim paused itself: the run's end (time limit, "
                                                        "end zone, collision, at rest)")


CAR_NAME_PATTERN = r"[A-Za-z0-9_-]{1,32}"  # one key segment: no /, *, $ or spaces
CarName = Annotated[str, Field(pattern=f"^{CAR_NAME_PATTERN}$",
                                description="a car of a fleet: its namespace, one key segment")]


class CarPair(Message):
    """Two cars of a fleet, in name order, and the least gap between their bodies so far."""

    cars: tuple[CarName, CarName]
    gap: Annotated[float, Field(ge=0.0, allow_inf_nan=False, description="m, 0 once they have touched")]


class CarContact(Message):
    """Two cars of a fleet coming into touch: both stop there, as a car that hits a wall does."""

    stamp: Stamp
    cars: tuple[CarName, CarName]
    x: Finite
    y: Finite


class FleetStatus(Message):
    """A fleet sim's account of the cars together (sim/fleet), with every SimStatus: each car's own
    status is on <car>/sim/status."""

    stamp: Stamp
    cars: list[CarName]
    closest: list[CarPair] = Field(description="every pair's closest approach so far")
    contacts: list[CarContact] = Field(description="every time two cars came into touch, in time order")


class LoopAck(Message):
    """A control-loop service's account of its traffic (lockstep/<service>), sent after it has
    handled what it had while a lockstep sim listens: how many messages it has published and
    consumed (handled, rejected or dropped) per key since it started. The sim steps on only
    once every message of the loop has been consumed by every service that subscribes to it."""

    service: str
    incarnation: str = Field(description="random per process start: a new one is a restarted service")
    sent: dict[str, int] = Field(description="messages published per key (relative), since start")
    consumed: dict[str, int] = Field(description="messages handled, rejected or dropped per subscribed key")


class OccupancyMap(Message):
    """The map the sim drives in, as ROS map_server serves it (nav_msgs/OccupancyGrid's
    geometry), the cells as a PNG: `sim/map`'s reply, for views and recordings."""

    name: str
    resolution: Annotated[float, Field(gt=0.0, allow_inf_nan=False, description="m per cell")]
    origin: Pose2D = Field(description="map-frame pose of the lower-left corner of cell (0, 0)")
    width: Annotated[int, Field(ge=1, description="cells per row")]
    height: Annotated[int, Field(ge=1, description="rows")]
    png: str = Field(description="base64 8-bit grey PNG, top row first as in a map_server image: 0 occupied, 255 free")


MESSAGE_TYPES: tuple[type[Message], ...] = (
    Clock,
    LaserScan,
    DriveCommand,
    VehicleState,
    WallLine,
    LineFeature,
    WallEstimate,
    FollowerStatus,
    FollowerParamsUpdate,
    ParamsUpdate,
    ParamsReply,
    Odometry,
    SafetyStatus,
    MuxStatus,
    NodeHealth,
    LoopAck,
    Pose2D,
    Obstacle,
    ObstacleId,
    PlacedObstacle,
    SimControlReply,
    SimStatus,
    CarPair,
    CarContact,
    FleetStatus,
    OccupancyMap,
)

