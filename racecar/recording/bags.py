"""Reading recordings for `racecar replay`: our own MCAP files (`racecar record`: JSON messages on
channels named by key) and ROS 2 MCAP bags (CDR `sensor_msgs/msg/LaserScan`, optionally
`nav_msgs/msg/Odometry`; a bare .mcap or a rosbag2 directory), both as our messages, in the order
they were recorded. Pure file work, no bus.

Beside the keys, `racecar record` writes the live Foxglove view's topics (protobuf drawings and
JSON copies on ROS-style topics, a leading slash: racecar/view/foxglove_topics.py); they are made
from the keys, so replay ignores them (`is_view_channel`).

The sim's map (`sim/map`, a query's reply, not a published key) is on a channel of its own,
first when `racecar record` began (`first_map`): replay answers `sim/map` with it.

A file is checked whole before anything is replayed (`inspect`: every record read, chunk and
data-section CRCs checked, the footer reached), so a corrupted or truncated file is refused
with one line (`RecordingError`), never half replayed. A single message that does not decode is
counted, not fatal (`Entry.message` is None).
"""
from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any, Iterator

import yaml
from pydantic import BaseModel, ValidationError

from racecar.recording.ros2_profile import OURS_METADATA, STORAGE_ID
from runtime import keys
from runtime.params import CarParams, load
from schemas import Clock, LaserScan, OccupancyMap, Odometry, WireError, decode
from schemas.validation import error_summary
from services.ros2_bridge.convert import ros_beams

JSON, CDR = "json", "cdr"  # the channels' message_encoding: ours, a ROS 2 bag's
PROTOBUF = "protobuf"  # the Foxglove view's drawings in our recordings (Foxglove's well-known schemas)
VIEW_TOPIC_PREFIX = "/"  # the Foxglove view's topics are ROS style; our keys never start with a slash
ROS_SCAN = "sensor_msgs/msg/LaserScan"
ROS_ODOM = "nav_msgs/msg/Odometry"
ROS_SCAN_TOPICS = ("/scan",)  # preferred when a bag has several LaserScan topics
ROS_ODOM_TOPICS = ("/odom", "/vesc/odom")  # the usual odometry; the VESC driver's on the MIT racecar
NS_PER_S = 1_000_000_000
SPEED_EPS = 1e-3  # m/s: below this a yaw rate says nothing about the steering angle
# A record longer than this is corruption, not data (the default, 4 GiB, would try to read it).
RECORD_SIZE_LIMIT = 256 * 1024 * 1024
BAG_METADATA_FILE = "metadata.yaml"  # what makes a directory a rosbag2 bag


class RecordingError(Exception):
    """A file that cannot be replayed: missing, not MCAP, corrupted, truncated, or without scans."""


@dataclass(frozen=True)
class Entry:
    """One recorded message as our schema: `key` as on our bus, `message` None if it did not decode."""

    log_time: int  # ns, when it was recorded
    key: str
    message: BaseModel | None
    error: str = ""


@dataclass
class Summary:
    """What `inspect` found: the kind of file, the channels it will read, counts and metadata."""

    path: Path
    kind: str  # JSON or CDR
    topics: dict[str, str]  # our key -> the file's topic
    counts: Counter = field(default_factory=Counter)  # messages per our key
    metadata: dict[str, dict[str, Any]] = field(default_factory=dict)
    first_log_time: int | None = None
    last_log_time: int | None = None
    origin_ns: int = 0  # CDR: the header stamp that becomes stamp 0
    maps: int = 0  # ours: messages on the `sim/map` channel (the sim's map as `racecar record` asked it)

    @property
    def has_clock(self) -> bool:
        return keys.CLOCK in self.topics

    @property
    def duration_s(self) -> float:
        if self.first_log_time is None or self.last_log_time is None:
            return 0.0
        return (self.last_log_time - self.first_log_time) / NS_PER_S

    def params(self, service: str) -> dict[str, Any] | None:
        """The parameters `racecar record` found in effect for `service`, if it recorded them."""
        values = self.metadata.get(f"params/{service}")
        if values is None:
            return None
        try:
            return {name: json.loads(text) for name, text in values.items()}
        except ValueError:
            return None


