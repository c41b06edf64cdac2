"""A fleet on several hosts: each car's stack on a host of its own (a network namespace) with its own
router, linked to the base station's router through a TCP fault proxy; the sim and the base station's
tools at the base. Every process signs in with the fleet's credentials, each car's router may carry
only its car's keys. Cutting one car's link stops that car (the sim's watchdog: its commands stop
coming) and leaves the other driving; healed, the car drives on. Judged on the sim's ground truth at
the base station. Real time: the lockstep clock would wait for the cut car."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from racecar.credentials import init
from racecar.fleet_runner import RunningFleet, fleet_stacks
from racecar.fleet_scenario import load_fleet
from racecar.launch import Stack, free_port
from racecar.monitor import Monitor
from racecar.runner import Clocking
from runtime.access import OPERATOR
from runtime.bus import BusConfig
from tests.integration.netfaults import FaultProxy, netns_available, second_host

pytestmark = pytest.mark.skipif(not netns_available(), reason="needs root and `ip netns` (a host per car)")

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 60.0  # each car's processes start as interpreters of their own in its namespace
DRIVING, REST = 0.5, 0.05  # m/s


def test_each_car_on_its_own_host_and_router_a_cut_link_stops_that_car_only(tmp_path):
    credentials = tmp_path / "credentials"
    init(credentials, cars=("car1", "car2"))
    loaded = load_fleet(ROOT / "scenarios" / "fleet_loop_catch_up.yaml")
    stacks = fleet_stacks(loaded, Clocking(lockstep=False), tmp_path / "logs", end=False,
                          credentials=str(credentials))
    base = stacks[0]
    with second_host(0) as host1, second_host(1) as host2:
        proxies, hosted = {}, [base]
        for stack, host in zip(stacks[1:], (host1, host2)):
            car = stack.spec.namespace
            proxies[car] = FaultProxy((host.local_ip, free_port()), ("127.0.0.1", base.spec.port)).start()
            hosted.append(Stack(dataclasses.replace(
                stack.spec, start_router=True, listen=f"tcp/{host.peer_ip}:{free_port()}",
                uplink=f"tcp/{proxies[car].listen[0]}:{proxies[car].listen[1]}", prefix=tuple(host.command()))))
        fleet = RunningFleet(loaded, hosted, "test")
        watching: list[Monitor] = []
        try:
            fleet.start()  # each car's monitor through its own router: the link carries the sim's keys
            at_base = {car: Monitor(BusConfig(connect=(base.spec.endpoint,), namespace=car,
                                              credentials=str(credentials), role=OPERATOR), name="base_station")
                       for car in ("car1", "car2")}
            watching += at_base.values()

            def speed(car: str) -> float:
                state = at_base[car].latest_state()
                return state.speed if state is not None else 0.0

            for car in ("car1", "car2"):
                at_base[car].wait_for(lambda c=car: speed(c) > DRIVING, TIMEOUT_S, f"{car} driving")
            proxies["car1"].partition()
            at_base["car1"].wait_for(lambda: speed("car1") < REST, TIMEOUT_S, "car1 at rest, its link cut")
            stopped_at = at_base["car1"].latest_state().stamp
            at_base["car2"].wait_for(lambda: at_base["car2"].latest_state().stamp > stopped_at + 1.0, TIMEOUT_S,
                                     "a second more of car2")
            # The other car drives on: waited for, since on a loaded machine its own safety may have stopped it
            # for a moment for want of scans (real time: the fail-safe stale-scan stop), while car1 stays at rest.
            at_base["car2"].wait_for(lambda: speed("car2") > DRIVING, TIMEOUT_S, "car2 driving on")
            assert speed("car1") < REST and at_base["car1"].latest_state().watchdog  # stopped by its watchdog
            proxies["car1"].heal()
            at_base["car1"].wait_for(lambda: speed("car1") > DRIVING, TIMEOUT_S, "car1 driving again, healed")
        finally:
            for m in watching:
                m.close()
            unclean = fleet.stop()
            for proxy in proxies.values():
                proxy.stop()
        assert unclean == {}
