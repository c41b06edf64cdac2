"""`docker compose up` for real: the stack built into an image, started by compose,
driven, crashed, swapped and stopped, judged from the host on the sim's ground
truth over the router's published port, authenticated as the monitor.

Where no registry is reachable (this machine), the image builds on a base made
from Debian packages (debootstrap) and wheels built on the host, and the router
is the project's own (docker-compose.offline.yml). A Docker daemon is started
if none runs (and stopped again); the base is built once and kept as an image.
Skipped, saying why, only where Docker cannot run at all. Run by .ci/run:

    .venv/bin/python -m pytest tests/compose -s
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from racecar.evaluation.observer import Observer
from racecar.stack.launch import SERVICES, VIEW, free_port, wait_for_port
from runtime.access import MONITOR
from runtime.bus import BusConfig
from tests.conftest import wait_until

ROOT = Path(__file__).resolve().parents[2]
BASE_IMAGE = "racecar-base:bookworm"  # Debian 12's python3 is 3.11, the host's: host wheels install
IMAGE = "racecar-zenoh:0.1.0"  # docker-compose.yml's
DEBIAN_MIRROR = "http://deb.debian.org/debian"
COMPOSE_FILES = ("docker-compose.yml", "docker-compose.offline.yml")
DAEMON_START_S = 60.0
BASE_BUILD_S = 600.0  # debootstrap took ~40 s here; a slow mirror gets more
IMAGE_BUILD_S = 900.0  # ~1.5 min on vfs here
IMAGE_REMOVE_S = 120.0  # docker rmi of a 1 GB image on vfs
HEALTHY_S = 240.0  # every container healthy (compose start_period is 90 s; the image carries numba's compiled kernels)
MOTION_S = 120.0
STOP_S = 30.0  # the car at rest after a crash: the mux's or the sim watchdog's stop, in wall s
RESTART_S = 120.0
DRIVE_ON_M = 3.0  # metres driven to count as "driving on"
DOWN_S = 60.0  # compose down: every container within its 10 s grace, and then some for vfs
DOCKER_POLL_S = 0.5  # each look is a docker CLI call
CRUISING_MPS = 0.5  # the follower drives at 1 m/s: above this it is driving
AT_REST_MPS = 0.05
CRASHED = "mux"  # the one crashed: with it gone nothing reaches the car, whose watchdog must stop it
SWAPPED = "wall_follower"


def run(*command: str, timeout: float, check: bool = True, env: dict | None = None) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                            env={**os.environ, **(env or {})})
    if check and result.returncode != 0:
        raise AssertionError(f"{' '.join(command)} exited {result.returncode}:\n{result.stdout}\n{result.stderr}")
    return result


def daemon_version() -> str | None:
    result = subprocess.run(["docker", "version", "-f", "{{.Server.Version}}"], capture_output=True, text=True,
                            timeout=30)
    return result.stdout.strip() if result.returncode == 0 else None


@pytest.fixture(scope="module")
def docker():
    """A Docker daemon, its version: the running one, or one started here (and stopped at the end)."""
    if shutil.which("docker") is None:
        pytest.skip("no docker client: .ci/run installs Debian's docker.io")
    if daemon_version():
        yield daemon_version()
        return
    if shutil.which("dockerd") is None or os.geteuid() != 0:
        pytest.skip("no Docker daemon running and none can be started here (needs dockerd and root)")
    log = open(tempfile.mktemp(prefix="dockerd-", suffix=".log"), "wb")
    # vfs: the only storage driver that needs no kernel support (no overlayfs inside this machine)
    daemon = subprocess.Popen(["dockerd", "--storage-driver=vfs"], stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    try:
        wait_until(lambda: daemon.poll() is not None or daemon_version(), DAEMON_START_S, "dockerd", DOCKER_POLL_S)
        if daemon.poll() is not None:
            pytest.skip(f"dockerd cannot run here (exit {daemon.returncode}; see {log.name})")
        yield f"{daemon_version()} (started here)"
    finally:
        daemon.send_signal(signal.SIGTERM)
        daemon.wait(DAEMON_START_S)
        log.close()


def image_exists(name: str) -> bool:
    return image_id(name) is not None


def image_id(name: str) -> str | None:
    inspected = subprocess.run(["docker", "image", "inspect", "-f", "{{.Id}}", name], capture_output=True, text=True,
                               timeout=30)
    return inspected.stdout.strip() if inspected.returncode == 0 else None


@pytest.fixture(scope="module")
def image(docker):
    """The stack's image, on the offline base (built once per machine), from wheels built now."""
    print(f"\nDocker daemon {docker}")
    timings = {}
    started = time.monotonic()
    if not image_exists(BASE_IMAGE):
        if shutil.which("debootstrap") is None:
            pytest.skip("no registry and no debootstrap to make a base image: apt-get install debootstrap")
        with tempfile.TemporaryDirectory(prefix="racecar-base-") as rootfs:
            run("debootstrap", "--variant=minbase", "--include=python3,python3-venv", "bookworm", rootfs,
                DEBIAN_MIRROR, timeout=BASE_BUILD_S)
            subprocess.run(f"tar -C {rootfs} -c . | docker import - {BASE_IMAGE}", shell=True, check=True,
                           capture_output=True, timeout=BASE_BUILD_S)
        timings["base image (debootstrap)"] = time.monotonic() - started
    wheels = ROOT / "docker" / "wheels"
    for stale in wheels.glob("racecar_zenoh-*.whl"):  # the project's own wheel is rebuilt from this tree
        stale.unlink()
    mark = time.monotonic()
    run(sys.executable, "-m", "pip", "wheel", "-q", ".[view]", "-w", str(wheels), timeout=IMAGE_BUILD_S)
    timings["wheels"] = time.monotonic() - mark
    mark = time.monotonic()
    replaced = image_id(IMAGE)
    run("docker", "build", "-q", "--build-arg", f"BASE={BASE_IMAGE}", "-t", IMAGE, ".", timeout=IMAGE_BUILD_S)
    timings["image build"] = time.monotonic() - mark
    if replaced is not None and replaced != image_id(IMAGE):
        # The image this build replaced, left untagged: on the vfs driver each keeps full copies of its
        # layers, so a test run's leftovers would fill the disk within a day of CI runs.
        run("docker", "rmi", replaced, timeout=IMAGE_REMOVE_S, check=False)
    yield timings


