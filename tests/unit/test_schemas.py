"""Unit tests of schemas/messages.py and schemas/wire.py: the wire contract."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

import schemas
from schemas import (
    MESSAGE_TYPES,
    CarContact,
    CarPair,
    Clock,
    DriveCommand,
    FleetStatus,
    FollowerMode,
    FollowerParamsUpdate,
    FollowerStatus,
    LaserScan,
    LineFeature,
    LoopAck,
    MuxStatus,
    NodeHealth,
    Obstacle,
    ObstacleId,
    OccupancyMap,
    Odometry,
    ParamsReply,
    ParamsUpdate,
    PlacedObstacle,
    Pose2D,
    SafetyStatus,
    SimControlReply,
    SimStatus,
    VehicleState,
    WallEstimate,
    WallLine,
    WireError,
    decode,
    encode,
)
from schemas.wire import encode_json, is_binary

FLOAT32_EPS = float(np.finfo(np.float32).eps)  # the scan's ranges on the wire: float32
LINE = WallLine(distance=1.1, slope=0.05, intercept=1.1, angle=math.atan(0.05), points=120, rms_residual=0.004)
DRIVE = DriveCommand(stamp=1.25, speed=1.0, steering_angle=-0.1, source="nav_0")


def scan(ranges=None, **kw) -> LaserScan:
    fields = dict(stamp=2.0, angle_min=-1.0, angle_max=1.0, angle_increment=0.5, scan_time=0.025,
                  range_min=0.1, range_max=10.0, ranges=[1.0, 2.0, 3.0, 4.0, 5.0] if ranges is None else ranges)
    fields.update(kw)
    return LaserScan(**fields)


SAMPLES = {
    Clock: Clock(stamp=12.5, time_scale=0.0),
    LaserScan: scan([0.5, None, 3.25, 9.0, 0.05]),
    DriveCommand: DRIVE,
    VehicleState: VehicleState(stamp=3.0, x=1.0, y=-2.0, yaw=0.5, speed=1.0, steering_angle=0.1, collided=True,
                               collision_point=(4.0, 1.5), distance_driven=12.0, wall_distance_left=1.5,
                               wall_distance_right=None, paused=True),
    WallLine: LINE,
    WallEstimate: WallEstimate(stamp=4.0, left=LINE, right=None, front_min_range=2.5),
    SafetyStatus: SafetyStatus(stamp=5.0, engaged=True, reason="obstacle", min_range=0.3, threshold=0.5),
    MuxStatus: MuxStatus(stamp=6.0, active="safety", output=DRIVE.model_copy(update={"source": "mux"}),
                         input_age={"teleop": None, "safety": 0.01, "nav_0": 0.3}),
    NodeHealth: NodeHealth(service="perception", wall_time=1.7e9, counters={"received": 10, "rejected": 1}),
    SimControlReply: SimControlReply(ok=True, message="paused", stamp=7.0, paused=True),
    Pose2D: Pose2D(x=1.0, y=2.0, yaw=-0.5),
    Odometry: Odometry(stamp=9.5, speed=1.9, steering_angle=-0.05),
    LineFeature: LineFeature(normal=(0.0, -1.0), distance=1.0, angle=0.0, inliers=300, along_min=-1.0, along_max=2.5,
                             rms_residual=0.01),
    FollowerStatus: FollowerStatus(stamp=9.0, controller="pursuit", side=-1, desired_distance=1.0,
                                   estimated_distance=1.02, speed=2.0, steering_angle=0.1, mode="corner",
                                   path=[(0.0, -0.02), (0.25, -0.01)]),
    FollowerParamsUpdate: FollowerParamsUpdate(side=1, desired_distance=0.8, pursuit={"lookahead_min": 0.9}),
    ParamsReply: ParamsReply(ok=True, message="changed side=1", params={"side": 1}),
    ParamsUpdate: ParamsUpdate(values={"velocity": 1.5, "pursuit": {"lookahead_min": 0.6}}),
    Obstacle: Obstacle(x=3.0, y=1.0, radius=0.15),
    ObstacleId: ObstacleId(id=4),
    PlacedObstacle: PlacedObstacle(id=0, x=3.0, y=1.0, radius=0.15),
    SimStatus: SimStatus(stamp=8.0, map="builtin:u_course", paused=False, time_scale=2.0, realtime_factor=1.97,
                         scans=320, late_commands=1, overruns=0, clock="lockstep", states=321,
                         trajectory_hash="9a" * 32, end_reason="time limit",
                         obstacles=[PlacedObstacle(id=0, x=3.0, y=1.0, radius=0.15)]),
    CarPair: CarPair(cars=("car1", "car2"), gap=0.84),
    CarContact: CarContact(stamp=12.5, cars=("car1", "car2"), x=6.1, y=1.2),
    FleetStatus: FleetStatus(stamp=12.5, cars=["car1", "car2"], closest=[CarPair(cars=("car1", "car2"), gap=0.0)],
                             contacts=[CarContact(stamp=12.5, cars=("car1", "car2"), x=6.1, y=1.2)]),
    LoopAck: LoopAck(service="perception", incarnation="5f1c0a9e3b2d4c6a", sent={"perception/wall": 40},
                     consumed={"scan": 40, "odom": 41}),
    OccupancyMap: OccupancyMap(name="builtin:loop", resolution=0.05, origin=Pose2D(x=-1.0, y=-1.0), width=2,
                               height=1, png="iVBORw0KGgoAAAANSUhEUgAAAAIAAAABCAAAAAA="),
}


def payload(model_sample, **changes) -> bytes:
    """The sample's JSON form with `changes` (... deletes the field)."""
    data = json.loads(encode_json(model_sample))
    for k, v in changes.items():
        if v is ...:
            del data[k]
        else:
            data[k] = v
    return json.dumps(data).encode()


