"""`racecar echo KEY`: print what is published on a key of the stack, one JSON
line per message, like `ros2 topic echo` (read-only: the monitor role suffices).
Keys are those of runtime/keys.py, relative to the car's namespace; wildcards
(`health/*`, `drive/**`) print every match with its key."""
from __future__ import annotations

import argparse
import json
import queue

import zenoh

from racecar.client import add_client_arguments, open_tool
from runtime import keys
from schemas import WireError, decode

INBOX_DEPTH = 1024  # messages waiting to be printed; beyond that the oldest are dropped and counted


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("echo", help="print the messages on a key (like ros2 topic echo)", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("key", help="e.g. drive/out, wall_follower/status, health/*")
    parser.add_argument("--count", type=int, help="exit after this many messages")
    parser.add_argument("--field", help="print only this field of each message (e.g. speed)")
    add_client_arguments(parser)
    parser.set_defaults(func=cmd_echo)


def render(key: str, payload: bytes, field: str | None, with_key: bool) -> str:
    """One line for a sample: the validated message as JSON (invalid or unknown payloads as text)."""
    try:
        data = decode(keys.message_type(key), payload).model_dump(mode="json")
    except KeyError:  # not one of the stack's published keys: show it as it is
        data = payload.decode(errors="replace")
    except WireError as exc:
        data = {"invalid": str(exc), "payload": payload.decode(errors="replace")}
    if field is not None and isinstance(data, dict):
        data = data.get(field)
    return json.dumps({"key": key, "message": data}) if with_key else json.dumps(data)


def cmd_echo(args: argparse.Namespace) -> int:
    opened = open_tool(args, "echo")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    inbox: queue.Queue[tuple[str, bytes]] = queue.Queue(INBOX_DEPTH)
    prefix = node.key("")
    with_key = "*" in args.key

    def on_sample(sample: zenoh.Sample) -> None:  # a Zenoh thread: hand over, never block
        try:
            inbox.put_nowait((str(sample.key_expr)[len(prefix):], sample.payload.to_bytes()))
        except queue.Full:
            node.counters.add("echo.dropped")

    with node:
        subscriber = node.session.declare_subscriber(node.key(args.key), on_sample)
        printed = 0
        try:
            while not shutdown.requested and (args.count is None or printed < args.count):
                try:
                    key, payload = inbox.get(timeout=0.1)
                except queue.Empty:
                    continue
                print(render(key, payload, args.field, with_key), flush=True)
                printed += 1
        except BrokenPipeError:  # `racecar echo ... | head`
            pass
        finally:
            subscriber.undeclare()
    return 0
