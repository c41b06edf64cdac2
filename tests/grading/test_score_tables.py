"""docs/experiments/grading.md's three score tables, graded again (the whole suite three times: 2-6
minutes on 2 cores; `.venv/bin/python -m pytest tests/grading` after a change to a follower, the safety
controller or the suite; not in .ci/run, for its time): in lockstep each row is the same every time its
command runs, so the page's rows are what the commands print today."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.tutorial_runner import table_rows

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "experiments" / "grading.md"
TEMPLATE = ROOT / "racecar" / "grading" / "template"
TIMEOUT_S = 900.0  # the whole suite: 40 s here idle, 2 minutes loaded; a slower machine, several times that


def page_table(name: str) -> list[str]:
    text = PAGE.read_text()
    found = re.search(rf"<!-- grading: table {name} -->\n(.*?)\n\n", text, re.S)
    assert found, f"{PAGE.name} has no table {name}"
    return table_rows(found.group(1))


@pytest.mark.parametrize("name, args", [
    ("pursuit", ()),
    ("seed", ("--controller", "seed")),
    ("template", ("--follower-cmd", f"{sys.executable} follower.py")),
])
def test_the_page_s_score_table_is_what_its_command_prints(tmp_path, name, args):
    mine = tmp_path / "my_follower"
    shutil.copytree(TEMPLATE, mine, ignore=shutil.ignore_patterns("__pycache__"))
    result = subprocess.run([sys.executable, "-m", "racecar.cli", "grade", *args, "--log-dir", str(tmp_path / "logs")],
                            capture_output=True, text=True, timeout=TIMEOUT_S, cwd=mine)
    print(result.stdout, result.stderr[-3000:], sep="\n")
    assert result.returncode == 0, result.stderr
    expected = page_table(name)
    assert len(expected) == 9
    assert table_rows(result.stdout) == expected, f"update {PAGE.name}'s {name} table: its command prints another"
