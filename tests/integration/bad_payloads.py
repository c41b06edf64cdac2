"""Hypothesis strategies for bad input: payloads that no node of the stack may
accept on a given key. Each strategy yields bytes; `draw_pool` collects a pool of
them (Hypothesis as a generator, not as a test runner) and `is_invalid` is the
judge: a payload counts as bad only if the bus would reject it, i.e.
`schemas.decode(model, payload)` raises `WireError` (or, for a query that takes no
payload, it is not empty). Valid messages never slip into a barrage, so every
payload sent must show up in the receiver's `<key>.invalid` counter."""
from __future__ import annotations

import json
from typing import Any, Callable, Iterator

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

from runtime.params import LidarParams, load
from schemas import (
    Clock,
    DriveCommand,
    FollowerParamsUpdate,
    LaserScan,
    LoopAck,
    MuxStatus,
    Obstacle,
    ObstacleId,
    Odometry,
    Pose2D,
    SafetyStatus,
    WallEstimate,
    WireError,
    decode,
)

NON_FINITE = ("NaN", "Infinity", "-Infinity", "1e999")  # JSON text pydantic parses as a non-finite float
BIG_ARRAY_LENGTH = 10 ** 6
DEEP_NESTING = 10 ** 5
_SENTINEL = "\u0000non-finite\u0000"  # stands for the leaf to replace until the JSON text is written

# ------------------------------------------------------------------ judging


def is_invalid(model: type[BaseModel] | None, payload: bytes) -> bool:
    """Whether the bus rejects `payload` on a key of type `model` (None: a query
    that takes no payload). Anything but WireError from decode is a bug and propagates."""
    if model is None:
        return len(payload) > 0
    try:
        decode(model, payload)
    except WireError:
        return True
    return False


