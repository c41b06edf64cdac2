"""`racecar sweep --address` on a two-node Ray cluster built here: the head node in one network
namespace, a worker node in another (each started with `ray start`, one CPU each), the sweep's driver
beside the head. The smoke spec's two trials run one on each node, each the whole stack in lockstep
on its node's loopback, and give the figures the embedded Ray gives (tests/sweep/test_sweep.py):
the same trial keys, objectives and trajectory hashes. Every Ray process of the cluster is stopped."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.integration.netfaults import netns_available, second_host

pytest.importorskip("ray.tune", reason="the sweep extra: pip install -e '.[sweep]'")
pytestmark = pytest.mark.skipif(not netns_available(), reason="needs root and `ip netns` (a host per node)")

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "sweeps" / "smoke.yaml"
RAY = str(Path(sys.executable).with_name("ray"))
HEAD_PORT = 6379  # Ray's default: each node has a network namespace, so its ports of its own
START_TIMEOUT_S = 120.0
SWEEP_TIMEOUT_S = 600.0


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


def ray_start(host, address: str, temp_dir: Path, *args: str) -> None:
    done = subprocess.run(host.command(RAY, "start", f"--node-ip-address={address}", "--num-cpus=1",
                                       f"--temp-dir={temp_dir}", "--disable-usage-stats", *args),
                          capture_output=True, text=True, timeout=START_TIMEOUT_S)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]


def stop_cluster(temp_dirs: list[Path]) -> None:
    """Every process of this cluster's nodes (found by their temp directory; `ray stop` would stop every
    Ray on the machine, another test's too), then their directories."""
    for d in temp_dirs:
        subprocess.run(["pkill", "-TERM", "-f", str(d)], capture_output=True)
    for d in temp_dirs:
        if subprocess.run(["pgrep", "-f", str(d)], capture_output=True).returncode == 0:
            subprocess.run(["pkill", "-KILL", "-f", str(d)], capture_output=True)
        shutil.rmtree(d, ignore_errors=True)


def test_a_sweep_on_a_two_node_cluster_runs_a_trial_on_each_node_with_the_embedded_figures(tmp_path):
    pid = os.getpid()
    temp_dirs = [Path(f"/tmp/rc-ray-{pid}-{n}") for n in ("head", "worker")]  # short: a socket path's limit
    with second_host(0) as head, second_host(1) as worker, linked(head, worker) as (head_ip, worker_ip):
        try:
            ray_start(head, head_ip, temp_dirs[0], "--head", f"--port={HEAD_PORT}", "--include-dashboard=false")
            ray_start(worker, worker_ip, temp_dirs[1], f"--address={head_ip}:{HEAD_PORT}")
            done = subprocess.run(head.command(sys.executable, "-m", "racecar.cli", "sweep", str(SPEC), "--out",
                                               str(tmp_path / "out"), "--address", f"{head_ip}:{HEAD_PORT}",
                                               "--node-ip", head_ip, "--json"),
                                  capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S, cwd=ROOT)
            assert done.returncode == 0, done.stderr[-3000:]
            outcome = json.loads(done.stdout.strip().splitlines()[-1])
        finally:
            stop_cluster(temp_dirs)
    trials = outcome["trials"]
    print(f"\nnodes: {[t['node_ip'] for t in trials]}")
    assert sorted(t["node_ip"] for t in trials) == sorted([head_ip, worker_ip])  # one trial on each
    embedded = subprocess.run([sys.executable, "-m", "racecar.cli", "sweep", str(SPEC), "--out",
                               str(tmp_path / "embedded"), "--json"],
                              capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S, cwd=ROOT)
    assert embedded.returncode == 0, embedded.stderr[-3000:]
    here = json.loads(embedded.stdout.strip().splitlines()[-1])["trials"]

    def figures(rows: list[dict]) -> list[dict]:
        return [{k: v for k, v in r.items() if k != "node_ip"} for r in rows]

    assert figures(trials) == figures(here)
    for d in temp_dirs:
        assert subprocess.run(["pgrep", "-f", str(d)], capture_output=True).returncode != 0, d  # nothing left
