"""One vocabulary of flags across the `racecar` commands: defaults shown in every --help, a port of 0
is any free port wherever a port is asked, tools take only tools' roles, one name for the view's
host and for a duration's unit."""
from __future__ import annotations

import argparse

import pytest

from racecar import cli
from runtime.access import SERVICES, TOOL_ROLES


def commands() -> dict[str, argparse.ArgumentParser]:
    """Every (sub)command's parser, by its full name (`racecar param get`)."""
    found: dict[str, argparse.ArgumentParser] = {}

    def walk(parser: argparse.ArgumentParser) -> None:
        found[parser.prog] = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for child in action.choices.values():
                    walk(child)
    walk(cli.build_parser())
    return found


COMMANDS = commands()
OPTIONS = [(name, action) for name, parser in COMMANDS.items() for action in parser._actions
           if action.option_strings and not isinstance(action, (argparse._HelpAction, argparse._StoreTrueAction))]


def test_every_command_is_found():
    assert {"racecar up", "racecar view", "racecar record", "racecar echo", "racecar keys", "racecar nodes",
            "racecar param get", "racecar scenario"} <= set(COMMANDS)


@pytest.mark.parametrize("name, action", OPTIONS, ids=[f"{n} {a.option_strings[-1]}" for n, a in OPTIONS])
def test_a_default_is_shown_in_the_help(name, action):
    if action.default in (None, argparse.SUPPRESS, [], (), "") or action.help == argparse.SUPPRESS:
        return
    assert "default" in (action.help or ""), f"{name} {action.option_strings}: {action.help!r}"


def test_a_port_of_0_is_any_free_port_everywhere():
    ports = [(name, action) for name, action in OPTIONS if action.dest.endswith("port")]
    assert {"racecar up", "racecar view"} <= {name for name, _ in ports}
    for name, action in ports:
        assert "0: any free port" in action.help, f"{name} {action.option_strings}: {action.help!r}"


def test_tools_offer_only_the_tools_roles():
    roles = [action for _, action in OPTIONS if action.dest == "role"]
    assert roles and all(tuple(action.choices) == TOOL_ROLES for action in roles)
    assert not set(TOOL_ROLES) & set(SERVICES)


def test_one_name_for_the_view_host_and_durations_in_one_unit():
    hosts = {name for name, action in OPTIONS if "--view-host" in action.option_strings}
    assert {"racecar up", "racecar view"} <= hosts
    assert not [name for name, action in OPTIONS if "--host" in action.option_strings]
    durations = {(name, action.option_strings[-1]): action.help for name, action in OPTIONS
                 if "duration" in action.dest}
    for (name, flag), helptext in durations.items():
        assert ("sim time" in helptext) == (flag == "--sim-duration"), (name, flag, helptext)
