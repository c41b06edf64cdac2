"""Operating the car from another machine over a bad link: the car's stack on
this host, the operator's tools in a second network namespace joined by a veth
pair, every byte between them through a TCP fault proxy (delay, loss,
partition). Judged on the sim's ground truth, on the car's side."""
from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys

import pytest

from racecar.security.credentials import init
from racecar.stack.launch import SERVICES, free_port
from runtime import keys
from runtime.params import CarParams, MuxParams, load
from schemas import FollowerParamsUpdate, ParamsReply, Pose2D
from tests.conftest import running_stack
from tests.integration.netfaults import MIN_RTO_S, FaultProxy, netns_available, second_host
from tests.integration.terminal import Terminal, hold

pytestmark = pytest.mark.skipif(not netns_available(), reason="needs root and `ip netns` (a second host)")

TIMEOUT_S = 30.0
DELAY_S, LOSS = 0.1, 0.1  # the link: 100 ms each way, 10 % of segments lost
START = Pose2D(x=2.0, y=1.0, yaw=0.0)  # the loop's start: 20 m of straight corridor ahead
REST = 0.01  # m/s


@pytest.fixture(scope="module")
def remote(tmp_path_factory):
    credentials = tmp_path_factory.mktemp("credentials")
    init(credentials, force=True)
    with second_host() as host, running_stack(tmp_path_factory.mktemp("logs"), args={"sim": ["--map=builtin:loop"]},
                                              credentials=str(credentials)) as (stack, mon):
        proxy = FaultProxy((host.local_ip, free_port()), ("127.0.0.1", stack.spec.port)).start()
        try:
            yield host, proxy, stack, mon, credentials
        finally:
            proxy.stop()


def racecar_there(host, proxy, credentials, role: str, *argv: str) -> list[str]:
    """The `racecar` command as the operator's machine runs it, through the link."""
    endpoint = f"tcp/{proxy.listen[0]}:{proxy.listen[1]}"
    return host.command(sys.executable, "-m", "racecar.cli", *argv, f"--connect={endpoint}",
                        f"--credentials={credentials / f'{role}.json5'}")


def monitor_lines(host, proxy, credentials, count: int) -> list[dict]:
    command = racecar_there(host, proxy, credentials, "monitor", "monitor", "--json", f"--count={count}")
    result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=os.getcwd())
    assert result.returncode == 0, result.stderr
    return [json.loads(line) for line in result.stdout.splitlines()]