class Deployment:
    """One compose project on free host ports, its credentials in a temp dir."""

    def __init__(self, credentials: Path, files: tuple[str, ...] = COMPOSE_FILES, name: str = "") -> None:
        self.files = files
        self.project = f"racecar-ci-{os.getpid()}{name}"
        self.port = free_port()
        self.env = {"RACECAR_CREDENTIALS_DIR": str(credentials), "RACECAR_PORT": str(self.port),
                    "RACECAR_REST_PORT": str(free_port()), "RACECAR_FOXGLOVE_PORT": str(free_port()),
                    "RACECAR_WEB_PORT": str(free_port())}
        self.credentials = credentials
        self.timings: dict[str, float] = {}
        self.started = time.monotonic()

    def compose(self, *args: str, files: tuple[str, ...] | None = None, timeout: float = 300.0,
                check: bool = True) -> subprocess.CompletedProcess:
        flags = [a for f in (files or self.files) for a in ("-f", f)]
        return run("docker-compose", "-p", self.project, *flags, *args, timeout=timeout, check=check, env=self.env)

    def container(self, service: str) -> str:
        return self.compose("ps", "-q", service).stdout.strip()

    def inspect(self, service: str) -> dict:
        container = self.container(service)
        if not container:
            return {}
        result = run("docker", "inspect", container, timeout=30, check=False)
        return json.loads(result.stdout)[0] if result.returncode == 0 else {}

    def health(self, service: str) -> str | None:
        return (self.inspect(service).get("State", {}).get("Health") or {}).get("Status")

    def monitor(self) -> Observer:
        return Observer(BusConfig(connect=(f"tcp/127.0.0.1:{self.port}",), credentials=str(self.credentials),
                                 role=MONITOR), name="compose_test")


