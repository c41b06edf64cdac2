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


def table(loaded: LoadedSpec, rows: list[dict[str, Any]]) -> str:
    """The trials, best first, as Markdown: parameters, objective, and per run its error and events."""
    names = list(loaded.spec.parameters)
    runs = sorted({k.split(":")[0] for r in rows for k in r if ":" in k})
    head = ["trial", *names, OBJECTIVE, *(f"{run} mean \\|e\\| / collided / stops" for run in runs)]
    body = []
    for r in ranked(loaded, rows):
        per_run = [f"{cell(r.get(f'{run}:mean_abs_error_m'), 4)} / {cell(r.get(f'{run}:collided'))} / "
                   f"{cell(r.get(f'{run}:safety_stops'))}" for run in runs]
        body.append([r["trial"], *(cell(r[n], 4) for n in names), cell(r[OBJECTIVE], 4), *per_run])
    return markdown_table(head, body)
