"""Only the car's own services and an authenticated operator may drive
(runtime/access.py): the stack runs authenticated with its roles enforced by
the router, and every intruder below is refused, judged on the sim's ground
truth (the car drives on as navigation commands)."""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import pytest

from racecar.evaluation.observer import Observer
from racecar.security.credentials import init
from runtime import keys
from runtime.access import MONITOR, OPERATOR
from runtime.bus import BusConfig, Node
from runtime.params import MuxParams, TeleopParams, WallFollowerParams, load
from runtime.session import SessionRefused
from schemas import DriveCommand, FollowerParamsUpdate, ParamsReply, Pose2D
from tests.conftest import running_stack
from tests.integration.terminal import Terminal, hold

TIMEOUT_S = 30.0
REFUSED_OPEN_S = 2.0  # how long an intruder keeps trying before its session is refused
NARROW = 80  # columns: the classic terminal's
PATIENT_OPEN_S = 20.0  # an open timeout that a refusal must not wait out
FOLLOWER_VELOCITY = load(WallFollowerParams).velocity  # m/s, what the secured stack drives at
SPEED_TOLERANCE = 0.02  # m/s: the motor reaches its target from below
ATTEMPT_SIM_S = 1.5  # sim seconds of intrusion: a stop obeyed would bring the car to rest in under 0.4 s
CRUISING = 0.5  # m/s: the car is still driving (navigation asks 1 m/s; an obeyed stop reaches 0)


@pytest.fixture(scope="module")
def secured(tmp_path_factory):
    credentials = tmp_path_factory.mktemp("credentials")
    init(credentials, force=True)
    with running_stack(tmp_path_factory.mktemp("logs"), args={"sim": ["--map=builtin:loop"]},
                       credentials=str(credentials)) as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].speed > 0.9, TIMEOUT_S, "the car at cruising speed")
        mon.node.subscribe(keys.DRIVE_OUT, DriveCommand, EXECUTED.append, depth=256)
        yield stack, mon, credentials


EXECUTED: list[DriveCommand] = []  # every command on the car's drive/out, as the operator sees it


def bus(stack, credentials: Path | None, role: str | None = None) -> BusConfig:
    return BusConfig(connect=(stack.spec.endpoint,), credentials=str(credentials) if credentials else None,
                     role=role, open_timeout_s=REFUSED_OPEN_S)


def intrude(mon: Observer, attempt: Callable[[float], None]) -> list:
    """Call `attempt(stamp)` for every ground-truth sample over ATTEMPT_SIM_S; the samples of the window."""
    first = len(mon.states)
    start = mon.states[-1].stamp
    seen = first
    while mon.states[-1].stamp < start + ATTEMPT_SIM_S:
        attempt(mon.states[-1].stamp)
        mon.wait_for(lambda: len(mon.states) > seen, TIMEOUT_S, "the next ground-truth sample")
        seen = len(mon.states)
    return mon.states[first:]


def stop(source: str) -> Callable[[float], DriveCommand]:
    return lambda stamp: DriveCommand(stamp=stamp, speed=0.0, steering_angle=0.34, source=source)


def assert_no_effect(mon: Observer, window: list) -> None:
    assert min(s.speed for s in window) > CRUISING, "the car obeyed an intruder"
    assert not any(s.collided for s in window)
    assert all(m.active == "nav_0" for m in mon.mux if m.stamp >= window[0].stamp)
    # Nothing but the mux's own output reached the car (an intruder's stop on drive/out would show its source).
    assert all(c.source == "nav_0" and c.speed > 0 for c in EXECUTED if c.stamp >= window[0].stamp)


def refused_at_once(config: BusConfig, reason: str) -> str:
    """A session the router refuses fails in well under the open timeout (no retrying a refusal),
    in one line with `reason` and no Rust source path."""
    started = time.monotonic()
    with pytest.raises(SessionRefused, match=reason) as refused:
        Node("intruder", dataclasses.replace(config, open_timeout_s=PATIENT_OPEN_S))
    assert time.monotonic() - started < PATIENT_OPEN_S / 2
    message = str(refused.value)
    assert ".rs" not in message and "\n" not in message
    return message


def test_without_credentials_no_session_opens(secured):
    stack, _, _ = secured
    refused_at_once(bus(stack, None), "refused the session: it requires credentials")


@pytest.mark.parametrize("user", [OPERATOR, "nobody"])
def test_a_wrong_password_is_refused(secured, tmp_path, user):
    stack, _, _ = secured
    forged = tmp_path / "forged.json5"
    forged.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": user, "password": "guess"}}}}))
    refused_at_once(bus(stack, forged), f"refused the session of user '{user}': a wrong password")


