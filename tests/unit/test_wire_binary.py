"""Unit tests of the binary scan (schemas/wire.py): its layout, its round trip, and every way a
binary payload can be malformed ending in one WireError naming what is wrong."""
from __future__ import annotations

import json
import math
import struct
from functools import partial

import numpy as np
import pytest

from runtime.params import LidarParams, load
from schemas import LaserScan, ScanFrame, WireError, decode, decode_scan_frame, encode
from schemas.export import rendered
from schemas.messages import MAX_BEAMS
from schemas.wire import (
    RANGE_DTYPE,
    SCAN_HEADER,
    SCAN_LAYOUT,
    SCAN_MAGIC,
    SCAN_VERSION,
    encode_json,
    is_binary,
    scan_layout,
)

LIDAR = load(LidarParams)
# Both ways of reading a scan payload: the message, and the frame the control loop reads (no list).
DECODERS = pytest.mark.parametrize("read", [partial(decode, LaserScan), decode_scan_frame],
                                   ids=["LaserScan", "ScanFrame"])


def full_scan(stamp: float = 12.025, seed: int = 0, inf: bool = True) -> LaserScan:
    """A scan of the packaged LiDAR's 1081 beams, some without a return (null, and `inf` one inf: JSON
    carries both as null)."""
    rng = np.random.default_rng(seed)
    ranges: list[float | None] = rng.uniform(LIDAR.range_min, LIDAR.range_max, LIDAR.beams).tolist()
    ranges[::97] = [None] * len(ranges[::97])
    if inf:
        ranges[5] = math.inf
    return LaserScan(stamp=stamp, angle_min=LIDAR.angle_min,
                     angle_max=LIDAR.angle_min + LIDAR.angle_increment * (LIDAR.beams - 1),
                     angle_increment=LIDAR.angle_increment, scan_time=1 / LIDAR.rate_hz, range_min=LIDAR.range_min,
                     range_max=LIDAR.range_max, ranges=ranges)


def header_fields(data: bytes) -> list:
    return list(SCAN_HEADER.unpack_from(data))


def with_header(data: bytes, **changes) -> bytes:
    """`data` with header fields replaced (by name, as in SCAN_LAYOUT)."""
    names = [name for name, _, _ in SCAN_LAYOUT]
    values = header_fields(data)
    for name, value in changes.items():
        values[names.index(name)] = value
    return SCAN_HEADER.pack(*values) + data[SCAN_HEADER.size:]


def test_only_the_scan_travels_as_binary():
    assert is_binary(LaserScan)
    data = encode(full_scan())
    assert data.startswith(SCAN_MAGIC)
    assert len(data) == SCAN_HEADER.size + 4 * LIDAR.beams + len("laser")
    assert len(data) < len(encode_json(full_scan())) / 2  # float32 against JSON's decimal text


def test_the_header_is_exact_and_the_ranges_are_float32():
    scan = full_scan(stamp=0.1 + 0.2)  # a stamp no short decimal or float32 carries exactly
    back = decode(LaserScan, encode(scan))
    assert back.stamp == scan.stamp and back.angle_increment == scan.angle_increment
    assert back.model_dump(exclude={"ranges"}) == scan.model_dump(exclude={"ranges"})
    sent = np.array(scan.ranges, dtype=float)
    got = np.array(back.ranges, dtype=float)
    valid = np.isfinite(sent)
    np.testing.assert_array_equal(got[valid], sent[valid].astype(np.float32))  # rounded to float32, no worse
    assert np.isnan(got[np.isnan(sent)]).all() and got[5] == math.inf
    np.testing.assert_allclose(back.ranges_array(), scan.ranges_array(), rtol=float(np.finfo(np.float32).eps))


def test_a_decoded_scan_reencodes_to_the_same_bytes_and_its_json_reads_back():
    data = encode(full_scan(inf=False))
    back = decode(LaserScan, data)
    assert encode(back) == data
    again = decode(LaserScan, encode_json(back))  # the JSON form, as a recording keeps it: nulls for no return
    assert encode(again) == data


def test_ranges_array_is_a_fresh_copy_each_call():
    back = decode(LaserScan, encode(full_scan()))
    first = back.ranges_array()
    first[:] = -1.0
    assert (back.ranges_array() != -1.0).any()


def test_a_json_scan_still_decodes():
    scan = full_scan(inf=False)
    assert decode(LaserScan, encode_json(scan)) == scan
    assert decode(LaserScan, b"  \n" + encode_json(scan)) == scan  # leading whitespace: still JSON


def test_the_layout_file_matches_the_codec():
    layout = json.loads(rendered()["LaserScan.layout.json"])
    assert layout == scan_layout()
    assert layout["magic"] == SCAN_MAGIC.decode() and layout["version"] == SCAN_VERSION
    end = layout["header"][-1]["offset"] + layout["header"][-1]["size"]
    assert end == SCAN_HEADER.size == layout["ranges"]["offset"]
    # Read a payload with the file alone, as another language would.
    data = encode(full_scan())
    field = {f["name"]: f for f in layout["header"]}
    stamp = struct.unpack_from("<d", data, field["stamp"]["offset"])[0]
    beams = struct.unpack_from("<I", data, field["beams"]["offset"])[0]
    ranges = np.frombuffer(data, "<f4", beams, layout["ranges"]["offset"])
    assert stamp == 12.025 and beams == LIDAR.beams and ranges.dtype.itemsize == RANGE_DTYPE.itemsize


# ------------------------------------------------------------- malformed
GOOD = encode(full_scan())