def draw_pool(strategy: st.SearchStrategy[bytes], size: int) -> list[bytes]:
    """Up to `size` examples of `strategy` (fewer if it has fewer distinct values)."""
    pool: list[bytes] = []

    @settings(max_examples=size, database=None, phases=[Phase.generate], deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def collect(payload: bytes) -> None:
        pool.append(payload)

    collect()
    return pool


# ------------------------------------------------------- valid messages (bases)
LIDAR = load(LidarParams)


def _floats(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


_STAMP = _floats(0.0, 1e4)
_ANY = _floats(-1e3, 1e3)
_POSITIVE = _floats(0.01, 10.0)


def _scan(stamp: float, wall: float) -> dict:
    """A valid LaserScan of the packaged LiDAR with a straight right wall `wall` m away."""
    angles = LIDAR.beam_angles
    with np.errstate(divide="ignore"):
        ranges = np.where(np.sin(angles) < -0.1, -wall / np.sin(angles), np.inf)
    ranges[ranges > LIDAR.range_max] = np.inf
    return {"stamp": stamp, "frame_id": "laser", "angle_min": LIDAR.angle_min,
            "angle_max": LIDAR.angle_min + LIDAR.angle_increment * (LIDAR.beams - 1),
            "angle_increment": LIDAR.angle_increment, "time_increment": 0.0, "scan_time": 1.0 / LIDAR.rate_hz,
            "range_min": LIDAR.range_min, "range_max": LIDAR.range_max,
            "ranges": [float(r) if np.isfinite(r) else None for r in ranges]}


def _wall_line() -> st.SearchStrategy[dict]:
    return st.fixed_dictionaries({"distance": _POSITIVE, "slope": _ANY, "intercept": _ANY, "angle": _ANY,
                                  "points": st.integers(0, 1081), "rms_residual": _POSITIVE})


def _line_feature() -> st.SearchStrategy[dict]:
    return st.fixed_dictionaries({"normal": st.tuples(_ANY, _ANY), "distance": _POSITIVE, "angle": _ANY,
                                  "inliers": st.integers(0, 1081), "along_min": _ANY, "along_max": _ANY,
                                  "rms_residual": _POSITIVE})


# A valid message of each type, as the JSON object the wire carries. Every float field is set, so the
# non-finite strategy can reach each of them.
_VALID_OBJECTS: dict[type[BaseModel], st.SearchStrategy[dict]] = {
    Clock: st.fixed_dictionaries({"stamp": _STAMP, "time_scale": _POSITIVE}),
    LaserScan: st.builds(_scan, _STAMP, _floats(0.3, 5.0)),
    DriveCommand: st.fixed_dictionaries({"stamp": _STAMP, "speed": _floats(-4, 4), "steering_angle": _floats(-1, 1),
                                         "source": st.sampled_from(["teleop", "safety", "nav_0", "mux"])}),
    Odometry: st.fixed_dictionaries({"stamp": _STAMP, "speed": _floats(-4, 4), "steering_angle": _floats(-1, 1)}),
    WallEstimate: st.fixed_dictionaries({
        "stamp": _STAMP, "left": _wall_line(), "right": _wall_line(), "left_robust": _line_feature(),
        "right_robust": _line_feature(), "front": _line_feature(), "front_min_range": _POSITIVE,
        "free_ahead": _POSITIVE}),
    SafetyStatus: st.fixed_dictionaries({
        "stamp": _STAMP, "controller": st.sampled_from(["seed", "predictive"]), "engaged": st.booleans(),
        "reason": st.text(max_size=20), "min_range": _POSITIVE, "threshold": _POSITIVE,
        "stop_distance": _POSITIVE, "path_distance": _POSITIVE, "ittc": _POSITIVE}),
    MuxStatus: st.fixed_dictionaries({
        "stamp": _STAMP, "active": st.sampled_from(["teleop", "safety", "nav_0", None]),
        "output": st.fixed_dictionaries({"stamp": _STAMP, "speed": _floats(-4, 4), "steering_angle": _floats(-1, 1),
                                         "source": st.just("mux")}),
        "input_age": st.fixed_dictionaries({"nav_0": _POSITIVE}), "locked": st.just([]), "limited": st.booleans()}),
    Pose2D: st.fixed_dictionaries({"x": _ANY, "y": _ANY, "yaw": _floats(-3.14, 3.14)}),
    Obstacle: st.fixed_dictionaries({"x": _ANY, "y": _ANY, "radius": _POSITIVE}),
    ObstacleId: st.fixed_dictionaries({"id": st.integers(-10 ** 6, 10 ** 6)}),
    FollowerParamsUpdate: st.fixed_dictionaries({
        "controller": st.sampled_from(["pursuit", "seed"]), "side": st.sampled_from([-1, 1]),
        "velocity": _floats(0.0, 4.0), "desired_distance": _POSITIVE, "kp": _ANY, "kd": _ANY, "ki": _ANY,
        "pursuit": st.fixed_dictionaries({"lookahead_min": _POSITIVE})}),
    LoopAck: st.fixed_dictionaries({
        "service": st.sampled_from(["perception", "mux"]), "incarnation": st.text(max_size=16),
        "sent": st.dictionaries(st.sampled_from(["perception/wall", "drive/out"]), st.integers(0, 10 ** 6),
                                min_size=1),
        "consumed": st.dictionaries(st.sampled_from(["scan", "odom"]), st.integers(0, 10 ** 6), min_size=1)}),
}
# What a confused client might send to a query that takes no payload.
_PAYLOAD_FREE_GUESSES = (Pose2D, Obstacle, ObstacleId, Clock)


def valid_objects(model: type[BaseModel]) -> st.SearchStrategy[dict]:
    """Valid messages of `model` as JSON objects (checked: the model accepts each)."""
    def checked(obj: dict) -> dict:
        model.model_validate_json(json.dumps(obj))  # raises if the base itself were invalid
        return obj
    return _VALID_OBJECTS[model].map(checked)


def _bases(model: type[BaseModel] | None) -> st.SearchStrategy[dict]:
    if model is None:
        return st.one_of([valid_objects(m) for m in _PAYLOAD_FREE_GUESSES])
    return valid_objects(model)


# ----------------------------------------------------------------- JSON walking
JsonPath = tuple[Any, ...]  # keys and list indices from the root
BigArraySpec = tuple[dict, JsonPath, str]  # a valid message, where the array goes, its element (JSON text)


def numeric_paths(value: Any, path: JsonPath = ()) -> Iterator[JsonPath]:
    """Paths to every number leaf (not bool); of a list only its first element, so a
    1081-beam scan contributes one `ranges` path, not 1081."""
    if isinstance(value, bool):
        return
    if isinstance(value, (int, float)):
        yield path
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from numeric_paths(item, (*path, key))
    elif isinstance(value, (list, tuple)) and value:
        yield from numeric_paths(value[0], (*path, 0))


def all_paths(value: Any, path: JsonPath = ()) -> Iterator[JsonPath]:
    """Paths to every node below the root (of a list only its first element)."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield (*path, key)
            yield from all_paths(item, (*path, key))
    elif isinstance(value, (list, tuple)) and value:
        yield (*path, 0)
        yield from all_paths(value[0], (*path, 0))


def replaced(value: Any, path: JsonPath, new: Any) -> Any:
    """A copy of `value` with the node at `path` replaced by `new`."""
    if not path:
        return new
    head, rest = path[0], path[1:]
    if isinstance(value, dict):
        return {**value, head: replaced(value[head], rest, new)}
    items = list(value)
    items[head] = replaced(items[head], rest, new)
    return items


def dumps(value: Any, leaf_text: str = "null") -> bytes:
    """JSON text of `value`, with every `_SENTINEL` leaf written as `leaf_text` (raw JSON)."""
    return json.dumps(value, allow_nan=False).replace(json.dumps(_SENTINEL), leaf_text).encode()


# ------------------------------------------------------------------ strategies
json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | _floats(-1e300, 1e300) | st.text(max_size=16),
    lambda children: st.lists(children, max_size=6) | st.dictionaries(st.text(max_size=12), children, max_size=6),
    max_leaves=24)


def _keep_invalid(model: type[BaseModel] | None, strategy: st.SearchStrategy[bytes]) -> st.SearchStrategy[bytes]:
    return strategy.filter(lambda payload: is_invalid(model, payload))


def random_bytes() -> st.SearchStrategy[bytes]:
    """Arbitrary non-empty bytes (mostly not even UTF-8), for any key: filter them with `is_invalid`."""
    return st.binary(min_size=1, max_size=512)


@st.composite
def _near_miss(draw: st.DrawFn, model: type[BaseModel] | None) -> bytes:
    """A valid message bent out of shape: a field dropped, renamed or given a value of the wrong
    kind, the object wrapped in a list, or valid JSON of another shape altogether."""
    base = draw(_bases(model))
    how = draw(st.sampled_from(["drop", "rename", "retype", "wrap", "other"]))
    if how == "drop":
        victim = draw(st.sampled_from(sorted(base)))
        value: Any = {k: v for k, v in base.items() if k != victim}
    elif how == "rename":
        victim = draw(st.sampled_from(sorted(base)))
        value = {(k + draw(st.sampled_from(["_", "X", " "])) if k == victim else k): v for k, v in base.items()}
    elif how == "retype":
        value = replaced(base, draw(st.sampled_from(list(all_paths(base)))), draw(json_values))
    elif how == "wrap":
        value = [base]
    else:
        value = draw(json_values)
    return dumps(value)


def wrong_schema_json(model: type[BaseModel] | None) -> st.SearchStrategy[bytes]:
    """Well-formed JSON that is not a valid message of `model`."""
    return _keep_invalid(model, _near_miss(model))


@st.composite
def _non_finite(draw: st.DrawFn, model: type[BaseModel] | None) -> bytes:
    base = draw(_bases(model))
    token = draw(st.sampled_from(NON_FINITE))
    paths = list(numeric_paths(base))
    if draw(st.booleans()):  # one field
        value = replaced(base, draw(st.sampled_from(paths)), _SENTINEL)
    else:  # every numeric field at once
        value = base
        for path in paths:
            value = replaced(value, path, _SENTINEL)
    return dumps(value, token)


def non_finite(model: type[BaseModel] | None) -> st.SearchStrategy[bytes]:
    """A valid message with a float field (or all of them) written as NaN, Infinity, -Infinity or 1e999.
    Where the schema allows a non-finite value (a LaserScan's `ranges`: no return, REP 117) the
    payload is valid and filtered out."""
    return _keep_invalid(model, _non_finite(model))


@st.composite
def _nested(draw: st.DrawFn) -> bytes:
    # One in ten 10^5 levels deep (0.1 to 1.2 MB, over every type's size limit: refused unread), the rest
    # 300 to 5000 (under 64 KiB: parsed, and beyond the JSON parser's recursion limit).
    deepest = draw(st.integers(0, 9)) == 0
    depth = DEEP_NESTING if deepest else draw(st.integers(300, 5000))
    opener, closer = draw(st.sampled_from([("[", "]"), ('{"a":', "}"), ('{"stamp":[', "]}")]))
    closed = draw(st.booleans())
    return (opener * depth + "0" + (closer * depth if closed else "")).encode()


def deeply_nested() -> st.SearchStrategy[bytes]:
    """JSON (or its unterminated beginning) nested 300 to 10^5 levels deep, for any key; the
    parser gives up at its recursion limit (WireError), it never recurses in Python."""
    return _nested()


@st.composite
def big_arrays(draw: st.DrawFn, model: type[BaseModel] | None) -> BigArraySpec:
    """Where to put a big array (the root, or any field of a valid message) and what it holds;
    `big_array` builds it when it is needed, since at 10^6 elements each is megabytes."""
    base = draw(_bases(model))
    path = draw(st.sampled_from([(), *all_paths(base)]))
    element = draw(st.sampled_from(["0", "1.5", "null", "[]", "{}", '""', "true"]))
    return base, path, element


def big_array(spec: BigArraySpec, length: int = BIG_ARRAY_LENGTH) -> bytes:
    """The payload of `spec`: its base message with a `length`-element array at its path."""
    base, path, element = spec
    return dumps(replaced(base, path, _SENTINEL), "[" + ",".join([element] * length) + "]")


def largest_under(spec: BigArraySpec, limit: int) -> bytes:
    """The payload of `spec` with as many elements as fit in `limit` bytes."""
    empty = len(big_array(spec, 0))
    payload = big_array(spec, (limit - empty + 1) // (len(spec[2]) + 1))
    assert len(payload) <= limit
    return payload


def error_count(model: type[BaseModel] | None, payload: bytes) -> int:
    """How many validation errors `model` finds in `payload` (0: valid, or a query without payload)."""
    if model is None:
        return 0
    try:
        model.model_validate_json(payload)
    except ValidationError as exc:
        return exc.error_count()
    return 0


def one_error_per_element(model: type[BaseModel] | None) -> st.SearchStrategy[BigArraySpec]:
    """Big arrays that land in a list field whose every element is invalid, so that the model
    reports one validation error per element (judged on 10 elements)."""
    return big_arrays(model).filter(lambda spec: error_count(model, big_array(spec, 10)) >= 10)


# Kinds whose payloads are drawn once for every key (then filtered with `is_invalid`), and kinds
# drawn for each message type.
ANY_KEY: dict[str, Callable[[], st.SearchStrategy[bytes]]] = {
    "random_bytes": random_bytes,
    "deeply_nested": deeply_nested,
}
PER_TYPE: dict[str, Callable[[type[BaseModel] | None], st.SearchStrategy[bytes]]] = {
    "wrong_schema_json": wrong_schema_json,
    "non_finite": non_finite,
}
