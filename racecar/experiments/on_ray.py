"""The buildings experiment's rows as Ray tasks, on this machine's cores or a cluster's: each row the
same run as without Ray (lockstep: the same figures), in a child process that dies with its Ray worker
(racecar/stack/child.py), retried on another node if its node is lost; the rows in the jobs' order."""
from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

from racecar.evaluation.ray_cluster import connected
from racecar.evaluation.runner import Clocking, RunFailed
from racecar.experiments.buildings import Job, Row, Trace
from racecar.stack.child import ChildFailed, run_module

CPUS_PER_ROW = 1.0  # a lockstep stack keeps about one core busy (its processes take turns)
NODE_RETRIES = 2  # a row whose node was lost runs again elsewhere; a row that failed on its own does not


def run_row(job: dict, clocking: dict, log_dir: str, car_params: str, follower_params: str) -> dict:
    """In a Ray worker: the row in a child process; its {"row", "trace"}."""
    line = run_module("racecar.experiments.buildings_row",
                      [json.dumps(job), json.dumps(clocking), log_dir, car_params, follower_params],
                      Path(log_dir) / "row.log")
    return json.loads(line)


def run_rows(jobs: list[Job], clocking: Clocking, out: Path | None, car_params: Path | None,
             follower_params: Path | None, address: str | None, progress: bool = True,
             node_ip: str | None = None) -> list[tuple[Row, Trace]]:
    """Every job as a Ray task; RunFailed naming the first that failed. Logs under out/logs on the node
    that ran the row (a temporary directory there without --out); parameter files by the same path on
    every node."""
    import ray

    logs = out / "logs" if out else Path(tempfile.gettempdir()) / "racecar-buildings"
    with connected(address, node_ip):
        task = ray.remote(num_cpus=CPUS_PER_ROW, max_retries=NODE_RETRIES, retry_exceptions=False)(run_row)
        refs = [task.remote(dataclasses.asdict(job), dataclasses.asdict(clocking),
                            str((logs / f"{job.map}_{job.index}_{job.controller}_{job.velocity:g}").resolve()),
                            str(car_params.resolve()) if car_params else "",
                            str(follower_params.resolve()) if follower_params else "") for job in jobs]
        started, pending = time.monotonic(), list(refs)
        while pending:
            _, pending = ray.wait(pending, num_returns=1)
            if progress:
                print(f"buildings: {len(refs) - len(pending)}/{len(refs)} runs in {time.monotonic() - started:.0f} s "
                      f"(Ray)", file=sys.stderr, flush=True)
        try:
            done = ray.get(refs)
        except (ray.exceptions.RayTaskError, ChildFailed) as exc:
            raise RunFailed(f"a row failed on Ray: {str(exc).strip().splitlines()[-1]}") from None
    return [(Row(**d["row"]), [tuple(p) for p in d["trace"]]) for d in done]
