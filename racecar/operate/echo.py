"""`racecar echo KEY`: print what is published on a key of the stack, one JSON
line per message, like `ros2 topic echo` (read-only: the monitor role suffices).
Keys are those of runtime/keys.py, relative to the car's namespace; wildcards
(`health/*`, `drive/**`) print every match with its key."""
from __future__ import annotations

import argparse
import difflib
import json
import sys
import time

import zenoh

from racecar.operate.client import RawTap, add_client_arguments, open_tool
from runtime import keys
from schemas import WireError, decode

INBOX_DEPTH = 1024  # messages waiting to be printed; beyond that the oldest are dropped and counted
# Silence this long on a key is worth a word: the slowest of the stack's keys (health/*) comes at 1 Hz.
SILENCE_NOTICE_S = 3.0
BAD_USAGE = 2


def relative_key(text: str) -> tuple[str, str | None]:
    """The key as the bus names it, and a note if it was not typed so: ROS users type `/drive/out`,
    keys are relative to the namespace. ValueError for what is no key expression at all."""
    key = text.strip("/")
    note = f"keys have no leading or trailing '/': reading {key}" if key != text else None
    try:
        zenoh.KeyExpr(key)
    except zenoh.ZError:
        raise ValueError(f"{text!r} is not a key expression (chunks separated by '/', wildcards '*' and '**'; "
                         "e.g. drive/out, health/*)") from None
    return key, note


def silence_notice(key: str) -> str:
    """What to say when nothing came on `key`: like `ros2 topic echo`'s "does not appear to be published
    yet", naming the stack's keys it may have meant."""
    published = [info.key for info in keys.KEYS
                 if info.message is not None and info.reply is None and "{" not in info.key]
    if "*" in key:
        return f"nothing published on {key} yet; still waiting"
    try:
        keys.message_type(key)
    except KeyError:
        close = difflib.get_close_matches(key, published, n=3, cutoff=0.6)
        hint = f"did you mean {' or '.join(close)}?" if close else f"the stack's keys: {', '.join(published)}"
        return f"nothing published on {key} yet, and it is not a key of the stack ({hint}); still waiting"
    return f"nothing published on {key} yet (is the stack up, on this namespace?); still waiting"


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
    try:
        key, note = relative_key(args.key)
    except ValueError as exc:
        print(f"racecar echo: {exc}", file=sys.stderr)
        return BAD_USAGE
    if note:
        print(f"racecar echo: {note}", file=sys.stderr)
    opened = open_tool(args, "echo")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    with_key = "*" in key
    with node:
        tap = RawTap(node, [key], INBOX_DEPTH)
        printed = 0
        notice_due: float | None = time.monotonic() + SILENCE_NOTICE_S
        try:
            while not shutdown.requested and (args.count is None or printed < args.count):
                sample = tap.get(timeout=0.1)
                if sample is not None:
                    print(render(*sample[:2], args.field, with_key), flush=True)
                    printed += 1
                    notice_due = None
                elif notice_due is not None and time.monotonic() >= notice_due:
                    print(f"racecar echo: {silence_notice(key)}", file=sys.stderr, flush=True)
                    notice_due = None
        except BrokenPipeError:  # `racecar echo ... | head`
            pass
        finally:
            tap.close()  # the unread rest is not printed: the count or Ctrl-C said stop
        if tap.dropped:
            print(f"racecar echo: {tap.dropped} messages dropped (printing fell behind)", file=sys.stderr)
    return 0
