"""One relay of `benchmarks.pipeline`'s typed floor: the stack's bus and wire
without its logic. Where benchmarks/bare_relay.py forwards bytes, this runs a
runtime.bus Node, as a service does: each message is decoded and validated by
schemas.wire on Zenoh's thread (a scan as the perception and safety nodes read
it, a ScanFrame), handed to the node's handler (at once or via
its inbox), and answered with a message of the key's type built through its
pydantic model (`--template`, a JSON file of one, given the input's stamp),
encoded and put. So the typed floor costs what any Python service on this
contract must, before it computes anything.

    python -m benchmarks.typed_relay --connect EP --sub typed/scan --pub typed/perception/wall --template T.json
    python -m benchmarks.typed_relay --connect EP --pub typed/scan --template scan.json --source-hz 40 \\
        --control typed/run

Keys are the stack's under a prefix; their types are the stack's keys'
(runtime.keys.message_type of the key less its first part). A source
(`--source-hz`) publishes the template, stamped by counting scan periods,
while the last payload on `--control` was b"1".
"""
from __future__ import annotations

import argparse
import threading
from functools import partial
from pathlib import Path

from pydantic import BaseModel

from benchmarks.bare_relay import RUN, run_source
from runtime import keys
from runtime.bus import BusConfig, Node, Shutdown
from runtime.host_tuning import set_scheduling
from schemas import LaserScan, decode, decode_scan_frame


def message_type(key: str) -> type[BaseModel]:
    """The type of a prefixed key: the stack's key after the prefix."""
    return keys.message_type(key.split("/", 1)[1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.typed_relay", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", required=True)
    parser.add_argument("--sub", help="key to answer (its messages' stamps are the answers')")
    parser.add_argument("--listen", action="append", default=[], help="key subscribed to and decoded, not answered")
    parser.add_argument("--pub", required=True)
    parser.add_argument("--template", required=True, help="JSON file of one message of --pub's type")
    parser.add_argument("--source-hz", type=float, help="publish on our own at this rate instead of answering")
    parser.add_argument("--control", help="the source runs while the last payload here was b'1'")
    parser.add_argument("--realtime-priority", type=int,
                        help="SCHED_FIFO priority, as host.yaml gives the service this relay stands in for")
    args = parser.parse_args(argv)
    refused = set_scheduling(args.realtime_priority)  # before the session: its threads inherit it
    if refused is not None:
        print(f"typed_relay: normal scheduling ({refused})", flush=True)
    out_type = message_type(args.pub)
    template = out_type.model_validate_json(Path(args.template).read_bytes()).model_dump()
    shutdown = Shutdown().install()
    with Node(f"typed_relay_{args.pub.replace('/', '_')}", BusConfig(connect=(args.connect,)), shutdown,
              health=False) as node:
        publisher = node.publisher(args.pub, out_type)

        def answer(message: BaseModel) -> None:
            publisher.put(out_type.model_validate({**template, "stamp": message.stamp}))

        def subscribe(key: str, handler) -> None:
            model = message_type(key)
            decoder = decode_scan_frame if model is LaserScan else partial(decode, model)  # as the services read it
            node.subscribe_decoded(key, decoder, handler)

        if args.sub:
            subscribe(args.sub, answer)
        for key in args.listen:
            subscribe(key, lambda _message: None)
        running = threading.Event()
        if args.control:
            node.tap(args.control, lambda payload: running.set() if payload == RUN else running.clear())
        if args.source_hz:
            run_source(running, lambda: node.running, args.source_hz,
                       lambda stamp: publisher.put(out_type.model_validate({**template, "stamp": stamp})))
        else:
            node.spin()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
