"""docs/tutorial.md's commands, run as written in a fresh directory (tests/tutorial_runner.py): a follower
made by `racecar new follower`, its unit test, graded through real processes in lockstep, started by hand
and graded, and the JavaScript follower graded to the same rows. What the page shows them printing, they
print. The two slow commands (the whole suite) are tests/grading/test_tutorial_full.py's."""
from __future__ import annotations

import shutil

import pytest

from racecar.stack.launch import free_port
from tests import tutorial_runner

TIMEOUT_S = 600.0  # three grades of one or two cases, 20-40 s each here; a loaded machine, several times that


def run_tutorial(tmp_path, slow: bool) -> None:
    result, chosen = tutorial_runner.run(tmp_path, free_port(), slow, TIMEOUT_S)
    print(result.stdout[-6000:], result.stderr[-3000:], sep="\n")
    for log in sorted(tmp_path.rglob("background_*.log")):
        print(f"--- {log.name}\n{log.read_text()[-2000:]}")
    assert result.returncode == 0, "a command of docs/tutorial.md failed (the output above: ::: N is block N)"
    outputs = tutorial_runner.expected_outputs(chosen, result.stdout)
    assert outputs, "docs/tutorial.md shows no output to check"
    for rows, printed in outputs:
        assert rows, "an output block with no table rows"
        missing = [row for row in rows if row not in tutorial_runner.table_rows(printed)]
        assert not missing, f"docs/tutorial.md shows rows its commands no longer print (update the page): {missing}"
    assert (tmp_path / "my_follower" / "follower.py").is_file() and (tmp_path / "js_follower" / "bridge.py").is_file()


@pytest.mark.skipif(shutil.which("node") is None, reason="the tutorial's last part needs Node.js (node)")
def test_the_tutorial_s_commands_work_as_written(tmp_path):
    run_tutorial(tmp_path, slow=False)


def test_the_tutorial_marks_its_commands():
    kinds = [block.kind for block in tutorial_runner.blocks()]
    assert kinds.count("run") >= 4 and "background" in kinds and "slow" in kinds and kinds.count("output") >= 2
