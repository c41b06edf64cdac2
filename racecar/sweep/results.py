"""A sweep's results as people use them: the table of trials (CSV, and printed), the best parameter set
written as ready parameter files (`wall_follower.yaml`, `safety.yaml`: the packaged file with the
sweep's values set), and the best set's figures per run."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import yaml

from racecar.sweep.spec import SERVICES, LoadedSpec, apply, split
from racecar.sweep.tune_runner import OBJECTIVE
from racecar.tables import cell, markdown_table
from runtime.params import load

PER_RUN_COLUMNS = 4  # runs a table shows one by one; more are summed up per speed


def ranked(loaded: LoadedSpec, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows best first (ties: the smaller trial key, so the same rows give the same order)."""
    sign = 1.0 if loaded.spec.objective.mode == "min" else -1.0
    return sorted(rows, key=lambda r: (sign * r[OBJECTIVE], r["trial"]))


def best(loaded: LoadedSpec, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The best trial's row."""
    return ranked(loaded, rows)[0]


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k != "trial", ":" in k, k))
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def write_best(loaded: LoadedSpec, row: dict[str, Any], out_dir: Path) -> list[Path]:
    """The best set as parameter files in `out_dir`, one per service the sweep set, ready for `--params`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for service, overrides in split({n: row[n] for n in loaded.spec.parameters}).items():
        params = apply(service, load(SERVICES[service]), overrides)
        path = out_dir / f"{service}.yaml"
        header = f"# {service}.yaml with the best set of sweep {loaded.path.name} (trial {row['trial']}, " \
                 f"{loaded.spec.objective.metric} objective {row[OBJECTIVE]:g})\n"
        path.write_text(header + yaml.safe_dump(params.model_dump(), sort_keys=False))
        written.append(path)
    return written


def short(name: str) -> str:
    """A parameter's column: its own name, without the service and sections (wall_follower.pursuit.x: x)."""
    return name.rsplit(".", 1)[1]


def by_speed(runs: list[str]) -> dict[str, list[str]]:
    """Runs grouped by the speed in their tags (name@speed), in speed order."""
    groups: dict[str, list[str]] = {}
    for run in sorted(runs, key=lambda r: float(r.rpartition("@")[2]) if "@" in r else 0.0):
        groups.setdefault(run.rpartition("@")[2] if "@" in run else "", []).append(run)
    return groups


def table(loaded: LoadedSpec, rows: list[dict[str, Any]]) -> str:
    """The trials, best first, as Markdown: parameters, objective, and per run its error and events (with
    more runs than PER_RUN_COLUMNS, per speed: the runs' mean and worst error, then the events summed)."""
    names = list(loaded.spec.parameters)
    runs = sorted({k.split(":")[0] for r in rows for k in r if ":" in k})
    if len(runs) <= PER_RUN_COLUMNS:
        head = ["trial", *map(short, names), OBJECTIVE, *(f"{run} mean \\|e\\| / collided / stops" for run in runs)]
        body = []
        for r in ranked(loaded, rows):
            per_run = [f"{cell(r.get(f'{run}:mean_abs_error_m'), 4)} / {cell(r.get(f'{run}:collided'))} / "
                       f"{cell(r.get(f'{run}:safety_stops'))}" for run in runs]
            body.append([r["trial"], *(cell(r[n], 4) for n in names), cell(r[OBJECTIVE], 4), *per_run])
        return markdown_table(head, body)
    speeds = by_speed(runs)
    head = ["trial", *map(short, names), OBJECTIVE, *(f"at {v} m/s: mean / worst \\|e\\| (m)" for v in speeds),
            "collided", "stuck", "safety stops"]
    body = []
    for r in ranked(loaded, rows):
        cells = []
        for group in speeds.values():
            errors = [float(r[f"{run}:mean_abs_error_m"]) for run in group if r.get(f"{run}:mean_abs_error_m")
                      is not None]
            cells.append(f"{sum(errors) / len(errors):.4f} / {max(errors):.4f}" if errors else "-")
        events = [sum(bool(r.get(f"{run}:{what}")) for run in runs) for what in ("collided", "stuck")]
        stops = sum(int(r.get(f"{run}:safety_stops") or 0) for run in runs)
        body.append([r["trial"], *(cell(r[n], 4) for n in names), cell(r[OBJECTIVE], 4), *cells,
                     f"{events[0]} of {len(runs)}", f"{events[1]} of {len(runs)}", str(stops)])
    return markdown_table(head, body)
