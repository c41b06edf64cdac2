"""Hosts on one machine: network namespaces joined by veth pairs (needs root and `ip netns`), for the
tests and benchmarks that need separate machines (an operator's, several cars', a Ray cluster's nodes).
Each is removed when its block ends."""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from dataclasses import dataclass


def netns_available() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None and subprocess.run(
        ["ip", "netns", "list"], capture_output=True).returncode == 0


@dataclass
class Host:
    """The operator's machine: namespace `name`, reached at `peer_ip`; this host is `local_ip` from it."""

    name: str
    local_ip: str
    peer_ip: str

    def command(self, *argv: str) -> list[str]:
        return ["ip", "netns", "exec", self.name, *argv]


@contextlib.contextmanager
def second_host(index: int = 0):
    """A namespace with a veth pair to this one (10.21X.N.1 here, .2 there), removed on exit; `index`
    tells several apart (one per car of a fleet)."""
    n, pid = os.getpid() % 250 + 1, os.getpid()
    name, here, there = f"rc-op{index}-{pid}", f"rv{index}{pid}a"[-15:], f"rv{index}{pid}b"[-15:]
    host = Host(name, f"10.{213 + index}.{n}.1", f"10.{213 + index}.{n}.2")

    def ip(*argv: str) -> None:
        subprocess.run(["ip", *argv], check=True, capture_output=True)

    ip("netns", "add", name)
    try:
        ip("link", "add", here, "type", "veth", "peer", "name", there)
        ip("link", "set", there, "netns", name)
        ip("addr", "add", f"{host.local_ip}/24", "dev", here)
        ip("link", "set", here, "up")
        ip("netns", "exec", name, "ip", "addr", "add", f"{host.peer_ip}/24", "dev", there)
        ip("netns", "exec", name, "ip", "link", "set", there, "up")
        ip("netns", "exec", name, "ip", "link", "set", "lo", "up")
        yield host
    finally:
        subprocess.run(["ip", "link", "del", here], capture_output=True)  # takes its peer with it
        subprocess.run(["ip", "netns", "del", name], capture_output=True)


@contextlib.contextmanager
def linked(a, b):
    """A direct link between two namespaces (second_host): a veth pair, 10.215.N.1 in `a`, .2 in `b`; yields
    their addresses on it. Nothing is forwarded through this host (its firewall may drop what it forwards)."""
    n, pid = os.getpid() % 250 + 1, os.getpid()
    ends = (f"rl{pid}a"[-15:], f"rl{pid}b"[-15:])
    addresses = (f"10.215.{n}.1", f"10.215.{n}.2")

    def ip(*argv: str) -> None:
        subprocess.run(["ip", *argv], check=True, capture_output=True)

    ip("link", "add", ends[0], "type", "veth", "peer", "name", ends[1])
    try:
        for host, end, address in zip((a, b), ends, addresses):
            ip("link", "set", end, "netns", host.name)
            ip("-n", host.name, "addr", "add", f"{address}/24", "dev", end)
            ip("-n", host.name, "link", "set", end, "up")
        yield addresses
    finally:
        subprocess.run(["ip", "-n", a.name, "link", "del", ends[0]], capture_output=True)  # takes its peer