def records(path: Path, validate: bool) -> Iterator[object]:
    """Every record of the file, inner chunk records included; RecordingError for anything the
    MCAP reader cannot parse (a parser of damaged input may raise nearly anything)."""
    from mcap.exceptions import EndOfFile, InvalidMagic
    from mcap.records import Footer
    from mcap.stream_reader import StreamReader

    try:
        stream = open(path, "rb")
    except FileNotFoundError:
        raise RecordingError("no such file") from None
    except IsADirectoryError:
        raise RecordingError("is a directory, not an MCAP file") from None
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror}") from None
    with stream:
        records = StreamReader(stream, validate_crcs=validate, record_size_limit=RECORD_SIZE_LIMIT).records
        footer = False
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except InvalidMagic:
                raise RecordingError("not an MCAP file (no MCAP magic)") from None
            except EndOfFile:
                raise RecordingError("truncated: the file ends inside a record, before the MCAP footer") from None
            except Exception as exc:  # noqa: BLE001 - damaged input; the reader's own bugs look the same
                raise RecordingError(f"corrupted: {type(exc).__name__}: {exc}") from None
            footer = footer or isinstance(record, Footer)
            yield record
        if not footer:
            raise RecordingError("truncated: no MCAP footer")


def mcap_file(path: Path) -> Path:
    """The MCAP file to read: `path` itself, or the one a rosbag2 directory's metadata.yaml names
    (`ros2 bag record -s mcap`, `racecar bag convert`)."""
    if not path.is_dir():
        return path
    if not (path / BAG_METADATA_FILE).is_file():
        raise RecordingError(f"is a directory, not an MCAP file or a rosbag2 bag (no {BAG_METADATA_FILE})")
    try:
        information = yaml.safe_load((path / BAG_METADATA_FILE).read_text())["rosbag2_bagfile_information"]
        storage, files = information["storage_identifier"], list(information["relative_file_paths"])
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise RecordingError(f"{BAG_METADATA_FILE} is not a rosbag2 bag's: {type(exc).__name__}: {exc}") from None
    if storage != STORAGE_ID:
        raise RecordingError(f"a rosbag2 bag in {storage!r} storage (replay reads {STORAGE_ID})")
    if len(files) != 1:
        raise RecordingError(f"a rosbag2 bag of {len(files)} files (replay reads a bag of one)")
    return path / PurePath(str(files[0])).name


def is_view_channel(topic: str, message_encoding: str) -> bool:
    """One of the Foxglove view's channels `racecar record` writes beside the keys: derived, never replayed."""
    return topic.startswith(VIEW_TOPIC_PREFIX) and message_encoding in (JSON, PROTOBUF)


def _pick(topics: dict[str, tuple[str, str]], schema_name: str, preferred: tuple[str, ...]) -> str | None:
    """A topic carrying `schema_name`: the first of `preferred` there is, else the only one."""
    candidates = [t for t, (_, name) in topics.items() if name == schema_name]
    for topic in preferred:
        if topic in candidates:
            return topic
    return candidates[0] if len(candidates) == 1 else None


class _RosDecoder:
    """CDR payloads to ROS 2 message objects, a decoder per schema (mcap-ros2-support's)."""

    def __init__(self) -> None:
        from mcap_ros2.decoder import DecoderFactory

        self._factory = DecoderFactory()

    def __call__(self, schema, channel, data: bytes) -> Any:
        decoder = self._factory.decoder_for(channel.message_encoding, schema)
        if decoder is None:
            raise ValueError(f"no CDR decoder for schema {schema.name if schema else None!r}")
        return decoder(data)


def stamp_ns(ros: Any) -> int:
    return int(ros.header.stamp.sec) * NS_PER_S + int(ros.header.stamp.nanosec)


def relative_stamp(ros: Any, origin_ns: int) -> float:
    """A header stamp as our stamp: seconds since the recording's origin, which must not be later."""
    ns = stamp_ns(ros) - origin_ns
    if ns < 0:
        raise ValueError(f"header stamp {ns / NS_PER_S:.3f} s before the recording's first message")
    return ns / NS_PER_S