def link_delay(lines: list[dict]) -> float:
    """The median age of the nodes' health reports on arrival at the monitor, s."""
    return statistics.median(n["link_delay_s"] for line in lines[len(lines) // 2:] for n in line["nodes"].values()
                             if n["link_delay_s"] is not None)


def test_the_monitor_works_from_the_other_host_and_shows_the_link_delay(remote):
    host, proxy, stack, mon, credentials = remote
    proxy.delay, proxy.loss = 0.0, 0.0
    clean = monitor_lines(host, proxy, credentials, 12)
    proxy.delay, proxy.loss = DELAY_S, LOSS
    try:
        slow = monitor_lines(host, proxy, credentials, 12)
    finally:
        proxy.delay, proxy.loss = 0.0, 0.0
    for lines in (clean, slow):
        last = lines[-1]
        assert last["sim_time"] is not None and last["sim_time"] > lines[0]["sim_time"]
        assert all(last["nodes"][name]["alive"] for name in SERVICES)
        assert last["mux_active"] == "nav_0" and abs(last["speed"] - 1.0) < 0.2
    added = link_delay(slow) - link_delay(clean)
    print(f"\nmonitor link delay: {link_delay(clean) * 1000:.0f} ms clean, {link_delay(slow) * 1000:.0f} ms with "
          f"{DELAY_S * 1000:.0f} ms delay and {LOSS:.0%} loss (added {added * 1000:.0f} ms; "
          f"{proxy.lost} segments lost)")
    assert DELAY_S <= added < DELAY_S + 3 * MIN_RTO_S  # the delay, plus a retransmission timeout or two


def teleop_there(host, proxy, credentials) -> Terminal:
    return Terminal(f"teleop-remote-{os.getpid()}", racecar_there(host, proxy, credentials, "operator", "teleop"),
                    socket=f"rc-op-{os.getpid()}", prefix=host.command())


NEEDS_TMUX = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (.ci/run installs it)")


@NEEDS_TMUX
def test_teleop_from_the_other_host_over_a_slow_lossy_link(remote):
    host, proxy, stack, mon, credentials = remote
    proxy.delay, proxy.loss = DELAY_S, LOSS
    term = teleop_there(host, proxy, credentials)
    try:
        mon.wait_for(lambda: "forwards nav_0" in term.screen() and "rtt " in term.screen(), TIMEOUT_S,
                     "teleop up on the other host")
        hold(mon, term, "Space", lambda: mon.states[-1].speed < 0.05 and mon.mux[-1].active == "teleop", "rest")
        mon.wait_for(lambda: mon.mux[-1].active == "nav_0" and mon.states[-1].speed > 0.5, TIMEOUT_S,
                     "navigation back once the keys stop")
        print(f"\nteleop over {DELAY_S * 1000:.0f} ms and {LOSS:.0%} loss: {term.screen().strip().splitlines()[-1]}")
        term.keys("q")
        mon.wait_for(lambda: "EXITED 0" in term.screen(), TIMEOUT_S, "teleop to quit cleanly")
    finally:
        term.close()
        proxy.delay, proxy.loss = 0.0, 0.0


@NEEDS_TMUX
def test_a_partition_mid_drive_brings_the_car_to_rest_and_the_backlog_is_not_executed(remote):
    host, proxy, stack, mon, credentials = remote
    assert mon.query(keys.FOLLOWER_PARAMS, FollowerParamsUpdate(velocity=0.0), ParamsReply).ok  # manual driving
    assert mon.sim_control(keys.SIM_RESET, START).ok
    term = teleop_there(host, proxy, credentials)
    try:
        mon.wait_for(lambda: "rtt " in term.screen() and "ms" in term.screen(), TIMEOUT_S, "teleop up")
        hold(mon, term, "Up", lambda: mon.states[-1].speed > 0.9 and mon.mux[-1].active == "teleop", "1 m/s")
        speed = mon.states[-1].speed
        stale_before = mon.health["mux"].counters.get("drive/teleop.stale", 0)
        proxy.partition()
        cut = mon.states[-1].stamp
        # The operator keeps the dead-man held (c: no change of command) through the outage.
        hold(mon, term, "c", lambda: mon.states[-1].stamp > cut + 1.5, "1.5 s of outage")
        rest = next(s.stamp for s in mon.states if s.stamp > cut and s.speed < REST)
        # Until the mux's timeout the car still obeys the last command, so it may speed up to it: it
        # brakes from the fastest it went.
        peak = max(s.speed for s in mon.states if cut <= s.stamp <= rest)
        car, timeout = load(CarParams), load(MuxParams).input("teleop").timeout
        bound = timeout + car.command_delay + car.braking_time(peak)
        print(f"\npartition at {speed:.2f} m/s (up to {peak:.2f}): at rest {rest - cut:.3f} s later "
              f"(bound {bound:.3f} s)")
        assert rest - cut <= bound + 0.05  # one scan and one mux tick of discretisation
        # The operator lets go; once teleop has stopped publishing (its dead-man ran out), the link heals
        # and delivers what was held up in it: commands from the outage, all older than the mux's timeout.
        mon.wait_for(lambda: "released: not publishing" in term.screen(), TIMEOUT_S, "the dead-man let go")
        released = mon.states[-1].stamp
        mon.wait_for(lambda: mon.states[-1].stamp > released + 2 * timeout, TIMEOUT_S, "the last command to age")
        healed = mon.states[-1].stamp
        proxy.heal()
        mon.wait_for(lambda: mon.health["mux"].counters.get("drive/teleop.stale", 0) > stale_before, TIMEOUT_S,
                     "the held-up commands to arrive and be refused")
        # The mux's health report can come over the healed link before the car's states since: judge the
        # car on a mux timeout's worth of them.
        refused_at = mon.states[-1].stamp
        mon.wait_for(lambda: mon.states[-1].stamp > max(refused_at, healed) + timeout, TIMEOUT_S,
                     "the car's states after the healing")
        after = [s for s in mon.states if s.stamp > healed]
        stale = mon.health["mux"].counters["drive/teleop.stale"] - stale_before
        print(f"after healing: {stale} held-up teleop commands refused as stale, max speed "
              f"{max(s.speed for s in after):.3f} m/s")
        assert all(s.speed < REST for s in after)
        assert not any(m.active == "teleop" for m in mon.mux if m.stamp > healed)
    finally:
        proxy.heal()
        term.close()
        mon.query(keys.FOLLOWER_PARAMS, FollowerParamsUpdate(velocity=1.0), ParamsReply)
