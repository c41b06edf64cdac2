"""The command line every benchmark shares."""
from __future__ import annotations

import argparse


def base_parser(module: str, doc: str | None) -> argparse.ArgumentParser:
    """`python -m benchmarks.<module>` with its docstring as help."""
    return argparse.ArgumentParser(prog=f"python -m benchmarks.{module}", description=doc,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def parser(module: str, doc: str | None, scans: int, scans_help: str) -> argparse.ArgumentParser:
    """`base_parser` with a `--scans N` option."""
    out = base_parser(module, doc)
    out.add_argument("--scans", type=int, default=scans, help=f"{scans_help} (default %(default)s)")
    return out
