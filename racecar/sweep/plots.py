"""A sweep's plots: the objective against each parameter (and, for a two-parameter grid, the surface as
a heat map), and the error against speed of the best set beside today's defaults where a trial has them."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from racecar.sweep.spec import SERVICES, LoadedSpec, split
from racecar.sweep.tune_runner import OBJECTIVE
from runtime.params import load

SPEED_TAG = re.compile(r"^(?P<name>.+)@(?P<speed>[0-9.]+)$")  # a run's tag: name@speed (racecar/sweep/trial.py)
ERROR = "mean_abs_error_m"


def defaults_row(loaded: LoadedSpec, rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The trial whose parameters are today's packaged defaults, if the sweep ran it."""
    today = {}
    for service, overrides in split({n: None for n in loaded.spec.parameters}).items():
        base = load(SERVICES[service]).model_dump()
        for dotted in overrides:
            node = base
            for part in dotted.split("."):
                node = node[part]
            today[f"{service}.{dotted}"] = node
    return next((r for r in rows if all(r[n] == v for n, v in today.items())), None)


def error_by_speed(row: dict[str, Any]) -> dict[float, list[float]]:
    """Per speed, each run's mean |e| (runs without a figure left out)."""
    out: dict[float, list[float]] = {}
    for key, value in row.items():
        run, _, metric = key.partition(":")
        match = SPEED_TAG.match(run)
        if metric == ERROR and match and value is not None and math.isfinite(float(value)):
            out.setdefault(float(match["speed"]), []).append(float(value))
    return dict(sorted(out.items()))


def plot(loaded: LoadedSpec, rows: list[dict[str, Any]], best: dict[str, Any], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patches
    import matplotlib.pyplot as plt

    written = []
    names = list(loaded.spec.parameters)
    fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        ax.plot([r[name] for r in rows], [r[OBJECTIVE] for r in rows], "o", color="tab:blue", alpha=0.7,
                label="trials")
        ax.plot([best[name]], [best[OBJECTIVE]], "*", color="tab:red", markersize=14, label="best")
        ax.set_xlabel(name.split(".", 1)[1])
        ax.set_ylabel(f"objective ({loaded.spec.objective.metric})")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{loaded.name}: {len(rows)} trials")
    fig.tight_layout()
    written.append(out / "objective.png")
    fig.savefig(written[-1], dpi=100)
    plt.close(fig)

    dims = [loaded.spec.parameters[n] for n in names]
    if len(names) == 2 and all(d.values is not None for d in dims):
        xs, ys = (sorted(set(d.values)) for d in dims)
        grid = [[math.nan] * len(xs) for _ in ys]
        for r in (r for r in rows if r[names[0]] in xs and r[names[1]] in ys):
            grid[ys.index(r[names[1]])][xs.index(r[names[0]])] = r[OBJECTIVE]
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        image = ax.imshow(grid, origin="lower", cmap="viridis_r", aspect="auto")
        finite = [v for row in grid for v in row if math.isfinite(v)]
        middle = (min(finite) + max(finite)) / 2.0
        light = (lambda v: v < middle) if loaded.spec.objective.mode == "min" else (lambda v: v > middle)
        for j, row in enumerate(grid):
            for i, value in enumerate(row):
                if math.isfinite(value):  # dark text on the colour map's light end
                    ax.text(i, j, f"{value:.4f}", ha="center", va="center", fontsize=8,
                            color="black" if light(value) else "white")
        today = defaults_row(loaded, rows)
        if today is not None:
            corner = (xs.index(today[names[0]]) - 0.5, ys.index(today[names[1]]) - 0.5)
            ax.add_patch(matplotlib.patches.Rectangle(corner, 1, 1, fill=False, edgecolor="red", linewidth=2,
                                                      label="today's defaults"))
            ax.legend(loc="upper right", fontsize=7)
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        ax.set_xlabel(names[0].split(".", 1)[1])
        ax.set_ylabel(names[1].split(".", 1)[1])
        fig.colorbar(image, label="objective")
        ax.set_title("the surface (lower is better)" if loaded.spec.objective.mode == "min" else "the surface")
        fig.tight_layout()
        written.append(out / "surface.png")
        fig.savefig(written[-1], dpi=100)
        plt.close(fig)

    today = defaults_row(loaded, rows)
    lines = [("best set", best, "tab:red")] + ([("today's defaults", today, "tab:gray")] if today else [])
    if any(len(error_by_speed(r)) > 1 for _, r, _ in lines):
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for label, row, colour in lines:
            by_speed = error_by_speed(row)
            speeds = list(by_speed)
            ax.plot(speeds, [sum(v) / len(v) for v in by_speed.values()], "o-", color=colour,
                    label=f"{label} (trial {row['trial']}): mean of runs")
            ax.plot(speeds, [max(v) for v in by_speed.values()], "v:", color=colour, alpha=0.7, label="worst run")
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel("mean |e| (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        written.append(out / "error_vs_speed.png")
        fig.savefig(written[-1], dpi=100)
        plt.close(fig)
    return written
