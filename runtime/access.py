"""Who may do what on the bus: the roles of the car's own processes and of the
people operating it, as Zenoh's own access control (`access_control`) over
user/password authentication (`transport/auth/usrpwd`), both enforced by the
router. Every role is a username; nothing unauthenticated gets a session.

- each service publishes only its own outputs (and its health and liveliness
  token), subscribes only to its inputs, and answers only its own queries;
- `operator` drives (`drive/teleop`), sets parameters and controls the sim,
  and reads everything;
- `monitor` reads everything, parameters and the map, nothing else.

`grants()` is the table; `router_acl()` turns it into the router's config."""
from __future__ import annotations

import ipaddress
import json
from dataclasses import dataclass, replace
from pathlib import Path

from runtime import keys
from runtime.params import MuxParams, load

SERVICES = ("sim", "perception", "wall_follower", "safety", "mux")
ROS2_BRIDGE = "ros2_bridge"  # in place of the sim on a real ROS 2 car (racecar up --ros2); not started by default
NODES = (*SERVICES, ROS2_BRIDGE)  # every process of the car: health reports and a liveliness token
OPERATOR = "operator"
MONITOR = "monitor"
REPLAY = "replay"  # racecar replay: stands in for the car's sensors, and may hear perception's answers (--lockstep)
TOOL_ROLES = (OPERATOR, MONITOR, REPLAY)  # the roles a person's tools take (--role)
ROLES = (*NODES, *TOOL_ROLES)
EVERYTHING = "**"
# rmw_zenoh's ROS 2 graph (liveliness tokens, services/ros2_bridge/graph.py) of ROS_DOMAIN_ID 0, as
# keys.RMW_ZENOH_KEYS its topics: `@ros2_lv` is a verbatim chunk, which no `**` grant reaches.
ROS2_GRAPH_TOKENS = "@ros2_lv/0/**"


@dataclass(frozen=True)
class Grants:
    """What a role may do, as relative key expressions (the namespace goes in front)."""

    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    answers: tuple[str, ...] = ()  # queryables it declares
    queries: tuple[str, ...] = ()  # queryables it may ask


def grants(mux: MuxParams | None = None) -> dict[str, Grants]:
    """Every role's grants; the mux's inputs and locks are read from its parameters."""
    mux = mux or load(MuxParams)
    sim_controls = (keys.SIM_PAUSE, keys.SIM_RESUME, keys.SIM_RESET, keys.SIM_OBSTACLE_ADD, keys.SIM_OBSTACLE_REMOVE)
    params_get = tuple(keys.PARAMS_GET.format(service=s) for s in keys.PARAMETERISED)
    params_set = tuple(keys.PARAMS_SET.format(service=s) for s in keys.PARAMETERISED)
    table = {
        "sim": Grants(publishes=(keys.SCAN, keys.CLOCK, keys.SIM_STATE, keys.ODOM, keys.SIM_STATUS, keys.SIM_FLEET),
                      subscribes=(keys.DRIVE_OUT, keys.LOOP_ACK.format(service="*")),
                      answers=(*sim_controls, keys.SIM_MAP)),
        "perception": Grants(publishes=(keys.WALL,), subscribes=(keys.SCAN, keys.ODOM)),
        "wall_follower": Grants(publishes=(keys.DRIVE_NAV, keys.FOLLOWER_STATUS),
                                subscribes=(keys.WALL, keys.MUX_STATUS), answers=(keys.FOLLOWER_PARAMS,)),
        "safety": Grants(publishes=(keys.DRIVE_SAFETY, keys.SAFETY_STATUS),
                         subscribes=(keys.SCAN, keys.ODOM, keys.DRIVE_NAV, keys.CLOCK)),
        "mux": Grants(publishes=(keys.DRIVE_OUT, keys.MUX_STATUS),
                      subscribes=(keys.CLOCK, *(i.key for i in mux.inputs), *(lock.key for lock in mux.locks))),
        OPERATOR: Grants(publishes=(keys.DRIVE_TELEOP,), subscribes=(EVERYTHING,),
                         queries=(*sim_controls, keys.SIM_MAP, keys.FOLLOWER_PARAMS, *params_get, *params_set)),
        MONITOR: Grants(subscribes=(EVERYTHING,), queries=(keys.SIM_MAP, *params_get)),
        # The recorded sim: its sensors, its ground truth and its map (asked first: a live sim's wins).
        REPLAY: Grants(publishes=(keys.SCAN, keys.ODOM, keys.CLOCK, keys.SIM_STATE), subscribes=(keys.WALL,),
                       answers=(keys.SIM_MAP,), queries=(keys.SIM_MAP,)),
        # The car's ROS 2 keys both ways; our scan, odom, clock out and drive/out in, and the four of them
        # heard at start, to refuse to run if a ROS 2 publisher shares one (services/ros2_bridge/node.py).
        ROS2_BRIDGE: Grants(publishes=(keys.SCAN, keys.ODOM, keys.CLOCK, keys.ROS2_BRIDGE_KEYS, keys.RMW_ZENOH_KEYS),
                            subscribes=(keys.SCAN, keys.ODOM, keys.CLOCK, keys.DRIVE_OUT, keys.ROS2_BRIDGE_KEYS,
                                        keys.RMW_ZENOH_KEYS)),
    }
    for service in NODES:  # each may hear its own health report: its container's health check does
        table[service] = replace(table[service], subscribes=(*table[service].subscribes,
                                                             keys.HEALTH.format(service=service)))
    for service in keys.PARAMETERISED:  # each answers its own parameter services
        own = (keys.PARAMS_GET.format(service=service), keys.PARAMS_SET.format(service=service))
        table[service] = replace(table[service], answers=(*table[service].answers, *own))
    return table


