"""rosbag2 bags that ROS 2 tools read, as `ros2 bag record -s mcap -o OUT` lays one out: a directory
OUT/ with metadata.yaml and OUT_0.mcap (profile `ros2`, a `ros2msg` schema per type with its full
definition, `cdr` channels with `offered_qos_profiles` and `topic_type_hash`, log times the
recording's, and the `rosbag2` metadata record with `serialized_metadata` and `ROS_DISTRO`).

`Ros2Bag` writes one, `Ros2Recording` is `racecar record --profile ros2`'s side of it, `convert`
turns `racecar record`'s JSON MCAP into one. What a message becomes is racecar/recording/ros2_profile.py's."""
from __future__ import annotations

import json
import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from racecar.recording import bags
from racecar.recording.ros2_profile import (
    MESSAGE_ENCODING,
    OURS_METADATA,
    PROFILE,
    ROSBAG2_METADATA,
    SCHEMA_ENCODING,
    RosMessage,
    RosProfile,
    RosTopic,
    TopicCount,
    bag_information,
    qos_text,
    yaml_text,
)
from runtime import keys
from runtime.params import CarParams, Ros2Params, load, load_car
from schemas import WireError, decode
from services.ros2_bridge.cdr import Codec

LIBRARY = "racecar-zenoh"
FIRST_FILE_INDEX = 0  # rosbag2 names a bag's files <bag>_0.mcap, <bag>_1.mcap, ... as it splits them
OUR_STAMPS = {"stamps": "ours: seconds of the car's clock (the sim's from 0), kept by racecar replay"}


class BagError(Exception):
    """A bag that cannot be written (its directory exists, or cannot be made)."""


def profile_for(car: str | None = None) -> RosProfile:
    """The conversion for a car file's topics and body (runtime/params/cars), or the packaged ros2.yaml and car.yaml."""
    if car:
        chosen = load_car(car)
        body, ros2 = chosen.car, chosen.ros2
    else:
        body, ros2 = load(CarParams), load(Ros2Params)
    return RosProfile(Codec(ros2.distro), ros2, body.wheelbase, body.lidar_x)


class Ros2Bag:
    """One rosbag2 directory being written: a schema per type, a channel per topic, messages as they come."""

    def __init__(self, directory: Path, profile: RosProfile) -> None:
        from mcap.writer import CompressionType, Writer

        self.directory, self.profile, self.codec = Path(directory), profile, profile.codec
        try:
            self.directory.mkdir(parents=True)  # as rosbag2: a new bag, never over an old one
        except FileExistsError:
            raise BagError(f"{self.directory} exists: a bag is written to a new directory") from None
        except OSError as exc:
            raise BagError(f"cannot make {self.directory}: {exc.strerror}") from None
        self.file_name = f"{self.directory.name}_{FIRST_FILE_INDEX}.mcap"
        self._stream = open(self.directory / self.file_name, "wb")
        # Chunks uncompressed, as rosbag2_storage_mcap writes them by default (`compression: None`).
        self.writer = Writer(self._stream, compression=CompressionType.NONE)
        self.writer.start(profile=PROFILE, library=LIBRARY)
        self.writer.add_metadata(name=OURS_METADATA, data=OUR_STAMPS)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, TopicCount]] = {}
        self.first_ns: int | None = None
        self.last_ns = 0
        self.bytes = 0

    def _channel(self, topic: RosTopic) -> tuple[int, TopicCount]:
        if topic.name not in self._channels:
            if topic.typename not in self._schemas:
                definition, _ = self.codec.store.generate_msgdef(topic.typename, ros_version=2)
                self._schemas[topic.typename] = self.writer.register_schema(
                    name=topic.typename, encoding=SCHEMA_ENCODING, data=definition.encode())
            type_hash = self.codec.type_hash(topic.typename)
            channel = self.writer.register_channel(
                topic=topic.name, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[topic.typename],
                metadata={"offered_qos_profiles": qos_text(list(topic.qos)), "topic_type_hash": type_hash})
            self._channels[topic.name] = (channel, TopicCount(topic, type_hash))
        return self._channels[topic.name]

    def add(self, ros: RosMessage, log_time_ns: int) -> None:
        channel, count = self._channel(ros.topic)
        data = self.codec.encode(ros.message, ros.topic.typename)
        # sequence 0 and publish time = log time, as rosbag2_storage_mcap writes them
        self.writer.add_message(channel_id=channel, log_time=log_time_ns, data=data, publish_time=log_time_ns,
                                sequence=0)
        count.messages += 1
        self.bytes += len(data)
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = max(self.last_ns, log_time_ns)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self.writer.add_metadata(name=name, data=values)

    def topics(self) -> list[TopicCount]:
        return [count for _, count in self._channels.values()]

    def finish(self) -> None:
        """The rosbag2 metadata record, the MCAP's summary, then metadata.yaml (last: a bag without it
        is one rosbag2 would call unfinished)."""
        information = bag_information(self.topics(), self.file_name,
                                      self.first_ns or 0, self.last_ns, self.codec.distro)
        self.writer.add_metadata(name=ROSBAG2_METADATA, data={
            "serialized_metadata": yaml_text(information), "ROS_DISTRO": self.codec.distro})
        self.writer.finish()
        self._stream.close()
        (self.directory / bags.BAG_METADATA_FILE).write_text(yaml_text({"rosbag2_bagfile_information": information}))

    def abandon(self) -> None:
        """Remove what was written: a half-converted bag is worse than none."""
        self._stream.close()
        shutil.rmtree(self.directory, ignore_errors=True)