@pytest.fixture(scope="module")
def deployment(image, tmp_path_factory):
    credentials = tmp_path_factory.mktemp("credentials")
    run(sys.executable, "-m", "racecar.cli", "credentials", "init", str(credentials), "--force", timeout=60)
    deployment = Deployment(credentials)
    deployment.timings.update(image)
    try:
        deployment.started = time.monotonic()
        deployment.compose("up", "-d", "--no-build")
        deployment.timings["compose up -d"] = time.monotonic() - deployment.started
        yield deployment
    finally:
        down = deployment.compose("down", "--remove-orphans", "--timeout", "10", check=False)
        print("\ncompose timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in deployment.timings.items()))
        assert down.returncode == 0, down.stderr


@pytest.fixture(scope="module")
def monitor(deployment):
    wait_for_port(f"tcp/127.0.0.1:{deployment.port}", HEALTHY_S)
    mon = deployment.monitor()
    yield mon
    mon.close()


def distance(mon: Observer) -> float:
    state = mon.latest_state()
    return state.distance_driven if state is not None else 0.0


def drives_on(mon: Observer, metres: float, timeout_s: float, what: str) -> None:
    """The car covers `metres` more, collision-free."""
    start = distance(mon)
    mon.wait_for(lambda: distance(mon) >= start + metres, timeout_s, what)
    assert not any(s.collided for s in mon.states), "the car collided"


def test_every_service_comes_up_healthy_and_the_car_drives(deployment, monitor):
    for service in SERVICES:
        wait_until(lambda s=service: deployment.health(s) == "healthy", HEALTHY_S, f"{service} healthy", DOCKER_POLL_S)
    deployment.timings["up to healthy"] = time.monotonic() - deployment.started
    assert deployment.inspect(VIEW).get("State", {}).get("Running"), "the view container is not running"
    monitor.wait_for(lambda: monitor.states and monitor.states[-1].speed > 0.5, MOTION_S, "the car moving")
    deployment.timings["up to first motion"] = time.monotonic() - deployment.started
    drives_on(monitor, DRIVE_ON_M, MOTION_S, "the car driving")


def test_a_crashed_service_stops_the_car_and_its_restart_policy_brings_it_back(deployment, monitor):
    """SIGKILL of the container's process, from the host: a crash. (`docker kill` is not one:
    Docker counts it as a stop on purpose and leaves the container stopped.)"""
    monitor.wait_for(lambda: monitor.states[-1].speed > CRUISING_MPS, MOTION_S, "the car driving before the crash")
    before = deployment.inspect(CRASHED)
    os.kill(before["State"]["Pid"], signal.SIGKILL)
    crashed = time.monotonic()
    crash_stamp = monitor.states[-1].stamp
    at_rest = monitor.wait_for(lambda: next((s for s in monitor.states[-1:] if s.stamp > crash_stamp and
                                             abs(s.speed) < AT_REST_MPS), None),
                               STOP_S, f"the car at rest after {CRASHED} crashed")
    print(f"\n{CRASHED} crashed at sim time {crash_stamp:.2f} s; the car at rest at {at_rest.stamp:.2f} s")
    deployment.timings[f"{CRASHED} crash to car at rest"] = time.monotonic() - crashed
    wait_until(lambda: deployment.inspect(CRASHED).get("RestartCount", 0) > before["RestartCount"], RESTART_S,
               f"{CRASHED} restarted by its policy", DOCKER_POLL_S)
    wait_until(lambda: deployment.health(CRASHED) == "healthy", HEALTHY_S, f"{CRASHED} healthy again", DOCKER_POLL_S)
    drives_on(monitor, DRIVE_ON_M, MOTION_S, f"the car driving on after {CRASHED} came back")
    deployment.timings[f"{CRASHED} crash to driving on"] = time.monotonic() - crashed


def test_a_service_swapped_for_another_implementation_keeps_the_car_driving(deployment, monitor):
    """The wall follower replaced, alone, by one written against the JSON Schemas with nothing of
    the project imported (tests/compose/minimal_follower.py)."""
    old = deployment.container(SWAPPED)
    deployment.compose("up", "-d", "--no-deps", "--no-build", SWAPPED,
                       files=(*COMPOSE_FILES, "tests/compose/minimal_follower.yml"))
    new = deployment.container(SWAPPED)
    assert new and new != old, "compose did not replace the container"
    command = deployment.inspect(SWAPPED)["Config"]["Cmd"]
    assert command[-1].endswith("minimal_follower.py"), command
    wait_until(lambda: deployment.health(SWAPPED) == "healthy", HEALTHY_S, "the swapped follower healthy",
               DOCKER_POLL_S)
    others = {s: deployment.inspect(s)["State"]["StartedAt"] for s in SERVICES if s != SWAPPED}
    drives_on(monitor, 2 * DRIVE_ON_M, MOTION_S, "the car driving on the swapped follower")
    assert monitor.mux[-1].active == "nav_0", "the swapped follower is not what drives"
    assert {s: deployment.inspect(s)["State"]["StartedAt"] for s in others} == others, "other services restarted"


@pytest.mark.usefixtures("monitor")  # still connected while the router goes
def test_down_stops_every_container_cleanly_and_leaves_nothing(deployment):
    containers = {s: deployment.container(s) for s in (*SERVICES, VIEW, "router")}
    started = time.monotonic()
    deployment.compose("stop", "--timeout", "10", timeout=DOWN_S)
    deployment.timings["compose stop"] = time.monotonic() - started
    codes = {s: json.loads(run("docker", "inspect", c, timeout=30).stdout)[0]["State"]["ExitCode"]
             for s, c in containers.items()}
    assert codes == {s: 0 for s in containers}, f"exit codes on SIGTERM: {codes}"
    deployment.compose("down", "--remove-orphans", timeout=DOWN_S)
    left = run("docker", "ps", "-a", "-q", "--filter", f"label=com.docker.compose.project={deployment.project}",
               timeout=30).stdout.split()
    networks = run("docker", "network", "ls", "-q", "--filter", f"name={deployment.project}", timeout=30).stdout.split()
    assert left == [] and networks == [], f"left behind: containers {left}, networks {networks}"


FLEET_FILES = ("docker-compose.fleet.yml", "docker-compose.offline.yml")
FLEET_CARS = ("car1", "car2")
FLEET_SERVICES = ("sim", *(f"{car}_{s}" for car in FLEET_CARS for s in SERVICES if s != "sim"))


@pytest.mark.usefixtures("image")
def test_a_fleet_of_two_cars_drives_each_car_signed_in_with_only_its_own_credentials(tmp_path):
    """docker-compose.fleet.yml: the shared sim and each car's four services under its name, every
    container with only its own credential (a car's lets it act under its name only, runtime/access.py)."""
    credentials = tmp_path / "credentials-fleet"
    run(sys.executable, "-m", "racecar.cli", "credentials", "init", str(credentials), "--fleet", ",".join(FLEET_CARS),
        timeout=60)
    fleet = Deployment(credentials, FLEET_FILES, "-fleet")
    fleet.env["RACECAR_FLEET_CREDENTIALS_DIR"] = str(credentials)
    watching: list[Observer] = []
    try:
        fleet.compose("up", "-d", "--no-build")
        for service in FLEET_SERVICES:
            wait_until(lambda s=service: fleet.health(s) == "healthy", HEALTHY_S, f"{service} healthy", DOCKER_POLL_S)
        for service in FLEET_SERVICES[1:]:
            car, role = service.split("_", 1)
            mounts = {m["Source"] for m in fleet.inspect(service)["Mounts"]}
            assert mounts == {str(credentials / car / f"{role}.json5")}, (service, mounts)  # its own, no other
        wait_for_port(f"tcp/127.0.0.1:{fleet.port}", HEALTHY_S)
        for car in FLEET_CARS:  # the fleet's monitor, from the host: it reads every car
            mon = Observer(BusConfig(connect=(f"tcp/127.0.0.1:{fleet.port}",), namespace=car,
                                    credentials=str(credentials), role=MONITOR), name="compose_test")
            watching.append(mon)
            drives_on(mon, DRIVE_ON_M, MOTION_S, f"{car} driving")
    finally:
        for mon in watching:
            mon.close()
        down = fleet.compose("down", "--remove-orphans", "--timeout", "10", check=False)
    assert down.returncode == 0, down.stderr
    left = run("docker", "ps", "-a", "-q", "--filter", f"label=com.docker.compose.project={fleet.project}",
               timeout=30).stdout.split()
    assert left == [], f"left behind: {left}"