# ---------------------------------------------------------------- round trip


def test_every_message_type_has_a_sample():
    assert set(SAMPLES) == set(MESSAGE_TYPES)
    assert len(MESSAGE_TYPES) == len(set(MESSAGE_TYPES))


@pytest.mark.parametrize("model", MESSAGE_TYPES, ids=lambda m: m.__name__)
def test_round_trip(model):
    msg = SAMPLES[model]
    data = encode(msg)
    assert isinstance(data, bytes)
    back = decode(model, data)
    assert type(back) is model
    if is_binary(model):  # the scan: ranges as float32, null as NaN (schemas/wire.py)
        assert back.model_dump(exclude={"ranges"}) == msg.model_dump(exclude={"ranges"})
        np.testing.assert_allclose(back.ranges_array(), msg.ranges_array(), rtol=FLOAT32_EPS)
        assert decode(model, encode_json(msg)) == msg  # and its JSON form still reads
    else:
        json.loads(data)  # plain JSON
        assert back == msg


def test_round_trip_of_nested_none_and_optional_fields():
    est = WallEstimate(stamp=0.0)
    assert decode(WallEstimate, encode(est)) == est
    assert est.left is None and est.right is None and est.front_min_range is None


def test_unknown_fields_are_ignored():
    data = payload(DRIVE, brand_new_field=42)
    assert decode(DriveCommand, data) == DRIVE


def test_wire_error_is_a_value_error():
    assert issubclass(WireError, ValueError)
    assert schemas.WireError is WireError


def test_messages_are_frozen():
    with pytest.raises(ValidationError):
        DRIVE.speed = 3.0  # type: ignore[misc]


# ------------------------------------------------------------------ errors


def test_laser_scan_wrong_ranges_length():
    with pytest.raises(WireError, match="LaserScan") as exc:
        decode(LaserScan, payload(scan(), ranges=[1.0, 2.0, 3.0]))
    assert "ranges has 3 beams but the angles imply 5" in str(exc.value)


@pytest.mark.parametrize("angle_max", [-1.0, -2.0])
def test_laser_scan_angle_max_not_above_angle_min(angle_max):
    with pytest.raises(WireError, match="invalid LaserScan") as exc:
        decode(LaserScan, payload(scan(), angle_max=angle_max, ranges=[1.0]))
    assert "angle_max" in str(exc.value)


def test_laser_scan_range_max_not_above_range_min():
    with pytest.raises(WireError, match="invalid LaserScan") as exc:
        decode(LaserScan, payload(scan(), range_min=5.0, range_max=5.0))
    assert "range_max" in str(exc.value)


@pytest.mark.parametrize("field", ["stamp", "angle_min", "angle_max", "angle_increment", "scan_time", "range_min",
                                   "range_max", "ranges"])
def test_laser_scan_missing_field(field):
    with pytest.raises(WireError, match="invalid LaserScan") as exc:
        decode(LaserScan, payload(scan(), **{field: ...}))
    assert field in str(exc.value)
    assert "Field required" in str(exc.value)


@pytest.mark.parametrize("data", [b"not json", b"", b"{", b"\xff\xfe", b"[1, 2]", b"null"])
def test_non_json_or_non_object_payload(data):
    with pytest.raises(WireError, match="invalid LaserScan"):
        decode(LaserScan, data)


def test_many_errors_are_summarised():
    with pytest.raises(WireError) as exc:
        decode(LaserScan, b"{}")
    msg = str(exc.value)
    assert msg.startswith("invalid LaserScan: ")
    assert "more)" in msg


@pytest.mark.parametrize("bad", [b"NaN", b"Infinity", b"-Infinity", b"null", b'"fast"'])
def test_drive_command_non_finite_speed(bad):
    data = b'{"stamp": 1.0, "speed": ' + bad + b', "steering_angle": 0.0, "source": "nav_0"}'
    with pytest.raises(WireError, match="invalid DriveCommand") as exc:
        decode(DriveCommand, data)
    assert "speed" in str(exc.value)


