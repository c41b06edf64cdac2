"""A terminal for the tests to type into: a tmux pane running a command (the
keyboard teleop), keys in, screen out."""
from __future__ import annotations

import shlex
import subprocess
import time
from typing import Callable

from racecar.evaluation.observer import Observer

TIMEOUT_S = 30.0


class Terminal:
    """A tmux pane running a command, as a person at a keyboard: keys in, screen out."""

    def __init__(self, name: str, command: list[str], socket: str | None = None,
                 prefix: list[str] | None = None, columns: int = 220) -> None:
        """`socket`: the tmux server's (default one of the terminal's own, so closing it kills no
        other test's; its own also lets the pane run where `prefix`, e.g. `ip netns exec NS`,
        starts that server); `columns`: the pane's width."""
        self.name = name
        self.tmux = [*(prefix or []), "tmux", "-L", socket or f"racecar-tests-{name}"]
        subprocess.run([*self.tmux, "new-session", "-d", "-s", name, "-x", str(columns), "-y", "20",
                        " ".join(shlex.quote(c) for c in command) + "; echo EXITED $?; sleep 60"], check=True)

    def keys(self, *keys: str) -> None:
        subprocess.run([*self.tmux, "send-keys", "-t", self.name, *keys], check=True)

    def screen(self) -> str:
        return subprocess.run([*self.tmux, "capture-pane", "-p", "-t", self.name], capture_output=True, text=True,
                              check=True).stdout

    def close(self) -> None:
        subprocess.run([*self.tmux, "kill-server"], capture_output=True)  # the server, and the pane with it


def hold(mon: Observer, term: Terminal, key: str, done: Callable[[], bool], what: str) -> float:
    """Press `key` on every ground-truth sample (a held key's auto-repeat, faster than the dead-man)
    until `done()`; the sim time of the last press."""
    deadline = time.monotonic() + TIMEOUT_S
    while not done():
        assert time.monotonic() < deadline, f"timed out holding {key!r} for {what}"
        seen = len(mon.states)
        term.keys(key)
        mon.wait_for(lambda: len(mon.states) > seen + 2, TIMEOUT_S, "ground truth")
    return mon.states[-1].stamp
