"""The single encode/decode path for every message: JSON text validated by the pydantic model, except the
LiDAR scan, which travels as packed binary (`SCAN_LAYOUT`); `decode` still reads a scan sent as JSON.
Why JSON, and why the scan is binary: docs/concepts/wire.md."""
from __future__ import annotations

import struct
from typing import Any, Callable, TypeVar, cast

import numpy as np
from pydantic import BaseModel, ValidationError

from schemas.messages import MAX_BEAMS, LaserScan, ScanFrame
from schemas.validation import error_summary

M = TypeVar("M", bound=BaseModel)


# A message's JSON is a few hundred bytes (a scan: about 9 KB); 64 KiB leaves room for growth.
DEFAULT_MAX_PAYLOAD_BYTES = 64 * 1024


JSON_SNIFF_BYTES = 64  # leading whitespace looked past to tell a JSON object from a binary payload


class WireError(ValueError):
    """A payload that is not a valid message of the expected type."""


# ------------------------------------------------------------ binary scan
SCAN_MAGIC = b"RZLS"  # racecar-zenoh LaserScan: what a binary scan starts with
SCAN_VERSION = 1  # bumped on any change of SCAN_LAYOUT; a decoder refuses versions it does not know
# The header, little-endian: (field, struct code, meaning). The ranges follow it, then the frame id.
SCAN_LAYOUT: tuple[tuple[str, str, str], ...] = (
    ("magic", "4s", "the bytes RZLS"),
    ("version", "H", f"layout version, {SCAN_VERSION}"),
    ("frame_id_bytes", "H", "length of frame_id, UTF-8, after the ranges"),
    ("stamp", "d", "LaserScan.stamp, s of sim time"),
    ("angle_min", "d", "rad"),
    ("angle_max", "d", "rad"),
    ("angle_increment", "d", "rad"),
    ("time_increment", "d", "s"),
    ("scan_time", "d", "s"),
    ("range_min", "d", "m"),
    ("range_max", "d", "m"),
    ("beams", "I", f"number of ranges, at most {MAX_BEAMS}"),
)
SCAN_HEADER = struct.Struct("<" + "".join(code for _, code, _ in SCAN_LAYOUT))
RANGE_DTYPE = np.dtype("<f4")  # float32 like sensor_msgs/LaserScan's ranges; NaN: no return (null in JSON)
_SCAN_FIELDS = tuple(name for name, _, _ in SCAN_LAYOUT[3:-1])


def scan_layout() -> dict:
    """The binary scan's layout, machine-readable, as schemas/json/LaserScan.layout.json holds it."""
    offset, fields = 0, []
    for name, code, meaning in SCAN_LAYOUT:
        size = struct.calcsize("<" + code)
        kind = {"4s": "bytes", "H": "uint16", "d": "float64", "I": "uint32"}[code]
        fields.append({"name": name, "offset": offset, "size": size, "type": kind, "meaning": meaning})
        offset += size
    return {
        "message": "LaserScan", "byte_order": "little-endian", "magic": SCAN_MAGIC.decode(), "version": SCAN_VERSION,
        "header": fields,
        "ranges": {"offset": SCAN_HEADER.size, "type": "float32", "count": "beams",
                   "meaning": "LaserScan.ranges; NaN for no return (null in the JSON form)"},
        "frame_id": {"offset": f"{SCAN_HEADER.size} + 4 * beams", "type": "UTF-8", "size": "frame_id_bytes"},
        "size": f"{SCAN_HEADER.size} + 4 * beams + frame_id_bytes, exactly",
        "note": "the other fields' constraints are those of LaserScan.schema.json; a payload starting with '{' "
                "is the JSON form, also accepted",
    }


def _encode_scan(scan: LaserScan) -> bytes:
    frame = scan.frame_id.encode()
    ranges = np.array(scan.ranges, dtype=RANGE_DTYPE)  # None -> NaN
    header = SCAN_HEADER.pack(SCAN_MAGIC, SCAN_VERSION, len(frame), *(getattr(scan, f) for f in _SCAN_FIELDS),
                              len(ranges))
    return header + ranges.tobytes() + frame


