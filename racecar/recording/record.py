"""`racecar record OUT.mcap`: keep what the car saw and did, like `ros2 bag
record`, in MCAP, the file Foxglove opens. Every message is written as it came
off the bus (JSON) on a channel named by its key, with its JSON Schema from
`schemas/` (the encoding Foxglove reads for JSON channels); a message type the
bus carries as binary (the scan, schemas/wire.py) is written as its JSON, so
every channel is what it says; the parameters in
effect are written as metadata, and the map the sim drives in (`sim/map`) as the
first message of its channel (and again whenever the sim's map changes).
Beside the keys go the live Foxglove view's topics (racecar/view/foxglove_topics.py,
the one conversion both use): /scan, /tf, /map, /car, /walls, /path and
/safety/sweep in Foxglove's well-known protobuf schemas, /view/errors and the
keys' copies on /<key>, so Foxglove's 3D panel and racecar/view/layout.json
draw a recording as they draw the live view; --raw-only leaves them out.
Read-only: the monitor role suffices.

    racecar record run.mcap                       # every key of the stack, until Ctrl-C
    racecar record run.mcap --duration 60 --keys scan odom 'drive/*'
    racecar record run.mcap --raw-only            # the keys alone: half the size, all replay needs
    racecar record run_ros2 --profile ros2        # a rosbag2 bag ROS 2 tools read (racecar bag convert's)

--profile ros2 writes, instead, the directory OUT/ of a rosbag2 bag (metadata.yaml and OUT_0.mcap):
the keys with a ROS 2 message as CDR on the ROS 2 bridge's topics (racecar/recording/ros2_profile.py), the
others skipped and counted.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import queue
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from racecar.operate.client import RawTap, add_client_arguments, open_tool
from racecar.screen import LiveLine
from runtime import access, keys
from runtime.params import CarParams, PerceptionParams, load
from schemas import OccupancyMap, ParamsReply, WireError, decode, encode
from schemas.export import rendered
from schemas.wire import encode_json, is_binary, is_json_object

if TYPE_CHECKING:  # foxglove-sdk only once a recording draws (the import is slow: not for every racecar command)
    from racecar.view.foxglove_topics import FoxgloveTopics

INBOX_DEPTH = 65536  # samples waiting to be written; beyond that the newest are dropped and counted
PROGRESS_PERIOD_S = 1.0
ASK_TIMEOUT_S = 2.0  # for the services' parameters and the sim's map: they answer at once
MAP_RECHECK_S = 5.0  # how often the sim's map is asked again (a restarted sim may load another), as the view does
NS_PER_S = 1_000_000_000
JSON_PROFILE = "json"  # ours: every key as JSON with its JSON Schema
ROS2_PROFILE = "ros2"  # racecar/recording/ros2_profile.py: a rosbag2 bag
JSON, JSON_SCHEMA = "json", "jsonschema"  # the keys' message and schema encodings, as Foxglove reads JSON channels


def recorded_keys() -> list[str]:
    """Every published key of the stack (runtime/keys.py), templates as wildcards."""
    return [info.key.replace("{service}", "*") for info in keys.KEYS
            if info.message is not None and "queryable" not in info.publisher]


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("record", help="record the bus to an MCAP file (like ros2 bag record; opens in Foxglove)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=Path, help="the .mcap file to write (--profile ros2: the bag's new directory)")
    parser.add_argument("--keys", nargs="+", metavar="KEY", help="only these keys (wildcards allowed)")
    parser.add_argument("--duration", type=float, help="stop after this many wall seconds (default: on Ctrl-C)")
    parser.add_argument("--profile", choices=(JSON_PROFILE, ROS2_PROFILE), default=JSON_PROFILE,
                        help="json: ours, every key; ros2: a rosbag2 bag of the keys ROS 2 has messages for "
                             "(default %(default)s)")
    parser.add_argument("--raw-only", action="store_true",
                        help="json: only the keys, without the live Foxglove view's topics (/scan, /tf, /map, "
                             "...) beside them")
    parser.add_argument("--car", help="--profile ros2: a car file or packaged car, its topic names (default: the "
                                      "packaged ros2.yaml)")
    add_client_arguments(parser, access.MONITOR)
    parser.set_defaults(func=cmd_record)


class Recording:
    """The MCAP side: a schema per message type, a channel per key, messages in arrival order (pure file
    work); with `topics`, beside each key's message the live Foxglove view's messages it makes, at the
    same log and publish time (protobuf in the sdk's own schemas and encoding, JSON with its JSON Schema)."""

    def __init__(self, out, topics: FoxgloveTopics | None = None) -> None:
        from mcap.writer import Writer

        self.writer = Writer(out)
        self.writer.start(profile="", library="racecar-zenoh")
        self.schemas = rendered()
        self.topics = topics
        self._json_topic_schemas: dict[str, dict] = {}
        if topics is not None:
            from racecar.view.foxglove_topics import json_topic_schemas

            self._json_topic_schemas = json_topic_schemas()
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._view_channels: dict[str, int] = {}
        self.messages = 0
        self.bytes = 0
        self.unknown = 0
        self.invalid = 0  # binary payloads that did not decode, so have no JSON to write
        self.drawn = 0  # the Foxglove view's messages
        self.drawn_bytes = 0
        self.undrawn = 0  # keys' messages that did not decode or draw: no Foxglove messages for them
        self._models: dict[str, type] = {}

    def _schema(self, name: str, encoding: str, data: bytes) -> int:
        if name not in self._schema_ids:
            self._schema_ids[name] = self.writer.register_schema(name=name, encoding=encoding, data=data)
        return self._schema_ids[name]

    def _channel(self, key: str, model: type | None = None) -> int | None:
        if key not in self._channels:
            try:
                model = model or keys.message_type(key)
            except KeyError:
                return None
            self._models[key] = model
            name = model.__name__
            schema_id = self._schema(name, JSON_SCHEMA, self.schemas[f"{name}.schema.json"].encode())
            self._channels[key] = self.writer.register_channel(topic=key, message_encoding=JSON,
                                                               schema_id=schema_id)
        return self._channels[key]

    def _view_channel(self, topic: str, message: Any) -> int:
        """A Foxglove view topic's channel: JSON bytes with the topic's JSON Schema, else a foxglove
        message with the sdk's schema (its FileDescriptorSet) and encoding."""
        if topic not in self._view_channels:
            if isinstance(message, bytes):
                schema = self._json_topic_schemas[topic]
                name = schema["title"]  # a key's copy shares the key's schema (the titles are the models')
                text = self.schemas.get(f"{name}.schema.json") or json.dumps(schema)
                schema_id, encoding = self._schema(name, JSON_SCHEMA, text.encode()), JSON
            else:
                sdk = type(message).get_schema()
                schema_id, encoding = self._schema(sdk.name, sdk.encoding, bytes(sdk.data)), sdk.encoding
            self._view_channels[topic] = self.writer.register_channel(topic=topic, message_encoding=encoding,
                                                                      schema_id=schema_id)
        return self._view_channels[topic]

    def add(self, key: str, payload: bytes, received_ns: int, model: type | None = None) -> None:
        """A message as it came off the bus; `model` for a key that is not published (a query's reply)."""
        channel = self._channel(key, model)
        if channel is None:
            self.unknown += 1  # not one of the stack's keys: nothing to check it against
            return
        message = None
        if is_binary(self._models[key]) and not is_json_object(payload):  # JSON already: kept as it came
            try:
                message = decode(self._models[key], payload)
            except WireError:
                self.invalid += 1
                return
            payload = encode_json(message)
        self.writer.add_message(channel_id=channel, log_time=received_ns, data=payload, publish_time=received_ns,
                                sequence=self.messages)
        self.messages += 1
        self.bytes += len(payload)
        if self.topics is not None:
            self._draw(key, message, payload, received_ns)

    def _draw(self, key: str, message: BaseModel | None, payload: bytes, received_ns: int) -> None:
        """The Foxglove view's messages of a key's message, logged when it was."""
        try:
            message = message if message is not None else decode(self._models[key], payload)
            drawn = self.topics.messages(key, message)
        except Exception:  # noqa: BLE001 - a payload not its schema's, a map that cannot be drawn, a drawing
            self.undrawn += 1  # bug: the key's message is recorded all the same, only its drawing is missing
            return
        for each in drawn:
            data = each.message if isinstance(each.message, bytes) else each.message.encode()
            self.writer.add_message(channel_id=self._view_channel(each.topic, each.message), log_time=received_ns,
                                    data=data, publish_time=received_ns, sequence=self.drawn)
            self.drawn += 1
            self.drawn_bytes += len(data)

    def metadata(self, name: str, values: dict) -> None:
        self.writer.add_metadata(name=name, data={k: json.dumps(v) for k, v in values.items()})

    def finish(self) -> None:
        self.writer.finish()


def _parameters(node, recording: Recording) -> None:
    """The parameters in effect, as metadata `params/<service>` (services that do not answer are skipped)."""
    for service in keys.PARAMETERISED:
        try:
            reply = node.ask(keys.PARAMS_GET.format(service=service), None, ParamsReply, ASK_TIMEOUT_S)
        except WireError:
            continue
        if reply is not None:
            recording.metadata(f"params/{service}", reply.params)


def _ask_map(node) -> OccupancyMap | None:
    try:
        return node.ask(keys.SIM_MAP, None, OccupancyMap, ASK_TIMEOUT_S)
    except WireError:
        return None


def _map(node, recording: Recording) -> OccupancyMap | None:
    """The sim's map on channel `sim/map`; None if no sim answered."""
    occupancy = _ask_map(node)
    if occupancy is not None:
        recording.add(keys.SIM_MAP, encode(occupancy), time.time_ns(), OccupancyMap)
    return occupancy


class MapWatch:
    """The sim's map asked again every MAP_RECHECK_S on a thread of its own (a restarted sim may load
    another, and `sim/map` is a query, not a publication): each one unlike the last is handed over by
    `changed` as a sample (key, payload, arrival ns) for the recorder's thread to write."""

    def __init__(self, node, first: OccupancyMap | None) -> None:
        self.node = node
        self.last = first
        self._changes: queue.SimpleQueue[tuple[str, bytes, int]] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="record-map", daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        while not self._stop.wait(MAP_RECHECK_S):
            occupancy = _ask_map(self.node)
            if occupancy is not None and occupancy != self.last:
                self.last = occupancy
                self._changes.put((keys.SIM_MAP, encode(occupancy), time.time_ns()))

    def changed(self) -> list[tuple[str, bytes, int]]:
        out = []
        while not self._changes.empty():
            out.append(self._changes.get_nowait())
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=ASK_TIMEOUT_S + 1.0)


