"""`racecar sweep --address` on a two-node Ray cluster built here (racecar/sweep/local_cluster.py): the
head node in one network namespace, a worker node in another (each started with `ray start`, one CPU
each), the sweep's driver beside the head. The smoke spec's two trials run one on each node, each the
whole stack in lockstep on its node's loopback, and give the figures the embedded Ray gives: the same
trial keys, objectives and trajectory hashes. Then the worker node is lost mid-trial (every process of
it killed): its trial runs again on the head, the sweep completes with the same figures, and the lost
trial's stack is gone. Every Ray process of the cluster is stopped."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from racecar.stack.netns import netns_available
from tests.sweep.test_sweep import SPEC, alive, descendants, figures, wait_for

pytest.importorskip("ray.tune", reason="the sweep extra: pip install -e '.[sweep]'")
pytestmark = pytest.mark.skipif(not netns_available(), reason="needs root and `ip netns` (a host per node)")

ROOT = Path(__file__).resolve().parents[2]
SWEEP_TIMEOUT_S = 600.0
NODE_LOST_TIMEOUT_S = 180.0  # Ray's health checks declare a node dead within about 30 s


@pytest.fixture(scope="module")
def cluster():
    from racecar.sweep.local_cluster import local_cluster, node_running

    with local_cluster(workers=1) as built:
        yield built
    for node in built.nodes:
        assert not node_running(node), node.temp_dir  # nothing left


def on_cluster(cluster, out: Path) -> list[str]:
    return cluster.head.host.command(sys.executable, "-m", "racecar.cli", "sweep", str(SPEC), "--out", str(out),
                                     "--address", cluster.address, "--node-ip", cluster.head.ip, "--json")


def without_node(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "node_ip"} for r in rows]


def test_a_sweep_on_a_two_node_cluster_runs_a_trial_on_each_node_with_the_embedded_figures(cluster, undisturbed,
                                                                                           tmp_path):
    done = subprocess.run(on_cluster(cluster, tmp_path), capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    outcome = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"\nnodes: {[t['node_ip'] for t in outcome['trials']]}")
    assert sorted(t["node_ip"] for t in outcome["trials"]) == sorted(n.ip for n in cluster.nodes)  # one on each
    assert without_node(figures(outcome)) == without_node(figures(undisturbed[1]))


def netns_of(pid: int) -> str:
    return subprocess.run(["ip", "netns", "identify", str(pid)], capture_output=True, text=True).stdout.strip()


def test_a_worker_node_lost_mid_trial_leaves_a_retried_trial_a_completed_sweep_and_nothing_behind(cluster, undisturbed,
                                                                                                  tmp_path):
    from racecar.sweep.local_cluster import node_running, stop_node

    worker = cluster.workers[0]
    err = open(tmp_path / "stderr", "w+")
    driver = subprocess.Popen(on_cluster(cluster, tmp_path), stdout=subprocess.PIPE, stderr=err, cwd=ROOT, text=True)
    try:
        def trial_on_the_worker():  # its trial's process, once its stack runs there
            for pid in map(int, subprocess.run(["pgrep", "-f", "racecar.sweep.one_trial"], capture_output=True,
                                               text=True).stdout.split()):
                if netns_of(pid) == worker.host.name and len(descendants(pid)) >= 3:
                    return pid, descendants(pid)
            return None

        trial, stack = wait_for(trial_on_the_worker, SWEEP_TIMEOUT_S, "a trial's stack on the worker node")
        subprocess.run(["pkill", "-KILL", "-f", str(worker.temp_dir)], capture_output=True)  # the node is lost
        wait_for(lambda: not any(alive(p) for p in [trial, *stack]), NODE_LOST_TIMEOUT_S,
                 "the lost node's trial and its stack gone")
        stdout, _ = driver.communicate(timeout=SWEEP_TIMEOUT_S)
    finally:
        if driver.poll() is None:
            driver.send_signal(signal.SIGINT)
        driver.wait(timeout=SWEEP_TIMEOUT_S)
        stop_node(worker)
    assert driver.returncode == 0
    assert "runs again" in (tmp_path / "stderr").read_text()
    outcome = json.loads(stdout.strip().splitlines()[-1])
    assert outcome["errors"] == 0
    assert [t["node_ip"] for t in outcome["trials"]] == [cluster.head.ip] * 2  # the lost one, run again there
    assert without_node(figures(outcome)) == without_node(figures(undisturbed[1]))
    assert not node_running(worker) and os.path.exists(cluster.head.temp_dir)
