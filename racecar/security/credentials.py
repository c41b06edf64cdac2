"""`racecar credentials init DIR`: a password for every role of runtime/access.py,
as the router's dictionary (users.txt) and one client file per role, readable
by their owner only. Copy `operator.json5` (or `monitor.json5`) to the
machine the car is driven (or watched) from; the rest stays on the car."""
from __future__ import annotations

import argparse
import base64
import json
import os
import re
import secrets
import sys
from pathlib import Path

from racecar.security import certificates
from runtime.access import (
    CAR_FILE,
    CAR_ROLES,
    DICTIONARY_FILE,
    FLEET_FILE,
    FLEET_ROLES,
    ROLES,
    ROUTER_USER,
    fleet_acl,
    fleet_user,
    role_file,
    router_acl,
)
from schemas.messages import CAR_NAME_PATTERN

PASSWORD_BYTES = 24  # 192 bits from the OS's CSPRNG, URL-safe text
PRIVATE_FILE = 0o600
PRIVATE_DIR = 0o700


def _write_private(path: Path, text: str) -> None:
    """Create `path` readable and writable by its owner only (never world-readable, not even briefly)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, PRIVATE_FILE)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, PRIVATE_FILE)  # O_CREAT's mode does not change an existing file's


ZENOHD_FILE = "zenohd.json5"
CONTAINER_DIR = "/run/secrets"  # where docker-compose.yml mounts the router's credentials (its secrets)
COMPOSE_LISTEN = "tcp/0.0.0.0:7447"


def zenohd_config(password: str, tls: bool, namespace: str = "", cars: tuple[str, ...] = ()) -> dict:
    """A zenohd configuration for the compose router (the eclipse/zenoh image): the same
    authentication and roles as `python -m racecar.stack.router --credentials`, its files at CONTAINER_DIR."""
    config: dict = {
        "mode": "router",
        "listen": {"endpoints": [COMPOSE_LISTEN]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"auth": {"usrpwd": {"user": ROUTER_USER, "password": password,
                                          "dictionary_file": f"{CONTAINER_DIR}/{DICTIONARY_FILE}"}}},
        "access_control": fleet_acl(cars) if cars else router_acl(namespace),
    }
    if tls:
        config["transport"]["link"] = {"tls": certificates.listen_files(CONTAINER_DIR)}
    return config


def init(directory: Path, force: bool = False, tls_hosts: tuple[str, ...] = (), namespace: str = "",
         cars: tuple[str, ...] = ()) -> list[Path]:
    """Write fresh credentials into `directory`; refuses to replace existing ones unless `force`.
    With `tls_hosts`, also a CA and the router's certificate for those names (and loopback), and
    every role file carries the CA. With `cars`, a fleet's: the sim's, the fleet operator's and monitor's
    files in `directory`, each car's roles' in `directory/CAR` (runtime/access.py fleet_acl)."""
    dictionary = directory / DICTIONARY_FILE
    if dictionary.exists() and not force:
        raise FileExistsError(f"{dictionary} exists: credentials are already there (--force replaces them, "
                              "and every copy of the old ones stops working)")
    directory.mkdir(parents=True, exist_ok=True)
    os.chmod(directory, PRIVATE_DIR)
    passwords = {user: secrets.token_urlsafe(PASSWORD_BYTES) for user in (ROUTER_USER, *ROLES)}
    written = []
    link: dict = {}
    if tls_hosts:
        pems = certificates.make((*tls_hosts, *(h for h in certificates.DEFAULT_HOSTS if h not in tls_hosts)))
        for name, pem in pems.items():
            _write_private(directory / name, pem.decode())
            written.append(directory / name)
        link = {"link": {"tls": {"root_ca_certificate_base64":
                                 base64.b64encode(pems[certificates.CA_FILE]).decode()}}}
    users = [(role, role_file(str(directory), role)) for role in ROLES]
    if cars:  # a fleet: its sim, operator and monitor here; each car's roles in its own directory
        users = [(role, role_file(str(directory), role)) for role in FLEET_ROLES]
        for car in cars:
            (directory / car).mkdir(exist_ok=True)
            os.chmod(directory / car, PRIVATE_DIR)
            users += [(fleet_user(car, role), role_file(str(directory / car), role)) for role in CAR_ROLES]
        passwords |= {user: secrets.token_urlsafe(PASSWORD_BYTES) for user, _ in users}
        passwords |= {fleet_user(car, ROUTER_USER): secrets.token_urlsafe(PASSWORD_BYTES) for car in cars}
        _write_private(directory / FLEET_FILE, json.dumps({"cars": list(cars)}) + "\n")
        written.append(directory / FLEET_FILE)
        for car in cars:  # what a car on a host of its own needs: its router's dictionary, which car it is
            mine = [ROUTER_USER, fleet_user(car, ROUTER_USER), *(fleet_user(car, role) for role in CAR_ROLES)]
            _write_private(directory / car / DICTIONARY_FILE, "".join(f"{u}:{passwords[u]}\n" for u in mine))
            _write_private(directory / car / CAR_FILE, json.dumps({"car": car}) + "\n")
            written += [directory / car / DICTIONARY_FILE, directory / car / CAR_FILE]
    for user, path in users:
        body = {"transport": {"auth": {"usrpwd": {"user": user, "password": passwords[user]}}, **link}}
        _write_private(path, json.dumps(body, indent=2) + "\n")
        written.append(path)
    passwords = {user: passwords[user] for user in (ROUTER_USER, *(u for u, _ in users),
                                                     *(fleet_user(car, ROUTER_USER) for car in cars))}
    _write_private(dictionary, "".join(f"{user}:{password}\n" for user, password in passwords.items()))
    written.append(dictionary)
    zenohd = directory / ZENOHD_FILE
    config = zenohd_config(passwords[ROUTER_USER], bool(tls_hosts), namespace, cars)
    _write_private(zenohd, json.dumps(config, indent=2) + "\n")
    written.append(zenohd)
    return written


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("credentials", help="create the bus's credentials (a password per role)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    which = parser.add_subparsers(dest="action", required=True)
    make = which.add_parser("init", help="write users.txt and a credential file per role into DIR (mode 0600)")
    make.add_argument("directory", type=Path)
    make.add_argument("--force", action="store_true", help="replace existing credentials")
    make.add_argument("--tls", nargs="+", default=(), metavar="HOST",
                      help="also a CA and a router certificate for these names or addresses, for tls/ endpoints")
    make.add_argument("--namespace", default="", help="the car's key prefix, for the compose router's roles")
    make.add_argument("--fleet", metavar="CAR,CAR", help="a fleet's credentials: each car's roles in DIR/CAR, "
                                                         "acting under its name only")
    make.set_defaults(func=_cmd_init)


def _cmd_init(args: argparse.Namespace) -> int:
    try:
        cars = tuple(c for c in (args.fleet or "").split(",") if c)
        bad = [c for c in cars if not re.fullmatch(CAR_NAME_PATTERN, c)]
        if bad or len(set(cars)) != len(cars):
            print(f"racecar: --fleet {args.fleet}: distinct names of 1-32 letters, digits, _ or -", file=sys.stderr)
            return 2
        init(args.directory, args.force, tuple(args.tls), args.namespace.strip("/"), cars)
    except (FileExistsError, OSError) as exc:
        print(f"racecar: {exc}", file=sys.stderr)
        return 1
    print(f"credentials for {', '.join(ROLES)} in {args.directory} (owner-only).\n"
          f"  the car:      racecar up --listen tcp/0.0.0.0:7447 --credentials {args.directory}\n"
          f"  an operator:  copy {role_file(str(args.directory), 'operator')} to the other machine, then\n"
          "                racecar teleop --connect tcp/CAR:7447 --credentials operator.json5\n"
          f"  a monitor:    the same with {role_file(str(args.directory), 'monitor').name}", file=sys.stderr)
    return 0
