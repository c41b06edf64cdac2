"""The repository's contracts: committed JSON Schemas are current, docker-compose.yml runs commands
the project has (the documentation's key table: tests/unit/test_docs.py)."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import get_args

import pytest
import yaml

from racecar.security.credentials import CONTAINER_DIR, ZENOHD_FILE
from racecar.stack.launch import SERVICES, VIEW
from runtime import keys
from runtime.access import DICTIONARY_FILE, MONITOR
from runtime.params import CarParams, MuxParams, SafetyParams, WallFollowerParams, load
from schemas import DriveInput
from schemas.export import stale_files
from services.safety.policies import make_policy
from services.safety.policy import ThresholdSafety
from services.safety.predictive import PredictiveSafety
from services.wall_follower.controller import SeedPD
from services.wall_follower.followers import FOLLOWERS, make_follower
from services.wall_follower.pursuit import Pursuit

ROOT = Path(__file__).resolve().parents[2]


def test_committed_json_schemas_are_current():
    assert stale_files() == [], "run: python -m schemas.export"


def _compose_config(*files: str) -> dict:
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.skip("docker-compose is not installed (.ci/run installs Debian's docker-compose)")
    result = subprocess.run([exe, *(a for f in files for a in ("-f", str(ROOT / f))), "config"],
                            capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return yaml.safe_load(result.stdout)


@pytest.fixture(scope="module")
def compose() -> dict:
    return _compose_config("docker-compose.yml")


@pytest.fixture(scope="module")
def compose_offline() -> dict:
    return _compose_config("docker-compose.yml", "docker-compose.offline.yml")


def test_compose_runs_the_zenoh_router_image_and_every_service(compose):
    services = compose["services"]
    assert services["router"]["image"].startswith("eclipse/zenoh:")
    assert "tcp/0.0.0.0:7447" in services["router"]["command"]  # zenohd's default tcp/[::] needs IPv6
    assert set(services) == {"router", *SERVICES, VIEW}
    for name in (*SERVICES, VIEW):
        assert services[name]["environment"]["RACECAR_CONNECT"] == "tcp/router:7447"
        assert services[name]["build"]["context"]
        assert services[name]["restart"] == "unless-stopped"
    for name in SERVICES:
        assert services[name]["healthcheck"]["test"] == ["CMD", "python", "-m", "racecar.stack.healthcheck", name]
    # the sim, which moves the car, starts after what commands and stops it is healthy
    assert {name: dep["condition"] for name, dep in services["sim"]["depends_on"].items()} == \
        {"router": "service_started", **{name: "service_healthy" for name in SERVICES if name != "sim"}}


def _secret_files(compose: dict, service: dict) -> dict[str, str]:
    return {s["source"]: compose["secrets"][s["source"]]["file"] for s in service["secrets"]}


def test_compose_runs_authenticated_each_service_given_only_its_own_credential(compose):
    """Every service signs in with its role (RACECAR_CREDENTIALS, a secret of its own), the router
    enforces the roles from zenohd.json5."""
    services = compose["services"]
    assert services["router"]["command"][:2] == ["-c", f"{CONTAINER_DIR}/{ZENOHD_FILE}"]
    assert set(_secret_files(compose, services["router"])) == {ZENOHD_FILE, DICTIONARY_FILE}
    for name, role in (*((s, s) for s in SERVICES), (VIEW, MONITOR)):
        secrets = _secret_files(compose, services[name])
        assert list(secrets) == [f"{role}.json5"], name
        assert secrets[f"{role}.json5"].endswith(f"/credentials/{role}.json5")
        assert services[name]["environment"]["RACECAR_CREDENTIALS"] == f"{CONTAINER_DIR}/{role}.json5"
    assert services[VIEW]["environment"]["RACECAR_ROLE"] == MONITOR


def test_the_offline_file_swaps_in_the_projects_router(compose_offline):
    router = compose_offline["services"]["router"]
    assert router["image"] == compose_offline["services"]["sim"]["image"]
    assert router["command"][:3] == ["python", "-m", "racecar.stack.router"]
    assert "--credentials=/run/secrets" in router["command"]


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
    assert WallFollowerParams.controllers() == FOLLOWERS.names() == ("seed", "pursuit")
    followers = {name: type(make_follower(load(WallFollowerParams).model_copy(update={"controller": name}),
                                          load(CarParams)).inner) for name in WallFollowerParams.controllers()}
    assert followers == {"seed": SeedPD, "pursuit": Pursuit}
    policies = {name: type(make_policy(load(SafetyParams).model_copy(update={"controller": name}), load(CarParams),
                                       0.025))
                for name in SafetyParams.controllers()}
    assert policies == {"seed": ThresholdSafety, "predictive": PredictiveSafety}