def test_a_tool_with_a_wrong_password_says_so_in_one_line(secured, tmp_path):
    stack, _, _ = secured
    forged = tmp_path / "operator.json5"
    forged.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": OPERATOR, "password": "guess"}}}}))
    started = time.monotonic()
    answer = racecar(stack, forged, "param", "get", "safety")
    assert answer.returncode == 1 and time.monotonic() - started < PATIENT_OPEN_S / 2
    assert answer.stderr.strip().splitlines() == [
        f"racecar param: the router at {stack.spec.endpoint} refused the session of user 'operator': a wrong "
        "password or a user it does not know (see --credentials), a tls/ router reached over tcp/, or not a Zenoh "
        "router"]


def test_a_tool_names_the_role_of_the_credential_it_used(secured):
    """`--credentials monitor.json5` is the monitor, whatever --role says."""
    stack, _, credentials = secured
    refused = racecar(stack, credentials / "monitor.json5", "param", "set", "safety", "seed.threshold=2.0")
    assert refused.returncode == 1 and "may role 'monitor' ask it?" in refused.stderr, refused.stderr


def test_the_monitor_role_cannot_drive_reset_or_set_parameters(secured):
    stack, mon, credentials = secured
    with Node("intruder", bus(stack, credentials, MONITOR)) as node:
        publishers = {key: node.publisher(key, DriveCommand) for key in (keys.DRIVE_TELEOP, keys.DRIVE_OUT)}
        window = intrude(mon, lambda stamp: [p.put(stop("teleop")(stamp)) for p in publishers.values()])
        for key, request, reply in ((keys.SIM_RESET, Pose2D(x=0.0, y=0.0, yaw=0.0), None),
                                    (keys.FOLLOWER_PARAMS, FollowerParamsUpdate(velocity=0.0), ParamsReply)):
            replies = list(node.session.get(node.key(key), payload=request.model_dump_json().encode(), timeout=1.0))
            assert not [r for r in replies if r.ok is not None], f"a monitor's query on {key} was answered"
    assert_no_effect(mon, window)
    assert mon.query(keys.FOLLOWER_PARAMS, None, ParamsReply).params["velocity"] == 1.0


@pytest.mark.parametrize("role, key, source", [("perception", keys.DRIVE_NAV, "nav_0"),
                                               ("perception", keys.DRIVE_OUT, "teleop"),
                                               ("wall_follower", keys.DRIVE_TELEOP, "teleop"),
                                               ("wall_follower", keys.DRIVE_SAFETY, "safety")])
def test_a_service_cannot_publish_another_services_key(secured, role, key, source):
    stack, mon, credentials = secured
    with Node("intruder", bus(stack, credentials, role)) as node:
        publisher = node.publisher(key, DriveCommand)
        window = intrude(mon, lambda stamp: publisher.put(stop(source)(stamp)))
    assert_no_effect(mon, window)


def test_the_operator_takes_over_and_hands_back_to_navigation(secured):
    _, mon, _ = secured  # the suite's monitor holds the operator's credential
    mon.drive_until("teleop", 0.0, 0.0, lambda: mon.states[-1].speed < 0.05 and mon.mux[-1].active == "teleop",
                    TIMEOUT_S, "the operator's stop obeyed")
    mon.wait_for(lambda: mon.mux[-1].active == "nav_0" and mon.states[-1].speed > CRUISING, TIMEOUT_S,
                 "navigation back in control once teleop goes quiet")


def racecar(stack, credentials: Path, *argv: str) -> subprocess.CompletedProcess:
    """The `racecar` command line, as a user on another terminal runs it."""
    return subprocess.run([sys.executable, "-m", "racecar.cli", *argv, f"--connect={stack.spec.endpoint}",
                           f"--credentials={credentials}"], capture_output=True, text=True, timeout=TIMEOUT_S)


def test_the_monitor_reads_parameters_but_cannot_set_them(secured):
    stack, _, credentials = secured
    read = racecar(stack, credentials, "param", "get", "safety", "seed.threshold", "controller", "--role=monitor")
    assert read.returncode == 0, read.stderr
    assert json.loads(read.stdout) == {"seed.threshold": 0.5, "controller": "predictive"}
    refused = racecar(stack, credentials, "param", "set", "safety", "seed.threshold=2.0", "--role=monitor")
    assert refused.returncode == 1 and "no answer from safety" in refused.stderr
    assert json.loads(racecar(stack, credentials, "param", "get", "safety", "seed.threshold").stdout) == {
        "seed.threshold": 0.5}


