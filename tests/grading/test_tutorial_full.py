"""docs/tutorial.md's commands, the slow ones too (the whole suite graded, a minute or two on 2 cores):
run on their own (`.venv/bin/python -m pytest tests/grading`; not in .ci/run, for its time), beside the
default run's tests/integration/test_tutorial.py, which runs the rest."""
from __future__ import annotations

import shutil

import pytest

from tests.integration.test_tutorial import run_tutorial


@pytest.mark.skipif(shutil.which("node") is None, reason="the tutorial's last part needs Node.js (node)")
def test_every_command_of_the_tutorial_works_as_written(tmp_path):
    run_tutorial(tmp_path, slow=True)