def ros_scan(ros: Any, stamp: float) -> LaserScan:
    """sensor_msgs/LaserScan as ours, stamped `stamp`, its beams ordered as the ROS 2 bridge orders a
    live car's (`ros_beams`); a recorder's non-finite time_increment or negative scan_time is taken
    as unknown (0)."""
    angle_min, increment, ranges = ros_beams(ros)
    time_increment = float(ros.time_increment)
    return LaserScan(
        stamp=stamp, frame_id=ros.header.frame_id or "laser", angle_min=angle_min,
        angle_max=angle_min + increment * (len(ranges) - 1), angle_increment=increment,
        time_increment=time_increment if math.isfinite(time_increment) else 0.0,
        scan_time=max(float(ros.scan_time), 0.0), range_min=float(ros.range_min), range_max=float(ros.range_max),
        ranges=ranges)


def ros_odometry(ros: Any, stamp: float, wheelbase: float) -> Odometry:
    """nav_msgs/Odometry as ours: the forward speed, and the steering angle from the yaw rate on
    the bicycle model (the VESC driver computes its yaw rate as v tan(delta) / wheelbase)."""
    speed = float(ros.twist.twist.linear.x)
    yaw_rate = float(ros.twist.twist.angular.z)
    steering = math.atan(wheelbase * yaw_rate / speed) if abs(speed) > SPEED_EPS else 0.0
    return Odometry(stamp=stamp, speed=speed, steering_angle=steering)


def _problem(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        return error_summary(exc)
    return f"{type(exc).__name__}: {exc}"


def inspect(path: Path | str) -> Summary:
    """Read the whole file once, checking it: its kind (from the channels' message_encoding), the
    channels `messages` will read, message counts and metadata. RecordingError if it cannot be
    replayed."""
    from mcap.records import Channel, Message, Metadata, Schema

    path = mcap_file(Path(path))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    metadata: dict[str, dict[str, Any]] = {}
    by_channel: Counter = Counter()
    first_data: dict[int, bytes] = {}  # CDR: the first message of each channel, for the time origin
    first_log = last_log = None
    for record in records(path, validate=True):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Message):
            by_channel[record.channel_id] += 1
            first_data.setdefault(record.channel_id, record.data)
            first_log = record.log_time if first_log is None else min(first_log, record.log_time)
            last_log = record.log_time if last_log is None else max(last_log, record.log_time)
    if not any(c.message_encoding == CDR for c in channels.values()):  # ours: the keys alone
        channels = {i: c for i, c in channels.items() if not is_view_channel(c.topic, c.message_encoding)}
    encodings = {c.message_encoding for c in channels.values()}
    topics = {c.topic: (c.message_encoding, schemas[c.schema_id].name if c.schema_id in schemas else "")
              for c in channels.values()}
    if CDR in encodings:
        scan_topic = _pick(topics, ROS_SCAN, ROS_SCAN_TOPICS)
        if scan_topic is None:
            raise RecordingError(f"a ROS 2 bag without a {ROS_SCAN} channel (or with several and none on /scan)")
        ours = {keys.SCAN: scan_topic}
        odom_topic = _pick(topics, ROS_ODOM, ROS_ODOM_TOPICS)
        if odom_topic is not None:
            ours[keys.ODOM] = odom_topic
        kind = CDR
    elif encodings <= {JSON}:
        ours = {c.topic: c.topic for c in channels.values() if is_ours(c.topic)}
        if keys.SCAN not in ours:
            raise RecordingError("no scan channel: nothing to replay")
        kind = JSON
    else:
        raise RecordingError(f"unknown message encodings {sorted(encodings)} (replay reads json and cdr)")
    summary = Summary(path, kind, ours, metadata=metadata, first_log_time=first_log, last_log_time=last_log)
    channel_of = {c.topic: c.id for c in channels.values()}
    for key, topic in ours.items():
        summary.counts[key] = by_channel[channel_of[topic]]
    if kind == JSON and keys.SIM_MAP in channel_of:
        summary.maps = by_channel[channel_of[keys.SIM_MAP]]
    if summary.counts[keys.SCAN] == 0:
        raise RecordingError(f"no messages on the scan channel {ours[keys.SCAN]!r}: nothing to replay")
    if kind == CDR and OURS_METADATA not in metadata:  # ours (racecar bag convert) are stamped as we stamp
        summary.origin_ns = _origin(summary, channels, schemas, first_data)
    return summary


