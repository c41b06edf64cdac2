"""`racecar view`'s web page in a real browser: headless Chromium (Debian's
chromium and chromium-driver) driven by Selenium opens the page of a view
running against the live stack, sees the car's drawn position move, the status
panel show the wall follower's speed and the map drawn, saves a screenshot,
and shows the link down once the view is stopped with SIGINT (which it exits
0 on, promptly).

RACECAR_SCREENSHOT=docs/view.png refreshes the documentation's screenshot."""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from racecar.stack.launch import free_port, wait_for_port
from runtime.params import WallFollowerParams, load

webdriver = pytest.importorskip("selenium.webdriver", reason="selenium drives the browser (pip install selenium)")
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

CHROMIUM = "/usr/bin/chromium"  # Debian's `chromium` package
CHROMEDRIVER = "/usr/bin/chromedriver"  # Debian's `chromium-driver`; Selenium must not try to download one
WINDOW = "1400,1000"  # px: room for the map and the whole status panel in the screenshot
MAP = "builtin:loop"  # the demo's closed ring: the car drives on for as long as the test takes
VIEW_START_S = 30.0  # the view's process: imports, a Zenoh session, its server; generous on a loaded 2-core host
PAGE_S = 30.0  # the page's first data: the map asked of the sim, the WebSocket's first messages
MOVE_S = 30.0  # the car covers MOVE_M at 1 m/s in well under this
MOVE_M = 1.0  # the drawn car must move this far: several car lengths, not jitter
SPEED_TOLERANCE = 0.1  # m/s: the follower holds its velocity on the straights to within a few cm/s
EXIT_S = 10.0  # "promptly": the view's spin period, the map thread's ask and the servers' close are each seconds
DISCONNECTED_S = 10.0  # the page notices a closed WebSocket at once; this bounds a slow browser
FREE_GREY, WALL_GREY = 240, 16  # a canvas pixel at least / at most this in r, g and b: a free / an occupied cell
MIN_PIXELS = 500  # of each kind on the canvas: the map is drawn, not a stray pixel
SCREENSHOT_SIM_S = 22.0  # the documentation's screenshot: the car through the loop's first corner, its trail behind it

# Counts the canvas's free-cell (near white) and wall (near black) pixels.
COUNT_PIXELS_JS = """
const canvas = document.getElementById("map");
const data = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
let free = 0, wall = 0;
for (let i = 0; i < data.length; i += 4) {
  const lo = Math.min(data[i], data[i + 1], data[i + 2]), hi = Math.max(data[i], data[i + 1], data[i + 2]);
  if (lo >= arguments[0]) free += 1;
  if (hi <= arguments[1]) wall += 1;
}
return [free, wall];
"""


def _browser():
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 f"--window-size={WINDOW}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})  # the page's console, for its errors
    return webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)


def _car(driver) -> tuple[float, float] | None:
    canvas = driver.find_element("id", "map")
    x, y = canvas.get_attribute("data-car-x"), canvas.get_attribute("data-car-y")
    return (float(x), float(y)) if x and y else None


def _value(driver, element_id: str) -> str:
    return driver.find_element("id", element_id).get_attribute("data-value") or ""


def _connection(driver) -> str:
    return driver.find_element("id", "connection").get_attribute("data-state")


@pytest.mark.skipif(not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)),
                    reason=f"the browser test needs {CHROMIUM} and {CHROMEDRIVER} "
                           "(apt-get install chromium chromium-driver)")
def test_the_web_page_shows_the_car_driving_in_a_real_browser(stack_factory, tmp_path):
    velocity = load(WallFollowerParams).velocity
    port = free_port()
    log_path = tmp_path / "view.log"
    with stack_factory(args={"sim": [f"--map={MAP}"]}) as (stack, _mon), open(log_path, "w") as log:
        view = subprocess.Popen([sys.executable, "-m", "racecar.cli", "view", f"--connect={stack.spec.endpoint}",
                                 f"--web-port={port}", "--no-foxglove"],
                                stdout=log, stderr=subprocess.STDOUT)
        driver = None
        try:
            wait_for_port(f"tcp/127.0.0.1:{port}", VIEW_START_S, view)
            driver = _browser()
            driver.get(f"http://127.0.0.1:{port}/")
            WebDriverWait(driver, PAGE_S).until(lambda d: _connection(d) == "connected" and _car(d) is not None,
                                                "the page connected and drew the car")
            start = _car(driver)
            WebDriverWait(driver, MOVE_S).until(lambda d: math.dist(_car(d), start) > MOVE_M,
                                                f"the drawn car moving {MOVE_M} m from {start}")
            WebDriverWait(driver, MOVE_S).until(
                lambda d: _value(d, "speed") and abs(float(_value(d, "speed")) - velocity) < SPEED_TOLERANCE,
                f"the status panel showing the follower's {velocity} m/s")
            canvas = driver.find_element("id", "map")
            assert canvas.get_attribute("data-map") == MAP.removeprefix("builtin:")
            free, wall = driver.execute_script(COUNT_PIXELS_JS, FREE_GREY, WALL_GREY)
            assert free >= MIN_PIXELS and wall >= MIN_PIXELS, f"the map is not drawn: {free} free, {wall} wall pixels"
            assert int(canvas.get_attribute("data-scan-points")) > 0
            assert int(canvas.get_attribute("data-trail")) > 1
            # The mux's and safety's state as shown; eventually, as a loaded host may starve nav_0 for a moment.
            WebDriverWait(driver, PAGE_S).until(
                lambda d: d.find_element("id", "mux-input").text == "nav_0"
                and d.find_element("id", "safety-state").text == "clear", "the mux on nav_0, safety clear")
            assert "nav_0" in driver.find_element("id", "mux-ages").text
            assert "wall_follower" in driver.find_element("id", "nodes").text
            errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
            assert not errors, f"the page's console: {errors}"  # a script error, a refused load (CSP), a 404
            readme_shot = os.environ.get("RACECAR_SCREENSHOT")
            if readme_shot:
                WebDriverWait(driver, SCREENSHOT_SIM_S * 2).until(
                    lambda d: float(_value(d, "sim-time") or 0) >= SCREENSHOT_SIM_S, "the car through a corner")
            shot = tmp_path / "view.png"
            assert driver.save_screenshot(str(shot))
            if readme_shot:
                target = Path(readme_shot)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(shot, target)

            stopped_at = time.monotonic()
            view.send_signal(signal.SIGINT)
            code = view.wait(timeout=EXIT_S)
            took = time.monotonic() - stopped_at
            assert code == 0, log_path.read_text()
            print(f"\nthe view exited 0 {took:.2f} s after SIGINT")
            WebDriverWait(driver, DISCONNECTED_S).until(lambda d: _connection(d) == "disconnected",
                                                        "the page showing the view gone")
            assert "disconnected" in driver.find_element("id", "connection").text
        finally:
            if driver is not None:
                driver.quit()
            if view.poll() is None:
                view.kill()
                view.wait()