def test_drive_command_bad_source_and_negative_stamp():
    with pytest.raises(WireError, match="DriveCommand.*source"):
        decode(DriveCommand, payload(DRIVE, source="autopilot"))
    with pytest.raises(WireError, match="DriveCommand.*stamp"):
        decode(DriveCommand, payload(DRIVE, stamp=-0.1))


def test_the_followers_modes_are_an_enum_whose_values_are_the_wire_s_strings():
    status = SAMPLES[FollowerStatus]
    for mode in FollowerMode:
        sent = status.model_copy(update={"mode": mode})
        assert json.loads(encode(sent))["mode"] == mode.value
        assert decode(FollowerStatus, encode(sent)).mode is mode
    assert [m.value for m in FollowerMode] == ["seed", "follow", "corner", "wrap", "dead_end", "centre", "other_wall",
                                               "blind", "turn_round", "trapped"]
    with pytest.raises(WireError, match="FollowerStatus.*mode"):
        decode(FollowerStatus, encode(status).replace(b'"corner"', b'"cornering"'))


def test_drive_command_constructor_rejects_nan():
    with pytest.raises(ValidationError):
        DriveCommand(stamp=0.0, speed=math.nan, steering_angle=0.0, source="nav_0")


def test_laser_scan_non_positive_increment():
    with pytest.raises(WireError, match="angle_increment"):
        decode(LaserScan, payload(scan(), angle_increment=0.0))


def test_decode_names_the_requested_model():
    with pytest.raises(WireError, match="invalid VehicleState"):
        decode(VehicleState, encode(DRIVE))


# -------------------------------------------------------- ranges & angles


def test_ranges_array_maps_invalid_to_nan():
    s = scan([None, 0.05, 0.1, 10.0, 10.5])  # range_min 0.1, range_max 10
    r = s.ranges_array()
    assert r.dtype == np.float64
    assert np.isnan(r[0]) and np.isnan(r[1]) and np.isnan(r[4])
    assert r[2] == 0.1 and r[3] == 10.0  # the limits are valid


def test_ranges_array_nan_and_negative():
    r = scan([math.nan, -1.0, 0.0, 5.0, math.inf]).ranges_array()
    assert np.isnan(r[[0, 1, 2, 4]]).all()
    assert r[3] == 5.0


def test_ranges_array_all_none():
    r = scan([None] * 5).ranges_array()
    assert r.shape == (5,) and np.isnan(r).all()


def test_inf_range_encodes_as_null_and_decodes_invalid():
    s = scan([1.0, math.inf, 3.0, -math.inf, math.nan])
    data = encode_json(s)
    assert json.loads(data)["ranges"] == [1.0, None, 3.0, None, None]
    back = decode(LaserScan, data)
    assert back.ranges == [1.0, None, 3.0, None, None]
    r = back.ranges_array()
    assert r[0] == 1.0 and r[2] == 3.0
    assert np.isnan(r[[1, 3, 4]]).all()


def test_angles():
    s = scan()
    np.testing.assert_allclose(s.angles(), [-1.0, -0.5, 0.0, 0.5, 1.0], atol=1e-15)


def test_beam_count_for_the_packaged_lidar():
    from runtime.params import LidarParams, load

    lidar = load(LidarParams)
    angle_max = lidar.angle_min + lidar.angle_increment * (lidar.beams - 1)
    assert LaserScan.beam_count(lidar.angle_min, angle_max, lidar.angle_increment) == 1081
    full = LaserScan(stamp=0.0, angle_min=lidar.angle_min, angle_max=angle_max, angle_increment=lidar.angle_increment,
                     scan_time=1 / lidar.rate_hz, range_min=lidar.range_min, range_max=lidar.range_max,
                     ranges=[1.0] * 1081)
    back = decode(LaserScan, encode(full))
    assert back.angles()[540] == pytest.approx(0.0, abs=1e-12)
    assert len(back.ranges_array()) == 1081


# ------------------------------------------------------------ accessors


def test_side_accessors():
    state = SAMPLES[VehicleState]
    assert state.wall_distance(+1) == 1.5 and state.wall_distance(-1) is None
    est = SAMPLES[WallEstimate]
    assert est.wall(+1) == LINE and est.wall(-1) is None


def test_defaults():
    assert Clock(stamp=0.0).time_scale == 1.0
    assert scan().frame_id == "laser" and scan().time_increment == 0.0
    v = decode(VehicleState, payload(SAMPLES[VehicleState], paused=..., collision_point=...,
                                     wall_distance_left=..., wall_distance_right=...))
    assert v.paused is False and v.collision_point is None and v.wall_distance_left is None


def test_an_oversized_payload_is_refused_unread():
    huge = b"[" + b"0," * 1_000_000 + b"0]"  # 2 MB: a 10^6-element array
    with pytest.raises(WireError, match="more than its limit"):
        decode(DriveCommand, huge)
    with pytest.raises(WireError, match="more than its limit of 262144"):
        decode(LaserScan, huge)
