"""A Zenoh router for running the stack locally: a Python session in router
mode (the same role as `zenohd`, which docker compose uses instead).

    python -m racecar.router --listen tcp/127.0.0.1:7447
"""
from __future__ import annotations

import argparse
import logging
import os
import time

import zenoh

from runtime.bus import DEFAULT_ENDPOINT, Shutdown, setup_logging, zenoh_config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m racecar.router", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", default=os.environ.get("RACECAR_LISTEN", DEFAULT_ENDPOINT),
                        help="endpoint(s) to listen on, comma-separated (env RACECAR_LISTEN, default %(default)s)")
    parser.add_argument("--zenoh-config", default=os.environ.get("RACECAR_ZENOH_CONFIG"),
                        help="JSON5 Zenoh config file (auth, access control); --listen overrides its endpoints")
    args = parser.parse_args(argv)
    setup_logging()
    log = logging.getLogger("router")
    shutdown = Shutdown().install()
    listen = tuple(e for e in args.listen.split(",") if e)
    try:
        session = zenoh.open(zenoh_config("router", listen=listen, base_file=args.zenoh_config))
    except zenoh.ZError as exc:
        log.error("cannot start the router on %s: %s", args.listen, exc)
        return 1
    log.info("listening on %s", args.listen)
    try:
        while not shutdown.requested:
            time.sleep(0.1)  # nothing to do but stay up; the signal handler sets the flag
    finally:
        session.close()
        log.info("closed (%s)", shutdown.signal_name or "done")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
