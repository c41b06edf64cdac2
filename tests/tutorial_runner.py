"""docs/tutorial.md's commands, run as written (tests/integration/test_tutorial.py, and with the slow ones
tests/grading/test_tutorial_full.py), so the tutorial cannot rot.

The page marks its commands with an HTML comment before a fenced block (unseen on the site):

    <!-- tutorial: run -->          a ```bash block, run in order in one shell (a `cd` holds for what follows)
    <!-- tutorial: slow -->         the same, run only when the slow blocks are asked for
    <!-- tutorial: background -->   one command, started in the background (a second terminal) and stopped
                                    with SIGINT (Ctrl-C) once the rest has run; it must exit 0
    <!-- tutorial: output -->       a ```text block: every table row in it must be printed by the commands
                                    run since the output block before it

Everything runs in a fresh directory, with the virtual environment's bin first on PATH (what
`source .venv/bin/activate` does) and the page's port for a follower started by hand (TUTORIAL_PORT)
replaced by a free one."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "tutorial.md"
TUTORIAL_PORT = "7448"  # the page's port for `--follower external`: any free port will do, it says
MARKED = re.compile(r"<!-- tutorial: (run|slow|background|output) -->\n```(\w+)\n(.*?)```", re.S)
RUN, SLOW, BACKGROUND, OUTPUT = "run", "slow", "background", "output"


@dataclass(frozen=True)
class Block:
    kind: str
    text: str


def blocks(page: Path = PAGE) -> list[Block]:
    found = [Block(kind, text) for kind, _lang, text in MARKED.findall(page.read_text())]
    for block in found:
        if block.kind == BACKGROUND and len(block.text.strip().splitlines()) != 1:
            raise ValueError(f"{page.name}: a background block is one command: {block.text!r}")
    return found


def script(chosen: list[Block], port: int) -> str:
    """One bash script of the blocks' commands, with a marker line before each block (`::: N`)."""
    lines = ["set -euo pipefail", "background=()",
             # Ctrl-C for each follower started in the background, once the rest has run; each must exit 0.
             "stop() { status=$?; for p in \"${background[@]}\"; do kill -INT \"$p\" 2>/dev/null || true; "
             "wait \"$p\" || { echo \"::: background $p exited $?\"; status=1; }; done; exit $status; }",
             "trap stop EXIT"]
    for i, block in enumerate(chosen):
        text = block.text.replace(TUTORIAL_PORT, str(port))
        lines.append(f"echo '::: {i}'")
        if block.kind == BACKGROUND:
            # exec env: the command itself is the background job (its pid gets the SIGINT), assignments and all
            lines.append(f"( exec env {text.strip()} ) > background_{i}.log 2>&1 & background+=($!)")
        elif block.kind != OUTPUT:
            lines.append(text)
    return "\n".join(lines) + "\n"


def run(workdir: Path, port: int, slow: bool, timeout_s: float) -> tuple[subprocess.CompletedProcess, list[Block]]:
    """Run the page's commands (the slow ones too, if `slow`) in `workdir`; the result and the blocks run."""
    chosen = [b for b in blocks() if b.kind != SLOW or slow]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("RACECAR_CONNECT", None)  # as on a fresh terminal
    result = subprocess.run(["bash", "-c", script(chosen, port)], cwd=workdir, env=env, capture_output=True,
                            text=True, timeout=timeout_s)
    return result, chosen


def table_rows(text: str) -> list[str]:
    """The rows of the Markdown tables in `text` (not their heads nor rules)."""
    rows = [line.strip() for line in text.splitlines() if line.startswith("| ")]
    return [r for r in rows if not r.startswith("| case ") and not r.startswith("|---")]


def expected_outputs(chosen: list[Block], stdout: str) -> list[tuple[list[str], str]]:
    """For each output block: its table rows, and what the commands since the one before printed."""
    sections = re.split(r"^::: (\d+)$", stdout, flags=re.M)
    printed = {int(sections[i]): sections[i + 1] for i in range(1, len(sections) - 1, 2)}
    pairs, since = [], []
    for i, block in enumerate(chosen):
        if block.kind == OUTPUT:
            pairs.append((table_rows(block.text), "".join(since)))
            since = []
        else:
            since.append(printed.get(i, ""))
    return pairs