def test_the_operator_sets_parameters_and_bad_ones_change_nothing(secured):
    stack, mon, credentials = secured
    for argv, reason in ((("safety", "seed.threshold=-1"), "seed.threshold: Input should be greater than 0"),
                         (("safety", "controller=threshold"), "'threshold' is not a registered safety policy"),
                         (("wall_follower", "velocty=2"), "velocty: Extra inputs are not permitted"),
                         (("mux", "locks=[]"), "fixed at start"),
                         (("wall_follower", "velocity=99"), "velocity=99 m/s is above the car limit: a follower's "
                                                                    "speeds are 0..4 m/s (car max_speed)"),
                         (("wall_follower", "velocity=-1"), "velocity=-1 m/s is negative")):
        refused = racecar(stack, credentials, "param", "set", *argv)
        assert refused.returncode == 1 and reason in refused.stderr, refused.stderr
    # The car's ground truth over the next second: never past navigation's 1 m/s (it slows for corners),
    # never reversing, still driving.
    since = mon.states[-1]
    mon.wait_for(lambda: mon.states[-1].stamp > since.stamp + 1.0, TIMEOUT_S, "a second of ground truth")
    window = [s for s in mon.states if s.stamp > since.stamp]
    assert all(0.0 <= s.speed <= FOLLOWER_VELOCITY + SPEED_TOLERANCE for s in window), max(s.speed for s in window)
    assert window[-1].distance_driven - since.distance_driven > 0.3  # min_speed 0.5 m/s at worst
    assert racecar(stack, credentials, "param", "set", "mux", "crawl_speed=0.3").returncode == 0
    assert json.loads(racecar(stack, credentials, "param", "get", "mux", "crawl_speed").stdout) == {"crawl_speed": 0.3}
    changed = racecar(stack, credentials, "param", "set", "wall_follower", "velocity=1.5")
    assert changed.returncode == 0, changed.stderr
    try:
        mon.wait_for(lambda: mon.states[-1].speed > 1.4, TIMEOUT_S, "the car at the new velocity")
    finally:
        assert racecar(stack, credentials, "param", "set", "wall_follower", "velocity=1.0").returncode == 0


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (.ci/run installs it)")
def status_lines(term: Terminal) -> list[str]:
    return [line for line in term.screen().splitlines() if "mux forwards" in line]


def test_keyboard_teleop_drives_with_a_dead_man_and_hands_back(secured):
    """In an 80-column terminal: its status line is cut to the width (it wrapped at 120, a line more at
    every refresh) and says that letting go hands the car back to autonomy."""
    stack, mon, credentials = secured
    term = Terminal(f"teleop-{os.getpid()}", [sys.executable, "-m", "racecar.cli", "teleop",
                                              f"--connect={stack.spec.endpoint}", f"--credentials={credentials}"],
                    columns=NARROW)
    try:
        mon.wait_for(lambda: "released: not publishing" in term.screen() and "forwards nav_0" in term.screen(),
                     TIMEOUT_S, "teleop up, idle, showing the mux")
        assert "keys take over at +0.00 m/s" in term.screen()  # teleop's own speed, not navigation's
        # Holding space (stop): the car comes to rest under teleop, and the screen says so.
        hold(mon, term, "Space", lambda: mon.states[-1].speed < 0.05 and mon.mux[-1].active == "teleop", "rest")
        assert "DRIVING, let go: back to autonomy" in term.screen() and "forwards teleop: +0.00 m/s" in term.screen()
        assert len(status_lines(term)) == 1 and all(len(line) <= NARROW for line in term.screen().splitlines())
        # Let go: publishing stops; after the dead-man and the mux's timeout navigation drives again.
        released = mon.states[-1].stamp
        mon.wait_for(lambda: mon.mux[-1].active == "nav_0", TIMEOUT_S, "navigation back")
        handback = next(m.stamp for m in mon.mux if m.stamp > released and m.active == "nav_0")
        assert handback - released <= load(TeleopParams).deadman + load(MuxParams).input("teleop").timeout + 0.3
        mon.wait_for(lambda: "released: not publishing" in term.screen(), TIMEOUT_S, "the screen showing it")
        # Holding up: 0.25 m/s more a press, and the car follows the operator past navigation's 1 m/s.
        hold(mon, term, "Up", lambda: mon.states[-1].speed > 1.2 and mon.mux[-1].active == "teleop", "1.2 m/s")
        term.keys("q")
        mon.wait_for(lambda: "EXITED 0" in term.screen(), TIMEOUT_S, "teleop to quit cleanly")
        mon.wait_for(lambda: mon.mux[-1].active == "nav_0", TIMEOUT_S, "navigation back after quitting")
    finally:
        term.close()


def test_nodes_shows_the_role_each_service_authenticated_as(secured):
    stack, _, credentials = secured
    listed = racecar(stack, credentials, "nodes", "--window", "1.5", "--json", "--role=monitor")
    assert listed.returncode == 0, listed.stderr
    assert {row["node"]: row["role"] for row in json.loads(listed.stdout)} == \
        {name: name for name in ("sim", "perception", "wall_follower", "safety", "mux")}