@pytest.mark.parametrize("data, says", [
    (GOOD[:SCAN_HEADER.size - 1], "shorter than the binary header"),
    (GOOD[:-1], "but its header says"),
    (GOOD[:SCAN_HEADER.size + 100], "but its header says"),
    (GOOD + b"\x00", "but its header says"),
    (b"XXXX" + GOOD[4:], "neither"),
    (b"\x00" * len(GOOD), "neither"),
    (b"garbage that is long enough to hold a whole header of a binary scan, and more of it too.....",
     "neither"),
], ids=["short header", "one byte short", "truncated ranges", "one byte long", "wrong magic", "zeros", "text"])
@DECODERS
def test_malformed_binary_is_a_wire_error(read, data, says):
    with pytest.raises(WireError, match="invalid LaserScan") as exc:
        read(data)
    assert says in str(exc.value)


@DECODERS
def test_an_unknown_version_is_refused(read):
    with pytest.raises(WireError, match=f"version {SCAN_VERSION + 1}, this decoder reads {SCAN_VERSION}"):
        read(with_header(GOOD, version=SCAN_VERSION + 1))


@pytest.mark.parametrize("field", ["stamp", "angle_min", "angle_max", "angle_increment", "scan_time", "range_min",
                                   "range_max", "time_increment"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
@DECODERS
def test_a_non_finite_header_field_is_refused_by_name(read, field, value):
    with pytest.raises(WireError, match="invalid LaserScan") as exc:
        read(with_header(GOOD, **{field: value}))
    assert field in str(exc.value)


@DECODERS
@pytest.mark.parametrize("angles", [{"angle_min": 0.0, "angle_max": 1.0, "angle_increment": 5e-324},
                                    {"angle_min": -1.7e308, "angle_max": 1.7e308}], ids=["tiny step", "huge span"])
@pytest.mark.parametrize("form", ["binary", "json"])
def test_finite_angles_implying_too_many_beams_are_refused(read, angles, form):
    # Each field is finite, yet the beam count they imply is not: no OverflowError may escape.
    payload = with_header(GOOD, **angles) if form == "binary" else json.dumps(
        {**json.loads(encode_json(full_scan())), **angles}).encode()
    with pytest.raises(WireError, match=f"invalid LaserScan: .*more than {MAX_BEAMS}"):
        read(payload)


@DECODERS
def test_beams_over_the_maximum_are_refused_unread(read):
    data = with_header(GOOD, beams=MAX_BEAMS + 1)
    with pytest.raises(WireError, match=f"{MAX_BEAMS + 1} beams, more than {MAX_BEAMS}"):
        read(data)


@DECODERS
def test_beams_disagreeing_with_the_angles_are_refused(read):
    short = full_scan().model_copy(update={"ranges": [1.0] * 10})  # not validated: built as a bad sender would
    with pytest.raises(WireError, match="ranges has 10 beams but the angles imply 1081"):
        read(encode(short))


@DECODERS
def test_a_frame_id_that_is_not_utf8_is_refused(read):
    data = with_header(GOOD[:-len("laser")] + b"\xff\xfe", frame_id_bytes=2)
    with pytest.raises(WireError, match="frame_id is not UTF-8"):
        read(data)


def test_ranges_array_from_the_payload_is_the_one_from_the_list():
    ranges = list(full_scan().ranges)
    ranges[7:11] = [LIDAR.range_min, LIDAR.range_min / 2, LIDAR.range_max, LIDAR.range_max * 2]  # at, past the limits
    ranges[12] = -math.inf
    back = decode(LaserScan, encode(full_scan().model_copy(update={"ranges": ranges})))
    from_list = LaserScan.model_validate(back.model_dump())  # the same fields, no payload to start from
    np.testing.assert_array_equal(back.ranges_array(), from_list.ranges_array())  # NaN in the same places
    assert np.isnan(back.ranges_array()[[5, 8, 10, 12]]).all() and back.ranges_array()[9] == LIDAR.range_max


@pytest.mark.parametrize("form", ["binary", "json"])
def test_a_scan_frame_is_the_scan_without_its_list(form):
    scan = full_scan()
    payload = encode(scan) if form == "binary" else encode_json(scan)
    frame, message = decode_scan_frame(payload), decode(LaserScan, payload)
    assert isinstance(frame, ScanFrame) and not hasattr(frame, "ranges")
    assert frame.model_dump() == message.model_dump(exclude={"ranges"})
    np.testing.assert_array_equal(frame.ranges_raw(), message.ranges_raw())
    np.testing.assert_array_equal(frame.ranges_array(), message.ranges_array())
    np.testing.assert_array_equal(frame.angles(), message.angles())
    # The message back: NaN where the message may have None, which JSON writes as null either way.
    assert encode_json(frame.message()) == encode_json(message)


def test_a_scan_frame_refuses_what_the_message_refuses():
    with pytest.raises(WireError, match="more than its limit"):
        decode_scan_frame(b"{" + b" " * LaserScan.max_payload_bytes + b"}")
    with pytest.raises(WireError, match="invalid LaserScan: ranges: Field required"):
        decode_scan_frame(encode_json(full_scan()).split(b',"ranges"')[0] + b"}")
    with pytest.raises(ValueError, match="ranges has 3 beams"):
        ScanFrame.of(full_scan().model_dump(exclude={"ranges"}), np.ones(3))


def test_scan_frames_are_equal_when_their_ranges_are():
    frame = decode_scan_frame(GOOD)
    assert frame == decode_scan_frame(GOOD)  # NaN where the other has NaN
    ranges = frame.ranges_raw()
    ranges[1] += 0.5
    assert frame != ScanFrame.of(frame.model_dump(), ranges)
