"""A Ray cluster of hosts on this machine, for the cluster test and the throughput benchmark: a head
node in one network namespace and worker nodes in others (racecar/stack/netns.py), each started with
`ray start` and a CPU count of its own, linked directly (nothing forwarded through this host). Every
process of the cluster is stopped when its block ends, found by its node's temp directory (`ray stop`
would stop every Ray on the machine, another's too)."""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from racecar.stack.netns import Host, linked, second_host

RAY = str(Path(sys.executable).with_name("ray"))
HEAD_PORT = 6379  # Ray's default: each node has a network namespace, so its ports of its own
START_TIMEOUT_S = 120.0


class ClusterError(RuntimeError):
    """`ray start` failed on a node; the message carries its output."""


@dataclass
class Node:
    host: Host  # its namespace
    ip: str  # its address on the cluster's link
    temp_dir: Path  # Ray's, short: a socket path's limit


@dataclass
class Cluster:
    head: Node
    workers: list[Node]

    @property
    def address(self) -> str:
        return f"{self.head.ip}:{HEAD_PORT}"

    @property
    def nodes(self) -> list[Node]:
        return [self.head, *self.workers]


def ray_start(node: Node, cpus: int, *args: str) -> None:
    done = subprocess.run(node.host.command(RAY, "start", f"--node-ip-address={node.ip}", f"--num-cpus={cpus}",
                                            f"--temp-dir={node.temp_dir}", "--disable-usage-stats", *args),
                          capture_output=True, text=True, timeout=START_TIMEOUT_S)
    if done.returncode != 0:
        raise ClusterError(f"ray start on {node.ip}: {done.stdout[-2000:]}{done.stderr[-2000:]}")


def stop_node(node: Node) -> None:
    """Every process of the node: SIGTERM, then SIGKILL to what is left."""
    subprocess.run(["pkill", "-TERM", "-f", str(node.temp_dir)], capture_output=True)
    if subprocess.run(["pgrep", "-f", str(node.temp_dir)], capture_output=True).returncode == 0:
        subprocess.run(["pkill", "-KILL", "-f", str(node.temp_dir)], capture_output=True)


def node_running(node: Node) -> bool:
    return subprocess.run(["pgrep", "-f", str(node.temp_dir)], capture_output=True).returncode == 0


@contextlib.contextmanager
def local_cluster(workers: int = 1, cpus_per_node: int = 1) -> Iterator[Cluster]:
    """A head and `workers` (0 or 1) worker nodes, `cpus_per_node` each; stopped and removed on exit."""
    if workers not in (0, 1):
        raise ValueError("a head and at most one worker: the link joins two namespaces")
    pid = os.getpid()
    with contextlib.ExitStack() as stack:
        hosts = [stack.enter_context(second_host(i)) for i in range(1 + workers)]
        if workers:
            ips = stack.enter_context(linked(hosts[0], hosts[1]))
        else:
            ips = (hosts[0].peer_ip,)
        nodes = [Node(h, ip, Path(f"/tmp/rc-ray-{pid}-{i}")) for i, (h, ip) in enumerate(zip(hosts, ips))]
        cluster = Cluster(nodes[0], nodes[1:])
        try:
            ray_start(cluster.head, cpus_per_node, "--head", f"--port={HEAD_PORT}", "--include-dashboard=false")
            for node in cluster.workers:
                ray_start(node, cpus_per_node, f"--address={cluster.address}")
            yield cluster
        finally:
            for node in cluster.nodes:
                stop_node(node)
            for node in cluster.nodes:
                shutil.rmtree(node.temp_dir, ignore_errors=True)
