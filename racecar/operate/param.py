"""`racecar param get|set SERVICE ...`: a running service's parameters, like
`ros2 param get/set`. Names are dotted paths into the service's parameter
file (`pursuit.lookahead_min`); values are YAML scalars (`1.5`, `-1`, `seed`).

    racecar param get wall_follower velocity side
    racecar param set wall_follower velocity=1.5 pursuit.lookahead_min=0.6
    racecar param set safety seed.threshold=0.4

`get` needs the monitor role, `set` the operator's. A refused change (an
unknown name, a value out of range) changes nothing and exits 1 with the reason."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import yaml

from racecar.operate.client import add_client_arguments, open_tool
from runtime import access, keys
from schemas import ParamsReply, ParamsUpdate, WireError

QUERY_TIMEOUT_S = 5.0
REFUSED = 1
BAD_USAGE = 2


class UsageError(ValueError):
    pass


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("param", help="read or change a running service's parameters (like ros2 param)",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    which = parser.add_subparsers(dest="action", required=True)
    get = which.add_parser("get", help="print the parameters (all, or the names given) as JSON")
    get.add_argument("service", choices=keys.PARAMETERISED)
    get.add_argument("names", nargs="*", metavar="NAME")
    add_client_arguments(get, access.MONITOR)
    get.set_defaults(func=cmd_get)
    set_ = which.add_parser("set", help="change parameters: NAME=VALUE ...")
    set_.add_argument("service", choices=keys.PARAMETERISED)
    set_.add_argument("assignments", nargs="+", metavar="NAME=VALUE")
    add_client_arguments(set_, access.OPERATOR)
    set_.set_defaults(func=cmd_set)


def assignments_to_values(assignments: list[str]) -> dict[str, Any]:
    """`a.b=1` ... as the nested mapping {"a": {"b": 1}}."""
    values: dict[str, Any] = {}
    for item in assignments:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise UsageError(f"{item!r} is not NAME=VALUE")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise UsageError(f"{item!r}: the value is not YAML: {exc}") from None
        *parents, leaf = name.split(".")
        node = values
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UsageError(f"{name!r} goes inside a value set by another assignment")
        node[leaf] = value
    return values


def pick(params: dict[str, Any], names: list[str]) -> dict[str, Any]:
    """The dotted `names` of `params` (all of them when none are given)."""
    if not names:
        return params
    out = {}
    for name in names:
        value: Any = params
        for part in name.split("."):
            if not isinstance(value, dict) or part not in value:
                raise UsageError(f"no parameter {name!r}; top-level names: {', '.join(params)}")
            value = value[part]
        out[name] = value
    return out


def _run(args: argparse.Namespace, key: str, request: ParamsUpdate | None, names: list[str]) -> int:
    opened = open_tool(args, f"param_{args.action}")
    if isinstance(opened, int):
        return opened
    node, _ = opened
    role = node.user or args.role  # a credential file is its own user's, whatever --role says
    try:
        with node:
            reply = node.ask(key.format(service=args.service), request, ParamsReply, QUERY_TIMEOUT_S)
        if reply is None:
            print(f"racecar param: no answer from {args.service} within {QUERY_TIMEOUT_S:g} s: is it running, and "
                  f"may role {role!r} ask it?", file=sys.stderr)
            return REFUSED
        if not reply.ok:
            print(f"racecar param: {args.service} refused: {reply.message}", file=sys.stderr)
            return REFUSED
        print(json.dumps(pick(reply.params, names), indent=2))
    except UsageError as exc:
        print(f"racecar param: {exc}", file=sys.stderr)
        return BAD_USAGE
    except WireError as exc:
        print(f"racecar param: {exc}", file=sys.stderr)
        return REFUSED
    return 0


def cmd_get(args: argparse.Namespace) -> int:
    return _run(args, keys.PARAMS_GET, None, args.names)


def cmd_set(args: argparse.Namespace) -> int:
    try:
        values = assignments_to_values(args.assignments)
    except UsageError as exc:
        print(f"racecar param: {exc}", file=sys.stderr)
        return BAD_USAGE
    names = [a.partition("=")[0] for a in args.assignments]
    return _run(args, keys.PARAMS_SET, ParamsUpdate(values=values), names)