def cmd_record(args: argparse.Namespace) -> int:
    opened = open_tool(args, "record")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    with node, contextlib.ExitStack() as files:
        recording = _open(args, files)
        if isinstance(recording, int):
            return recording
        tap = RawTap(node, args.keys or recorded_keys(), INBOX_DEPTH)
        _parameters(node, recording)
        first_map = _map(node, recording)
        if first_map is None:
            print(f"racecar record: no map: the sim did not answer {keys.SIM_MAP}", file=sys.stderr)
        # ours only: a ROS 2 bag has no message for the map
        map_watch = MapWatch(node, first_map) if isinstance(recording, Recording) else None
        started = time.monotonic()
        next_progress = started + PROGRESS_PERIOD_S
        progress = LiveLine(sys.stderr)
        try:
            while not shutdown.requested and (args.duration is None or time.monotonic() - started < args.duration):
                sample = tap.get(timeout=0.1)
                if sample is not None:
                    recording.add(*sample)
                for sample in map_watch.changed() if map_watch is not None else ():
                    recording.add(*sample, OccupancyMap)
                if time.monotonic() >= next_progress:
                    next_progress += PROGRESS_PERIOD_S
                    progress.show(f"recording {args.out}: {recording.messages} messages, "
                                  f"{recording.bytes / 1e6:.1f} MB, {time.monotonic() - started:.0f} s")
        finally:
            if map_watch is not None:
                map_watch.close()
            for sample in tap.close():  # what arrived before the subscribers went
                recording.add(*sample)
            recording.finish()
            elapsed = max(time.monotonic() - started, 1e-9)
            skipped = getattr(recording, "skipped", None)  # ros2: our keys without a ROS 2 message
            progress.done(f"recorded {args.out}: {recording.messages} messages in {elapsed:.1f} s "
                          f"({recording.messages / elapsed:.0f}/s, {recording.bytes / 1e6 / elapsed * 60:.1f} MB/min "
                          f"of {'CDR' if skipped is not None else 'JSON'}), {tap.dropped} dropped, "
                          f"{recording.unknown} on unknown keys"
                          + (f", {recording.invalid} invalid" if recording.invalid else "")
                          + _drawn_summary(recording)
                          + (f", {sum(skipped.values())} skipped (no ROS 2 message: "
                             f"{', '.join(f'{k} {n}' for k, n in sorted(skipped.items()))})" if skipped else ""))
    return 0


def _drawn_summary(recording) -> str:
    if getattr(recording, "topics", None) is None:
        return ""
    return (f", {recording.drawn} Foxglove view messages ({recording.drawn_bytes / 1e6:.1f} MB)"
            + (f", {recording.undrawn} not drawn" if recording.undrawn else ""))


def view_topics() -> FoxgloveTopics:
    """The live view's conversion, with the packaged parameters as the live view draws with."""
    from racecar.view.foxglove_topics import FoxgloveTopics

    return FoxgloveTopics(load(CarParams), load(PerceptionParams).max_fit_range)


def _open(args: argparse.Namespace, files: contextlib.ExitStack):
    """The recording `args.profile` asks for, its file open on `files`; an exit code if it cannot be."""
    if args.profile == JSON_PROFILE:
        return Recording(files.enter_context(open(args.out, "wb")), None if args.raw_only else view_topics())
    from racecar.recording.ros2_bag import BagError, Ros2Recording, profile_for
    from runtime.params import ParamError

    try:
        return Ros2Recording(args.out, profile_for(args.car))
    except (BagError, ParamError) as exc:
        print(f"racecar record: {exc}", file=sys.stderr)
        return 2
