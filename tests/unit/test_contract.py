"""The repository's contracts: committed JSON Schemas are current, the README
documents every key, docker-compose.yml runs commands the project has."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import get_args

import pytest
import yaml

from racecar.launch import SERVICES
from runtime import keys
from runtime.keys import KEYS
from runtime.params import CarParams, MuxParams, SafetyParams, WallFollowerParams, load
from schemas import DriveInput
from schemas.export import stale_files
from services.safety.policies import make_policy
from services.safety.policy import ThresholdSafety
from services.safety.predictive import PredictiveSafety
from services.wall_follower.followers import FOLLOWERS

ROOT = Path(__file__).resolve().parents[2]


def test_committed_json_schemas_are_current():
    assert stale_files() == [], "run: python -m schemas.export"


def test_readme_key_table_lists_every_key_with_its_schema():
    readme = (ROOT / "README.md").read_text()
    for info in KEYS:
        row = next((line for line in readme.splitlines() if line.startswith(f"| `{info.key}`")), None)
        assert row is not None, f"README key table misses `{info.key}`"
        for model in (info.message, info.reply):
            if model is not None:
                assert model.__name__ in row, f"README row of {info.key} does not name {model.__name__}"


@pytest.fixture(scope="module")
def compose() -> dict:
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.skip("docker-compose is not installed (.ci/run installs Debian's docker-compose)")
    result = subprocess.run([exe, "-f", str(ROOT / "docker-compose.yml"), "config"], capture_output=True,
                            text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return yaml.safe_load(result.stdout)


def test_compose_runs_the_zenoh_router_image_and_every_service(compose):
    services = compose["services"]
    assert services["router"]["image"].startswith("eclipse/zenoh:")
    assert set(services) == {"router", *SERVICES}
    for name in SERVICES:
        assert services[name]["environment"]["RACECAR_CONNECT"] == "tcp/router:7447"
        assert services[name]["build"]["context"]


def test_compose_runs_authenticated(compose):
    """Every service signs in with its role (RACECAR_CREDENTIALS), the router enforces the roles."""
    services = compose["services"]
    assert services["router"]["command"] == ["-c", "/credentials/zenohd.json5"]
    for name in ("router", *SERVICES):
        mounts = [v if isinstance(v, str) else f"{v['source']}:{v['target']}{':ro' if v.get('read_only') else ''}"
                  for v in services[name]["volumes"]]  # docker-compose v1 renders the short form
        assert any(m.endswith(":/credentials:ro") for m in mounts), name
    for name in SERVICES:
        assert services[name]["environment"]["RACECAR_CREDENTIALS"] == "/credentials"


@pytest.mark.parametrize("name", SERVICES)
def test_compose_command_is_a_real_entry_point(compose, name):
    command = compose["services"][name]["command"]
    assert command[:3] == ["python", "-m", f"services.{name}"]
    result = subprocess.run([sys.executable, *command[1:], "--help"], capture_output=True, text=True,
                            timeout=60, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert "--connect" in result.stdout


def test_mux_inputs_listen_where_the_services_publish():
    inputs = {i.name: i.key for i in load(MuxParams).inputs}
    assert inputs == {"nav_0": keys.DRIVE_NAV, "safety": keys.DRIVE_SAFETY, "teleop": keys.DRIVE_TELEOP}
    assert set(inputs) == set(get_args(DriveInput))  # every sender the wire allows has an input


def test_every_controller_a_parameter_file_may_name_exists():
    assert set(FOLLOWERS) == set(get_args(WallFollowerParams.model_fields["controller"].annotation))
    policies = {name: type(make_policy(load(SafetyParams).model_copy(update={"controller": name}), load(CarParams),
                                       0.025))
                for name in get_args(SafetyParams.model_fields["controller"].annotation)}
    assert policies == {"seed": ThresholdSafety, "predictive": PredictiveSafety}