def _scan_parts(payload: bytes) -> tuple[dict, np.ndarray]:
    """A binary scan's header fields and its ranges (a read-only view of the payload, no copy), the
    layout checked; the fields' own checks are the models'."""
    if len(payload) < SCAN_HEADER.size:
        raise WireError(f"invalid LaserScan: {len(payload)} bytes, shorter than the binary header "
                        f"({SCAN_HEADER.size} bytes)")
    magic, version, frame_bytes, *values, beams = SCAN_HEADER.unpack_from(payload)
    if magic != SCAN_MAGIC:
        raise WireError(f"invalid LaserScan: starts with {magic!r}, neither {SCAN_MAGIC!r} (binary) nor '{{' (JSON)")
    if version != SCAN_VERSION:
        raise WireError(f"invalid LaserScan: binary layout version {version}, this decoder reads {SCAN_VERSION}")
    if beams > MAX_BEAMS:
        raise WireError(f"invalid LaserScan: {beams} beams, more than {MAX_BEAMS}")
    expected = SCAN_HEADER.size + RANGE_DTYPE.itemsize * beams + frame_bytes
    if len(payload) != expected:
        raise WireError(f"invalid LaserScan: {len(payload)} bytes, but its header says {expected} "
                        f"({beams} beams, a frame id of {frame_bytes} bytes)")
    ranges = np.frombuffer(payload, RANGE_DTYPE, beams, SCAN_HEADER.size)
    try:
        frame_id = payload[expected - frame_bytes:].decode()
    except UnicodeDecodeError:
        raise WireError("invalid LaserScan: frame_id is not UTF-8") from None
    return {"frame_id": frame_id, **dict(zip(_SCAN_FIELDS, values))}, ranges


def _decode_scan(payload: bytes) -> LaserScan:
    header, ranges = _scan_parts(payload)
    # Its float32 values as Python floats are exact (float32 -> float64 loses nothing), so no float64
    # copy is needed for the list; ranges_array() casts the view on first use, on the node's thread:
    # this runs on Zenoh's, and only what validation needs happens here.
    try:
        scan = LaserScan.model_validate({**header, "ranges": ranges.tolist()})
    except ValidationError as exc:
        raise WireError(f"invalid LaserScan: {error_summary(exc)}") from None
    scan.keep_ranges_source(ranges)
    return scan


def decode_scan_frame(payload: bytes) -> ScanFrame:
    """A LaserScan payload (binary, or JSON) read as the control loop reads it: its header validated,
    its ranges the float32 array, no list built (schemas.messages.ScanFrame). WireError for a
    payload that decode(LaserScan, ...) would refuse, naming the same problem."""
    if is_json_object(payload):
        return ScanFrame.of_message(decode(LaserScan, payload))  # which checks the size
    _check_size(LaserScan, payload)
    header, ranges = _scan_parts(payload)
    try:
        return ScanFrame.of(header, ranges)
    except ValidationError as exc:
        raise WireError(f"invalid LaserScan: {error_summary(exc)}") from None
    except ValueError as exc:  # the ranges' count
        raise WireError(f"invalid LaserScan: {exc}") from None


# message type -> (encode, decode, magic); each function takes or gives that type, which the dict's type cannot say
BINARY: dict[type[BaseModel], tuple[Callable[[Any], bytes], Callable[[bytes], BaseModel], bytes]] = {
    LaserScan: (_encode_scan, _decode_scan, SCAN_MAGIC)}


def is_binary(model: type[BaseModel]) -> bool:
    """Whether `model` travels as binary (else JSON)."""
    return model in BINARY


def is_json_object(payload: bytes) -> bool:
    """Whether `payload` is (or starts as) a JSON object rather than a binary message."""
    return payload[:JSON_SNIFF_BYTES].lstrip()[:1] == b"{"


def media_type(model: type[BaseModel]) -> str:
    """The Zenoh encoding of the type's payloads, with the type's name as its schema."""
    return f"{'application/octet-stream' if is_binary(model) else 'application/json'};{model.__name__}"


# ------------------------------------------------------------------- any
def encode(message: BaseModel) -> bytes:
    """The message's payload: packed binary for a type in `BINARY` (the scan), JSON for every other."""
    binary = BINARY.get(type(message))
    return binary[0](message) if binary else message.model_dump_json().encode()


def encode_json(message: BaseModel) -> bytes:
    """The message as JSON whatever its wire form (recordings, other languages' tools)."""
    return message.model_dump_json().encode()


def _check_size(model: type[BaseModel], payload: bytes) -> None:
    limit = getattr(model, "max_payload_bytes", DEFAULT_MAX_PAYLOAD_BYTES)
    if len(payload) > limit:
        raise WireError(f"invalid {model.__name__}: {len(payload)} bytes, more than its limit of {limit}")


def decode(model: type[M], payload: bytes) -> M:
    """The message in `payload`; WireError if it is not a valid `model`. A payload
    larger than the type's `max_payload_bytes` is refused unread: parsing a
    megabyte of JSON would stall the receiver and bloat its memory."""
    _check_size(model, payload)
    binary = BINARY.get(model)
    if binary is not None and not is_json_object(payload):
        return cast(M, binary[1](payload))  # the magic is checked there, so garbage is named as such
    try:
        return model.model_validate_json(payload)
    except ValidationError as exc:
        raise WireError(f"invalid {model.__name__}: {error_summary(exc)}") from None
