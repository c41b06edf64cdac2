"""Cells of the Markdown tables the tools print."""
from __future__ import annotations


def cell(value: object, digits: int = 3) -> str:
    """A table cell: "-" for nothing, yes/no for a flag, a float to `digits` places."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)
