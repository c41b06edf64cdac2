"""Cells of the Markdown tables the tools print."""
from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from pathlib import Path


def cell(value: object, digits: int = 3) -> str:
    """A table cell: "-" for nothing, yes/no for a flag, a float to `digits` places."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def markdown_table(head: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A Markdown table: the header, its rule (one column per header cell) and the rows."""
    line = lambda cells: "| " + " | ".join(cells) + " |"  # noqa: E731
    return "\n".join([line(head), "|" + "---|" * len(head), *(line(r) for r in rows)])


def write_csv(rows: list, path: Path) -> None:
    """Dataclass rows as a CSV file, a column per field."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)


def clock_note(rows: Sequence) -> str:
    """Which clock made a table's rows (their `clock`), and what that means for reproducing them."""
    clocks = sorted({row.clock for row in rows if row.clock})
    if clocks == ["lockstep"]:
        return "\nClock: lockstep; each row is reproducible to the bit by its command.\n"
    return (f"\nClock: {' and '.join(clocks) or 'unknown'}; real-time rows depend on the machine's load "
            "and do not reproduce exactly.\n")
