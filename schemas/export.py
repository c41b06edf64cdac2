"""Write the JSON Schema of every wire message into schemas/json/, and the
layout of each message sent as binary (`<Type>.layout.json`, schemas/wire.py).

    python -m schemas.export          # (re)write the files
    python -m schemas.export --check  # exit 1 if the committed files are stale
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from schemas.messages import MESSAGE_TYPES
from schemas.wire import scan_layout

SCHEMA_DIR = Path(__file__).parent / "json"


def rendered() -> dict[str, str]:
    """Every file of schemas/json/ by name: the JSON Schemas (`*.schema.json`) and binary layouts."""
    return {
        f"{model.__name__}.schema.json": json.dumps(model.model_json_schema(), indent=2, sort_keys=True) + "\n"
        for model in MESSAGE_TYPES
    } | {"LaserScan.layout.json": json.dumps(scan_layout(), indent=2) + "\n"}


def stale_files(directory: Path = SCHEMA_DIR) -> list[str]:
    """The names of the files in `directory` that `rendered()` would change, add or remove, sorted."""
    expected = rendered()
    stale = [name for name, text in expected.items()
             if not (directory / name).exists() or (directory / name).read_text() != text]
    extra = [p.name for p in directory.glob("*.json") if p.name not in expected]
    return sorted(stale + extra)


def main(argv: list[str] | None = None) -> int:
    """Write schemas/json/ afresh, or with --check only name the stale files; the exit status (1: stale)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only report stale files")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_files()
        for name in stale:
            print(f"stale: schemas/json/{name} (run python -m schemas.export)", file=sys.stderr)
        return 1 if stale else 0
    SCHEMA_DIR.mkdir(exist_ok=True)
    for old in SCHEMA_DIR.glob("*.json"):
        old.unlink()
    for name, text in rendered().items():
        (SCHEMA_DIR / name).write_text(text)
    print(f"wrote {len(rendered())} schemas and layouts to {SCHEMA_DIR}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