def _scoped(namespace: str, key: str) -> str:
    return f"{namespace}/{key}" if namespace else key


def _rule(rule_id: str, messages: list[str], flows: list[str], key_exprs: list[str]) -> dict:
    return {"id": rule_id, "permission": "allow", "messages": messages, "flows": flows, "key_exprs": key_exprs}


def _subject_rules(subject: str, role: str, g: Grants, namespaces: tuple[str, ...]) -> list[dict]:
    """The rules of one subject (a username) of `role`, its grants under each of `namespaces`.
    Flows are the router's: ingress is what a client sends it, egress what it forwards to one."""
    def scoped(templates) -> list[str]:
        return [_scoped(ns, k) for ns in namespaces for k in templates]

    own_keys = (keys.HEALTH, keys.LOOP_ACK) if role in NODES else ()  # its health report and loop account
    publishes = scoped(g.publishes) + scoped(k.format(service=role) for k in own_keys)
    subscribes, answers, queries = scoped(g.subscribes), scoped(g.answers), scoped(g.queries)
    alive_all = scoped([keys.ALIVE.format(service="*")])
    rules: list[dict] = []

    def add(suffix: str, messages: list[str], flows: list[str], key_exprs: list[str]) -> None:
        if key_exprs:
            rules.append(_rule(f"{subject} {suffix}", messages, flows, key_exprs))

    # A publisher sends only where it has been told of a subscriber, a querier only where of a
    # queryable: each needs the other side's declarations forwarded to it, wildcards included
    # (a `health/*` subscriber is not within `health/sim`), so all of them. A declaration
    # carries no data; what flows is still only what the rules above and below allow.
    everything = scoped([EVERYTHING])
    add("publishes", ["put", "delete"], ["ingress"], publishes)
    add("learns of subscribers", ["declare_subscriber"], ["egress"], everything if publishes else [])
    add("subscribes", ["declare_subscriber"], ["ingress"], subscribes)
    add("receives", ["put", "delete"], ["egress"], subscribes)
    add("answers", ["declare_queryable", "reply"], ["ingress"], answers)
    add("is asked", ["query"], ["egress"], answers)
    add("queries", ["query"], ["ingress"], queries)
    add("learns of queryables", ["declare_queryable"], ["egress"], everything if queries else [])
    add("gets replies", ["reply"], ["egress"], queries)
    if role in NODES:
        tokens = [keys.ALIVE.format(service=role)] + ([keys.LOCKSTEP_ACTIVE] if role == "sim" else [])
        tokens += [ROS2_GRAPH_TOKENS] if role == ROS2_BRIDGE else []  # the bridge's node on ROS 2's graph
        add("is alive", ["liveliness_token"], ["ingress"], scoped(tokens))
    # Everyone may see who is alive: the launcher waits on it, the monitor shows it; who reads everything
    # (operator, monitor) sees ROS 2's graph too, as `ros2 node list` would.
    seen = alive_all + (scoped([ROS2_GRAPH_TOKENS]) if EVERYTHING in g.subscribes else [])
    add("sees liveliness", ["declare_liveliness_subscriber", "liveliness_query"], ["ingress"], seen)
    add("is told liveliness", ["liveliness_token", "reply"], ["egress"], seen)
    return rules


