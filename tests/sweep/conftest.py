"""The smoke spec's sweep on an embedded Ray, undisturbed: the figures every sweep test compares with
(run again, interrupted and resumed, a trial killed, on a cluster), made once per session."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def undisturbed(tmp_path_factory) -> tuple[Path, dict]:
    from tests.sweep.test_sweep import sweep

    out = tmp_path_factory.mktemp("undisturbed")
    return out, sweep(out)
