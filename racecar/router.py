"""The Zenoh router for running the stack: a Python session in router mode
(the role of `zenohd`, which this machine cannot install).

    python -m racecar.router --listen tcp/127.0.0.1:7447
    python -m racecar.router --listen tcp/0.0.0.0:7447 --credentials DIR
    python -m racecar.router --credentials DIR/car1 --uplink tcp/BASE:7447   # a fleet car's own router

With credentials it admits only the users of DIR/users.txt and enforces the
roles of runtime/access.py (deny by default). Listening beyond loopback
without credentials is refused.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

import zenoh

from racecar.certificates import router_tls
from runtime import host_tuning
from runtime.access import (
    CredentialsError,
    check_exposure,
    fleet_acl,
    fleet_car,
    fleet_cars,
    router_acl,
    router_auth,
)
from runtime.bus import DEFAULT_ENDPOINT, Shutdown, add_host_arguments, setup_logging, zenoh_config
from runtime.params import HostParams, ParamError, load
from runtime.session import zenoh_reason

BAD_USAGE = 2


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m racecar.router", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--listen", default=os.environ.get("RACECAR_LISTEN", DEFAULT_ENDPOINT),
                        help="endpoint(s) to listen on, comma-separated (env RACECAR_LISTEN, default %(default)s)")
    parser.add_argument("--credentials", default=os.environ.get("RACECAR_CREDENTIALS"),
                        help="credentials directory: authenticate every client and enforce the roles "
                             "(env RACECAR_CREDENTIALS)")
    parser.add_argument("--namespace", default=os.environ.get("RACECAR_NAMESPACE", ""),
                        help="the car's key prefix, which the roles' grants are scoped to (env RACECAR_NAMESPACE)")
    parser.add_argument("--uplink", default=os.environ.get("RACECAR_UPLINK"),
                        help="another router's endpoint(s) to link to, comma-separated: a fleet car's router on its "
                             "own host links to the base station's (env RACECAR_UPLINK)")
    parser.add_argument("--zenoh-config", default=os.environ.get("RACECAR_ZENOH_CONFIG"),
                        help="JSON5 Zenoh config file (e.g. TLS); --listen overrides its endpoints")
    add_host_arguments(parser)
    args = parser.parse_args(argv)
    setup_logging()
    log = logging.getLogger("router")
    listen = tuple(e for e in args.listen.split(",") if e)
    try:
        check_exposure(listen, args.credentials)
        auth = router_auth(args.credentials) if args.credentials else None
        host = load(HostParams, args.host_params)
    except (CredentialsError, ParamError) as exc:
        log.error("%s", exc)
        return BAD_USAGE
    tls = router_tls(Path(args.credentials)) if args.credentials else None
    if any(e.startswith("tls/") for e in listen) and tls is None:
        log.error("a tls/ endpoint needs the router's certificate: racecar credentials init DIR --tls HOST")
        return BAD_USAGE
    uplink = tuple(e for e in (args.uplink or "").split(",") if e)
    config = zenoh_config("router", listen=listen, connect=uplink, base_file=args.zenoh_config, auth=auth, tls=tls)
    # A fleet's credentials scope each car's roles to its name, one car's to --namespace. A fleet car's own
    # router (DIR/CAR) authenticates its car's processes but enforces no roles: Zenoh's usrpwd names only
    # the connecting side of a link, so the base station's router, which this one links to, could not be
    # told apart from an intruder here; the base station's router confines this car's link to its keys.
    car = fleet_car(args.credentials) if auth is not None else None
    if auth is not None and car is None:
        cars = fleet_cars(args.credentials)
        acl = fleet_acl(cars) if cars is not None else router_acl(args.namespace.strip("/"))
        config.insert_json5("access_control", json.dumps(acl))
    shutdown = Shutdown().install()
    tuning = host_tuning.tune("router", host, log)  # before the session: its threads inherit the scheduling
    try:
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            log.error("cannot start the router on %s: %s", args.listen, zenoh_reason(exc))
            return 1
        log.info("listening on %s%s", args.listen, (f", authenticated, {car}'s router: its roles enforced at "
                                                    f"the base station" if car else ", authenticated, roles enforced")
                 if auth else " (no authentication: loopback only)")
        try:
            while not shutdown.requested:
                time.sleep(0.1)  # nothing to do but stay up; the signal handler sets the flag
        finally:
            session.close()
            log.info("closed (%s)", shutdown.signal_name or "done")
        return 0
    finally:
        tuning.release()


if __name__ == "__main__":
    raise SystemExit(main())
