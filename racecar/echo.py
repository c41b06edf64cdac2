"""`racecar echo KEY`: print what is published on a key of the stack, one JSON
line per message, like `ros2 topic echo` (read-only: the monitor role suffices).
Keys are those of runtime/keys.py, relative to the car's namespace; wildcards
(`health/*`, `drive/**`) print every match with its key."""
from __future__ import annotations

import argparse
import json
import sys

from racecar.client import RawTap, add_client_arguments, open_tool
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
    with_key = "*" in args.key
    with node:
        tap = RawTap(node, [args.key], INBOX_DEPTH)
        printed = 0
        try:
            while not shutdown.requested and (args.count is None or printed < args.count):
                sample = tap.get(timeout=0.1)
                if sample is not None:
                    print(render(*sample[:2], args.field, with_key), flush=True)
                    printed += 1
        except BrokenPipeError:  # `racecar echo ... | head`
            pass
        finally:
            tap.close()  # the unread rest is not printed: the count or Ctrl-C said stop
        if tap.dropped:
            print(f"racecar echo: {tap.dropped} messages dropped (printing fell behind)", file=sys.stderr)
    return 0