def _acl(subjects: list[tuple[str, str, tuple[str, ...]]], mux: MuxParams | None) -> dict:
    """Deny by default; each (username, role, namespaces) allowed its role's grants under those."""
    table = grants(mux)
    rules, ids, policies = [], [], []
    for subject, role, namespaces in subjects:
        own = _subject_rules(subject, role, table[role], namespaces)
        rules += own
        ids.append({"id": subject, "usernames": [subject]})
        policies.append({"id": subject, "rules": [r["id"] for r in own], "subjects": [subject]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": ids, "policies": policies}


def router_acl(namespace: str = "", mux: MuxParams | None = None) -> dict:
    """The router's `access_control` section for one car: deny by default, allow each role its grants."""
    return _acl([(role, role, (namespace,)) for role in grants(mux)], mux)


FLEET_ROLES = ("sim", OPERATOR, MONITOR)  # a fleet's own: its one sim, and who may drive or watch every car
CAR_ROLES = tuple(r for r in ROLES if r not in ("sim",))  # each car's: its services, and its own operator ...


def fleet_user(car: str, role: str) -> str:
    """A car's role's username in a fleet (`car1.perception`): its credential lets it act under car1/ only."""
    return f"{car}.{role}"


ROUTER_MESSAGES = ["put", "delete", "declare_subscriber", "declare_queryable", "query", "reply", "liveliness_token",
                   "declare_liveliness_subscriber", "liveliness_query"]


def _with_link(acl: dict, user: str, car: str) -> dict:
    """`acl` with one more subject: the router at the other end of a car's link (its car's router at the
    base station, the base's at the car), which carries that car's traffic and nothing else."""
    rule = _rule(f"{user} carries {car}", ROUTER_MESSAGES, ["ingress", "egress"], [_scoped(car, EVERYTHING)])
    acl["rules"].append(rule)
    acl["subjects"].append({"id": user, "usernames": [user]})
    acl["policies"].append({"id": user, "rules": [rule["id"]], "subjects": [user]})
    return acl


def fleet_acl(cars: tuple[str, ...], mux: MuxParams | None = None) -> dict:
    """The router's `access_control` for a fleet: each car's services and its own operator and monitor
    under its name only; the sim (it is every car's) and the fleet's operator and monitor under all; a
    car's own router, where the car runs on a host of its own, carries its car's keys only."""
    every = ("", *cars)
    acl = _acl([(role, role, every) for role in FLEET_ROLES]
               + [(fleet_user(car, role), role, (car,)) for car in cars for role in CAR_ROLES], mux)
    for car in cars:
        _with_link(acl, fleet_user(car, ROUTER_USER), car)
    return acl


# ------------------------------------------------------------ credentials
# A credentials directory (`racecar credentials init DIR`) holds the router's
# user:password dictionary and one client file per role; a remote operator's
# machine needs only its role's file.
DICTIONARY_FILE = "users.txt"
ROUTER_USER = "router"
FLEET_FILE = "fleet.json"  # a fleet's credentials (`init --fleet`): the cars, each a directory of its roles' files


CAR_FILE = "car.json"  # in a fleet car's directory: which car it is, for its own router on the car's host


def fleet_car(credentials: str | None) -> str | None:
    """The car a fleet car's credentials directory (DIR/CAR) is for; None otherwise."""
    path = Path(credentials) / CAR_FILE if credentials and Path(credentials).is_dir() else None
    if path is None or not path.exists():
        return None
    try:
        car = json.loads(path.read_text())["car"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CredentialsError(f"{path} is not a fleet car's credentials file: {exc}") from None
    if not isinstance(car, str) or not car:
        raise CredentialsError(f"{path}: car must be a name")
    return car


def fleet_cars(credentials: str | None) -> tuple[str, ...] | None:
    """The cars a credentials directory was made for (`racecar credentials init DIR --fleet ...`); None for
    one car's. CredentialsError if the file is unreadable."""
    if not credentials or not Path(credentials).is_dir() or not (Path(credentials) / FLEET_FILE).exists():
        return None
    path = Path(credentials) / FLEET_FILE
    try:
        cars = json.loads(path.read_text())["cars"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CredentialsError(f"{path} is not a fleet's credentials file: {exc}") from None
    if not isinstance(cars, list) or not all(isinstance(c, str) and c for c in cars):
        raise CredentialsError(f"{path}: cars must be a list of names")
    return tuple(cars)


class CredentialsError(ValueError):
    """Missing, unreadable or malformed credentials."""


def role_file(credentials: str, role: str) -> Path:
    """The client credential of `role`: `credentials` is a directory of them or one role's file."""
    path = Path(credentials)
    return path / f"{role}.json5" if path.is_dir() else path


TLS_CLIENT_KEYS = ("root_ca_certificate_base64",)  # what a role file may set under transport/link/tls


def client_credentials(credentials: str, role: str) -> tuple[dict, dict[str, str]]:
    """A client of `role`'s `transport/auth/usrpwd` section, and the `transport/link/tls` settings
    its file carries (the CA its router is checked against; empty without TLS), from one read."""
    path = role_file(credentials, role)
    try:
        transport = json.loads(path.read_text())["transport"]
        section = transport["auth"]["usrpwd"]
        user, password = section["user"], section["password"]
        tls = transport.get("link", {}).get("tls", {})
    except FileNotFoundError:
        raise CredentialsError(f"no credential for role {role!r}: {path} does not exist "
                               "(create them with `racecar credentials init DIR`)") from None
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise CredentialsError(f"{path} is not a credential file: {exc}") from None
    if not isinstance(user, str) or not isinstance(password, str) or not user or not password:
        raise CredentialsError(f"{path}: user and password must be non-empty strings")
    if not isinstance(tls, dict) or not all(isinstance(tls.get(k, ""), str) for k in TLS_CLIENT_KEYS):
        raise CredentialsError(f"{path}: transport.link.tls must map {', '.join(TLS_CLIENT_KEYS)} to text")
    return {"user": user, "password": password}, {k: tls[k] for k in TLS_CLIENT_KEYS if tls.get(k)}


def router_auth(credentials: str) -> dict:
    """The router's `transport/auth/usrpwd` section: the dictionary it checks clients against, and who it
    is to the routers it links to (a fleet car's router is `car1.router`)."""
    directory = Path(credentials)
    dictionary = directory / DICTIONARY_FILE
    if not dictionary.is_file():
        raise CredentialsError(f"{dictionary} does not exist: the router needs the credentials directory "
                               "made by `racecar credentials init DIR`")
    car = fleet_car(credentials)
    user = fleet_user(car, ROUTER_USER) if car else ROUTER_USER
    password = next((line.split(":", 1)[1] for line in dictionary.read_text().splitlines()
                     if line.startswith(f"{user}:")), None)
    if not password:
        raise CredentialsError(f"{dictionary} has no {user!r} entry")
    return {"user": user, "password": password, "dictionary_file": str(dictionary.resolve())}


# ------------------------------------------------------------- exposure
LOOPBACK_HOSTS = ("localhost",)  # addresses are judged by ipaddress


def split_endpoint(endpoint: str) -> tuple[str, str]:
    """The host (an IPv6 one without its brackets) and the port text of a Zenoh endpoint
    (`tcp/10.0.0.1:7447`, `tls/[::1]:7447#iface=lo`)."""
    address = endpoint.split("/", 1)[-1].split("#", 1)[0]
    host, _, port = address.rpartition(":") if ":" in address else (address, "", "")
    return host.strip("[]"), port


def is_loopback(endpoint: str) -> bool:
    """Whether a Zenoh endpoint (`tcp/127.0.0.1:7447`, `tcp/[::1]:7447`) listens on this host only."""
    return host_is_loopback(split_endpoint(endpoint)[0])


def host_is_loopback(host: str) -> bool:
    """Whether a listening address (`127.0.0.1`, `::1`, `localhost`) is reachable from this host only."""
    if host in LOOPBACK_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name other than localhost, or an interface: reachable from outside


def check_exposure(listen: tuple[str, ...], credentials: str | None) -> None:
    """Refuse to listen beyond this host without authentication."""
    exposed = [e for e in listen if not is_loopback(e)]
    if exposed and not credentials:
        raise CredentialsError(
            f"refusing to listen on {', '.join(exposed)} without credentials: anyone who reaches it could "
            "drive the car. Create them with `racecar credentials init DIR` and pass --credentials DIR "
            "(or listen on tcp/127.0.0.1 only)")
