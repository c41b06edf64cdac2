"""`racecar replay` feeds the views as the sim would: a short real run recorded with `racecar
record`, replayed on a bus without a sim, answers `sim/map` with the recorded map (on the
authenticated bus too, as the `replay` role) for as long as it runs and no longer, and publishes
the recorded ground truth; `racecar view`'s web page in headless Chromium draws the recorded map
with the car where the recording last had it and its scan.

RACECAR_REPLAY_SCREENSHOT=docs/images/replay_in_web_view.png refreshes the documentation's screenshot."""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from racecar.evaluation.observer import Observer
from racecar.recording import bags
from racecar.security.credentials import init
from racecar.stack.launch import ALIVE_TIMEOUT_S, Stack, StackSpec, free_port, wait_for_port
from runtime import keys
from schemas import OccupancyMap, decode
from tests.conftest import running_stack
from tests.integration.test_replay import StderrLines, recorded

pytest.importorskip("mcap")

MAP = "builtin:loop"  # the demo's ring
START = "19.0,1.0,0.0"  # x, y, yaw: on the loop's first straight, a few metres before its first corner
RECORD_S = 5.0  # sim seconds recorded from there: the car through the corner, a trail behind it
OTHER_MAP = "builtin:corridor"  # a live sim's, unlike the recorded
# What the web page draws, the pose, the scan (and the odometry beside it): no clock, which only the
# services hear; with it the replay would first wait for a subscriber to it (SUBSCRIBER_WAIT_S).
VIEWED_KEYS = (keys.SCAN, keys.ODOM, keys.SIM_STATE)
RUN_TIMEOUT_S = 60.0  # for RECORD_S of sim time on a loaded 2-core machine
SLOW_RATE = 0.25  # the map test's replay: it must outlast the checks made while it runs (then Ctrl-C)
REPLAY_START_S = 30.0  # the replay's process: imports, reading the file, a Zenoh session, asking for a sim
MAP_PROPAGATION_S = 10.0  # the queryable's declaration reaching the router, on a loaded machine
ASK_TIMEOUT_S = 1.0  # one query of sim/map: answered at once when anything answers
EXIT_S = 10.0  # the replay exits on SIGINT within its polling period and a session close
VIEW_START_S = 30.0  # the view's process: imports, a Zenoh session, its web server
PAGE_S = 30.0  # the page's map, car and scan: the view asks the map every 2 s until it is answered
POLL_S = 0.1  # between two asks of the bus while waiting for a condition (each ask is a query)
POSE_TOLERANCE_M = 1e-3  # the page's pose is rounded to 0.1 mm: the recorded one, not another


def recorded_states(path: Path):
    return [e.message for e in bags.messages(bags.inspect(path), [keys.SIM_STATE]) if e.message is not None]


def ask_map(monitor) -> OccupancyMap | None:
    return monitor.node.ask(keys.SIM_MAP, None, OccupancyMap, ASK_TIMEOUT_S)


def map_answers(monitor) -> list[OccupancyMap]:
    """Every reply to one query of sim/map (it ends once every queryable has answered)."""
    node = monitor.node
    return [decode(OccupancyMap, reply.ok.payload.to_bytes())
            for reply in node.session.get(node.key(keys.SIM_MAP), timeout=ASK_TIMEOUT_S) if reply.ok is not None]


def wait_for(condition, timeout_s: float, what: str):
    """`condition()`'s first truthy value, asked again until the deadline (each ask blocks on the bus)."""
    deadline = time.monotonic() + timeout_s
    pause = threading.Event()  # never set: a wait between asks that does not spin
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        pause.wait(POLL_S)  # polling the bus, with a deadline
    raise TimeoutError(f"no {what} within {timeout_s} s")


def start_replay(path: Path, endpoint: str, *extra: str) -> tuple[subprocess.Popen, StderrLines]:
    process = subprocess.Popen([sys.executable, "-m", "racecar.cli", "replay", str(path), f"--connect={endpoint}",
                                *extra], stderr=subprocess.PIPE)
    return process, StderrLines(process)