def is_ours(topic: str) -> bool:
    try:
        keys.message_type(topic)
    except KeyError:
        return False
    return True


def _origin(summary: Summary, channels: dict, schemas: dict, first_data: dict[int, bytes]) -> int:
    """The earliest header stamp among the first messages of the channels read: stamp 0."""
    decoded = _RosDecoder()
    stamps = []
    for channel in channels.values():
        if channel.topic in summary.topics.values() and channel.id in first_data:
            try:
                stamps.append(stamp_ns(decoded(schemas.get(channel.schema_id), channel, first_data[channel.id])))
            except Exception as exc:  # noqa: BLE001 - the CDR decoder's errors on bad bytes vary
                raise RecordingError(f"the first message on {channel.topic} does not decode: {_problem(exc)}") from None
    return min(stamps)


def messages(summary: Summary, wanted: tuple[str, ...] | list[str], car: CarParams | None = None,
             time_scale: float = 1.0) -> Iterator[Entry]:
    """The recorded messages on the keys `wanted`, as ours, in the order they were recorded. A
    ROS 2 bag has no clock: if `clock` is wanted, a Clock (of `time_scale`) follows every scan at
    the scan's stamp (never earlier than the last one), since the services compute with sim time.
    `car`'s wheelbase turns a bag's yaw rate into a steering angle."""
    from mcap.records import Channel, Message, Schema

    wanted = set(wanted)
    reading = {topic: key for key, topic in summary.topics.items() if key in wanted}
    decoded = _RosDecoder() if summary.kind == CDR else None
    wheelbase = (car or load(CarParams)).wheelbase
    synthetic_clock = keys.CLOCK in wanted and not summary.has_clock
    clock_stamp = 0.0
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in records(summary.path, validate=False):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            key = reading.get(channel.topic) if channel is not None else None
            if key is None:
                continue
            try:
                if decoded is None:
                    message: BaseModel = decode(keys.message_type(key), record.data)
                else:
                    ros = decoded(schemas.get(channel.schema_id), channel, record.data)
                    stamp = relative_stamp(ros, summary.origin_ns)
                    message = ros_scan(ros, stamp) if key == keys.SCAN else ros_odometry(ros, stamp, wheelbase)
            except WireError as exc:
                yield Entry(record.log_time, key, None, str(exc))
                continue
            except Exception as exc:  # noqa: BLE001 - the CDR decoder's errors on bad bytes vary
                yield Entry(record.log_time, key, None, _problem(exc))
                continue
            yield Entry(record.log_time, key, message)
            if synthetic_clock and key == keys.SCAN:
                clock_stamp = max(clock_stamp, message.stamp)
                yield Entry(record.log_time, keys.CLOCK, Clock(stamp=clock_stamp, time_scale=time_scale))


def first_map(summary: Summary) -> Entry | None:
    """The recording's first `sim/map` message (the map when `racecar record` began), its `message`
    None if it does not decode; None if the file has none (a ROS 2 bag never has: no message for it)."""
    from mcap.records import Channel, Message

    if summary.maps == 0:
        return None
    map_channels: set[int] = set()
    found = records(summary.path, validate=False)
    try:
        for record in found:
            if isinstance(record, Channel) and record.topic == keys.SIM_MAP and record.message_encoding == JSON:
                map_channels.add(record.id)
            elif isinstance(record, Message) and record.channel_id in map_channels:
                try:
                    return Entry(record.log_time, keys.SIM_MAP, decode(OccupancyMap, record.data))
                except WireError as exc:
                    return Entry(record.log_time, keys.SIM_MAP, None, str(exc))
    finally:
        found.close()  # the map comes first: the rest of the file is not read
    return None
