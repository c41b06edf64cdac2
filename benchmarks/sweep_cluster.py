"""Sweep throughput on one Ray node against two: the same spec, trials per hour, and the ratio.

    python -m benchmarks.sweep_cluster [SPEC] [--cpus-per-node 1]      (root: the nodes are namespaces)

Builds a Ray cluster of hosts on this machine (racecar/sweep/local_cluster.py: each node a network
namespace started with `ray start` and the same CPU count), runs `racecar sweep SPEC --address` from
the head, first on the head alone (the baseline), then on the head and a worker node; prints each
run's trials, wall time and trials per hour, the two-node run's ratio to the baseline, and whether
the two gave the same figures (lockstep: they must). Two nodes on one machine share its cores: the
ratio here is what the second node's CPUs add on this machine, not a second machine's worth.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from benchmarks import cli
from racecar.sweep.local_cluster import local_cluster

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SPEC = ROOT / "sweeps" / "pursuit_lookahead.yaml"
SWEEP_TIMEOUT_S = 3600.0


def sweep_on(workers: int, cpus: int, spec: Path, out: Path) -> tuple[float, dict]:
    """Wall seconds and `racecar sweep --json`'s outcome on a cluster of a head and `workers` nodes."""
    with local_cluster(workers=workers, cpus_per_node=cpus) as cluster:
        started = time.monotonic()
        done = subprocess.run(cluster.head.host.command(sys.executable, "-m", "racecar.cli", "sweep", str(spec),
                                                        "--out", str(out), "--address", cluster.address,
                                                        "--node-ip", cluster.head.ip, "--json"),
                              capture_output=True, text=True, timeout=SWEEP_TIMEOUT_S, cwd=ROOT)
        wall = time.monotonic() - started
    if done.returncode != 0:
        raise SystemExit(f"sweep on {1 + workers} node(s) failed: {done.stderr[-2000:]}")
    return wall, json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = cli.base_parser("sweep_cluster", __doc__)
    parser.add_argument("spec", type=Path, nargs="?", default=DEFAULT_SPEC, help="a sweep spec")
    parser.add_argument("--cpus-per-node", type=int, default=1, help="each node's Ray CPUs (default %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("/tmp/sweep_cluster"), help="the sweeps' results")
    args = parser.parse_args(argv)
    figures, rates = [], []
    for workers in (0, 1):
        wall, outcome = sweep_on(workers, args.cpus_per_node, args.spec, args.out / f"nodes{1 + workers}")
        trials = len(outcome["trials"])
        rates.append(trials / wall * 3600.0)
        nodes = sorted({t["node_ip"] for t in outcome["trials"]})
        print(f"{1 + workers} node(s), {args.cpus_per_node} CPU each: {trials} trials ({outcome['errors']} failed) "
              f"in {wall:.0f} s = {rates[-1]:.0f} trials/h, run on {', '.join(nodes)}", flush=True)
        figures.append([{k: v for k, v in t.items() if k != "node_ip"} for t in outcome["trials"]])
    print(f"two nodes / one: {rates[1] / rates[0]:.2f}x the trials per hour; the same figures: "
          f"{'yes' if figures[0] == figures[1] else 'NO'}")
    return 0 if figures[0] == figures[1] else 1


if __name__ == "__main__":
    raise SystemExit(main())