def stop(process: subprocess.Popen) -> int:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        return process.wait(EXIT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        raise


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """RECORD_S of the real stack driving the loop, recorded as a person would from before the sim
    starts (paused until the recorder listens)."""
    base = tmp_path_factory.mktemp("replay_views")
    out = base / "run.mcap"
    stack = Stack(StackSpec(args={"sim": ["--paused", f"--map={MAP}", f"--start={START}"]}, log_dir=base / "logs"))
    monitor = None
    try:
        stack.start()
        monitor = Observer(stack.spec.bus(), name="test_monitor")
        monitor.wait_alive(stack.spec.services, ALIVE_TIMEOUT_S)
        with recorded(out, stack.spec.endpoint):
            assert monitor.sim_control(keys.SIM_RESUME).ok
            monitor.wait_for(lambda: monitor.states and monitor.states[-1].stamp >= RECORD_S, RUN_TIMEOUT_S,
                             f"{RECORD_S} s of sim time")
    finally:
        if monitor is not None:
            monitor.close()
        codes = stack.stop()
    assert all(code == 0 for code in codes.values()), f"unclean exits {codes}; logs in {base / 'logs'}"
    return out


def test_a_replay_answers_sim_map_with_the_recorded_map_while_it_runs(recording, tmp_path):
    recorded_map = bags.first_map(bags.inspect(recording))
    assert recorded_map is not None and recorded_map.message is not None
    states = recorded_states(recording)
    credentials = tmp_path / "credentials"
    init(credentials)
    with running_stack(tmp_path / "logs", services=(), credentials=str(credentials)) as (stack, monitor):
        assert ask_map(monitor) is None  # no sim: nothing answers
        replay, lines = start_replay(recording, stack.spec.endpoint, f"--rate={SLOW_RATE}",
                                     f"--credentials={credentials}")
        try:
            lines.wait_for(f"answering {keys.SIM_MAP} with the recorded map", REPLAY_START_S)
            # Asked from another session, as the operator: the replay role may answer it.
            assert wait_for(lambda: ask_map(monitor), MAP_PROPAGATION_S, "map") == recorded_map.message
            # The ground truth goes out too, as recorded (the views draw the car from it).
            monitor.wait_for(lambda: monitor.states, REPLAY_START_S, "a replayed sim/state")
            assert monitor.states[0] in states
            assert replay.poll() is None, "the replay ended before the checks: slow it down"
        finally:
            code = stop(replay)
        assert code == 0, lines.text
        assert "stopped " in lines.text, lines.text  # Ctrl-C'd mid-way, not played to the end
        # Closed with the replay: nothing answers any more.
        wait_for(lambda: ask_map(monitor) is None, MAP_PROPAGATION_S, "end of the replay's map")


def test_a_replay_leaves_the_map_to_a_sim_on_the_bus(recording, tmp_path):
    recorded_map = bags.first_map(bags.inspect(recording)).message
    with running_stack(tmp_path / "logs", services=("sim",), args={"sim": [f"--map={OTHER_MAP}"]}) as (
            stack, monitor):
        replay, lines = start_replay(recording, stack.spec.endpoint, "--keys", keys.ODOM)  # nobody hears it
        try:
            lines.wait_for("leaves the map to it", REPLAY_START_S)
            answers = map_answers(monitor)
            assert len(answers) == 1 and answers[0] != recorded_map  # the sim's map alone
        finally:
            code = stop(replay)
        assert code == 0, lines.text


# ------------------------------------------------------------------------------------- the web view
webdriver = pytest.importorskip("selenium.webdriver", reason="selenium drives the browser (pip install selenium)")
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

from tests.integration.test_web_view import (  # noqa: E402 (after the skip)
    CHROMEDRIVER,
    CHROMIUM,
    COUNT_PIXELS_JS,
    FREE_GREY,
    MIN_PIXELS,
    WALL_GREY,
    _browser,
    _car,
    _connection,
)


def map_drawn(driver) -> bool:
    free, wall = driver.execute_script(COUNT_PIXELS_JS, FREE_GREY, WALL_GREY)
    return free >= MIN_PIXELS and wall >= MIN_PIXELS


def scan_points(driver) -> int:
    return int(driver.find_element("id", "map").get_attribute("data-scan-points") or 0)


@pytest.mark.skipif(not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)),
                    reason=f"the browser test needs {CHROMIUM} and {CHROMEDRIVER} "
                           "(apt-get install chromium chromium-driver)")
def test_the_web_view_draws_a_replay_on_its_recorded_map(recording, tmp_path):
    last = recorded_states(recording)[-1]
    port = free_port()
    log_path = tmp_path / "view.log"
    with running_stack(tmp_path / "logs", services=()) as (stack, _monitor), open(log_path, "w") as log:
        view = subprocess.Popen([sys.executable, "-m", "racecar.cli", "view", f"--connect={stack.spec.endpoint}",
                                 f"--web-port={port}", "--no-foxglove"], stdout=log, stderr=subprocess.STDOUT)
        driver = replay = None
        try:
            wait_for_port(f"tcp/127.0.0.1:{port}", VIEW_START_S, view)
            driver = _browser()
            driver.get(f"http://127.0.0.1:{port}/")
            WebDriverWait(driver, PAGE_S).until(lambda d: _connection(d) == "connected", "the page connected")
            replay, lines = start_replay(recording, stack.spec.endpoint, "--keys", *VIEWED_KEYS)
            WebDriverWait(driver, PAGE_S).until(lambda d: map_drawn(d) and _car(d) is not None and scan_points(d),
                                                "the recorded map, the car and its scan drawn")
            assert replay.wait(RUN_TIMEOUT_S) == 0, lines.text  # played to the end
            assert "replayed " in lines.text, lines.text
            # The page keeps the last of each: the car where the recording last had it, on the recorded map.
            WebDriverWait(driver, PAGE_S).until(
                lambda d: math.dist(_car(d), (last.x, last.y)) < POSE_TOLERANCE_M, f"the car at {last.x, last.y}")
            assert map_drawn(driver) and scan_points(driver) > 0
            assert int(driver.find_element("id", "map").get_attribute("data-trail")) > 1
            errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
            assert not errors, f"the page's console: {errors}"
            shot = tmp_path / "replay_in_web_view.png"
            assert driver.save_screenshot(str(shot))
            target = os.environ.get("RACECAR_REPLAY_SCREENSHOT")
            if target:
                Path(target).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(shot, target)
        finally:
            if driver is not None:
                driver.quit()
            if replay is not None:
                stop(replay)
            view.send_signal(signal.SIGINT)
            try:
                view.wait(EXIT_S)
            except subprocess.TimeoutExpired:
                view.kill()
                view.wait()