class Ros2Recording:
    """`racecar record --profile ros2`: Recording's interface (racecar/recording/record.py) onto a Ros2Bag."""

    def __init__(self, directory: Path, profile: RosProfile) -> None:
        self.bag = Ros2Bag(directory, profile)
        self.profile = profile
        self.messages = 0
        self.unknown = 0  # not one of the stack's keys
        self.invalid = 0  # payloads that did not decode
        self.skipped: Counter = Counter()  # ours, without a ROS 2 message

    @property
    def bytes(self) -> int:
        return self.bag.bytes

    def add(self, key: str, payload: bytes, received_ns: int, model: type | None = None) -> None:
        try:
            model = model or keys.message_type(key)
        except KeyError:
            self.unknown += 1
            return
        if not self.profile.converts(key):
            self.skipped[key] += 1
            return
        try:
            message = decode(model, payload)
        except WireError:
            self.invalid += 1
            return
        for ros in self.profile.convert(key, message):
            self.bag.add(ros, received_ns)
            self.messages += 1

    def metadata(self, name: str, values: dict) -> None:
        self.bag.metadata(name, {k: json.dumps(v) for k, v in values.items()})

    def finish(self) -> None:
        self.bag.finish()


# ---------------------------------------------------------------- convert
@dataclass
class Conversion:
    """What `convert` did: messages written per topic, skipped per key (no ROS 2 message, or not
    one of our keys), and per key the messages that did not decode, with the first reason."""

    source: Path
    bag: Path
    written: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)  # topic -> ROS 2 type
    skipped: Counter = field(default_factory=Counter)
    undecodable: Counter = field(default_factory=Counter)
    first_error: dict[str, str] = field(default_factory=dict)
    duration_s: float = 0.0


def convert(source: Path, bag: Path, profile: RosProfile) -> Conversion:
    """`racecar record`'s MCAP at `source` as a rosbag2 bag at `bag` (a new directory). Raises
    bags.RecordingError (nothing left behind) for a file that is not such a recording (not MCAP,
    truncated, corrupted, a channel not JSON); a message that does not decode is counted, not fatal."""
    from mcap.records import Channel, Message, Metadata

    source, bag = Path(source), Path(bag)
    done = Conversion(source, bag)
    writer = Ros2Bag(bag, profile)
    channels: dict[int, Channel] = {}
    view_channels: set[int] = set()  # the Foxglove view's, made from the keys: nothing more to convert
    try:
        for record in bags.records(source, validate=True):
            if isinstance(record, Channel):
                if bags.is_view_channel(record.topic, record.message_encoding):
                    view_channels.add(record.id)
                    continue
                if record.message_encoding != bags.JSON:
                    raise bags.RecordingError(f"channel {record.topic}: {record.message_encoding!r} messages, not "
                                              "racecar record's JSON (a ROS 2 bag already?)")
                channels[record.id] = record
            elif isinstance(record, Metadata) and record.name.startswith("params/"):
                writer.metadata(record.name, dict(record.metadata))  # replay --compare's parameters, kept
            elif isinstance(record, Message) and record.channel_id not in view_channels:
                _convert_message(record, channels.get(record.channel_id), profile, writer, done)
    except bags.RecordingError:
        writer.abandon()
        raise
    writer.finish()
    done.written = {count.topic.name: count.messages for count in writer.topics()}
    done.types = {count.topic.name: count.topic.typename for count in writer.topics()}
    if writer.first_ns is not None:
        done.duration_s = (writer.last_ns - writer.first_ns) / bags.NS_PER_S
    return done


def _convert_message(record: Any, channel: Any, profile: RosProfile, writer: Ros2Bag, done: Conversion) -> None:
    if channel is None:
        raise bags.RecordingError(f"a message on channel {record.channel_id}, which the file never declares")
    key = channel.topic
    if not profile.converts(key):
        done.skipped[key] += 1
        return
    try:
        message: BaseModel = decode(keys.message_type(key), record.data)
    except WireError as exc:
        done.undecodable[key] += 1
        done.first_error.setdefault(key, str(exc))
        return
    for ros in profile.convert(key, message):
        writer.add(ros, record.log_time)


def report(done: Conversion) -> tuple[list[str], list[str]]:
    """What `racecar bag convert` prints: the summary (what went where, what was skipped), and the
    problems (per channel, the messages that did not decode)."""
    total = sum(done.written.values())
    summary = [f"converted {done.source} -> {done.bag}/ (rosbag2, mcap, cdr): {total} messages on "
               f"{len(done.written)} topics over {done.duration_s:.1f} s"]
    width = max((len(t) for t in done.written), default=0)
    type_width = max((len(t) for t in done.types.values()), default=0)
    summary += [f"  {topic:<{width}}  {done.types[topic]:<{type_width}}  {n:>6}"
                for topic, n in sorted(done.written.items())]
    if done.skipped:
        listed = ", ".join(f"{key} {n}" for key, n in sorted(done.skipped.items()))
        summary.append(f"skipped {sum(done.skipped.values())} messages on {len(done.skipped)} keys with no ROS 2 "
                       f"message: {listed}")
    problems = [f"{done.source}: channel {key}: {n} message{'s' if n > 1 else ''} did not decode, left out "
                f"(first: {done.first_error[key]})" for key, n in sorted(done.undecodable.items())]
    return summary, problems
