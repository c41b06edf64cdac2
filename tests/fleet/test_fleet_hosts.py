"""A fleet on several hosts: four of them, three cars and a base station. Each car's stack runs on a
host of its own (a network namespace) with its own router, linked to the base station's router
through a TCP fault proxy; the sim and the base station's tools at the base. Every process signs in
with the fleet's credentials, each car's router may carry only its car's keys. The base station hears
every car's scans at its LiDAR's rate and its drive commands, made on the car's host; cutting one car's link stops
that car (the sim's watchdog: its commands stop coming) and leaves the others driving; healed, the car
drives on. Judged on the sim's ground truth at the base station. Real time: the lockstep clock would
wait for the cut car."""
from __future__ import annotations

import contextlib
import dataclasses
import time
from pathlib import Path

import pytest

from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import Clocking
from racecar.fleet.runner import RunningFleet, fleet_stacks
from racecar.fleet.scenario import load_fleet
from racecar.security.credentials import init
from racecar.stack.launch import Stack, free_port
from runtime import keys
from runtime.access import OPERATOR
from runtime.bus import BusConfig, Node
from runtime.params import CarParams, LidarParams, load
from schemas import decode
from tests.integration.netfaults import FaultProxy, netns_available, second_host

pytestmark = pytest.mark.skipif(not netns_available(), reason="needs root and `ip netns` (a host per car)")

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 60.0  # each car's processes start as interpreters of their own in its namespace
DRIVING, REST = 0.5, 0.05  # m/s
CARS = 3
RATE_WINDOW_S = 3.0  # drive commands counted at the base over this much wall time
SCAN_FRACTION = 0.95  # of the LiDAR's rate per sim second: every car's scans, heard at the base
# Each command answers a scan; a car's perception skips a scan it is late for (its inbox keeps the
# newest), as three cars' stacks in real time (17 processes) on this 2-core machine sometimes are.
ANSWERED = 0.8


def test_three_cars_on_hosts_of_their_own_the_base_hears_each_and_a_cut_link_stops_that_car_only(tmp_path):
    loaded = load_fleet(ROOT / "scenarios" / "fleet_loop_four.yaml").first(CARS)
    names = [c.name for c in loaded.cars]
    credentials = tmp_path / "credentials"
    init(credentials, cars=tuple(names))
    stacks = fleet_stacks(loaded, Clocking(lockstep=False), tmp_path / "logs", end=False,
                          credentials=str(credentials))
    base = stacks[0]
    with contextlib.ExitStack() as hosts:
        proxies, hosted = {}, [base]
        for i, stack in enumerate(stacks[1:]):
            host = hosts.enter_context(second_host(i))
            car = stack.spec.namespace
            proxies[car] = FaultProxy((host.local_ip, free_port()), ("127.0.0.1", base.spec.port)).start()
            hosted.append(Stack(dataclasses.replace(
                stack.spec, start_router=True, listen=f"tcp/{host.peer_ip}:{free_port()}",
                uplink=f"tcp/{proxies[car].listen[0]}:{proxies[car].listen[1]}", prefix=tuple(host.command()))))
        fleet = RunningFleet(loaded, hosted, "test")
        watching: list[Observer] = []
        probe = None
        try:
            fleet.start()  # each car's monitor through its own router: the link carries the sim's keys
            at_base = {car: Observer(BusConfig(connect=(base.spec.endpoint,), namespace=car,
                                              credentials=str(credentials), role=OPERATOR), name="base_station")
                       for car in names}
            watching += at_base.values()

            def speed(car: str) -> float:
                state = at_base[car].latest_state()
                return state.speed if state is not None else 0.0

            for car in names:
                at_base[car].wait_for(lambda c=car: speed(c) > DRIVING, TIMEOUT_S, f"{car} driving")

            # The base station hears each car's drive commands, made on its host, at the LiDAR's rate.
            probe = Node("base_probe", BusConfig(connect=(base.spec.endpoint,), credentials=str(credentials),
                                                 role=OPERATOR), health=False)
            heard: list[tuple[str, str, bytes]] = []
            counting = [True]

            def note(car: str, key: str):
                def on_sample(sample) -> None:
                    if counting[0]:
                        heard.append((car, key, sample.payload.to_bytes()))  # decoded afterwards: a short callback
                return on_sample

            subs = [probe.session.declare_subscriber(f"{car}/{key}", note(car, key))
                    for car in names for key in (keys.SCAN, keys.DRIVE_OUT)]
            started = time.monotonic()
            at_base[names[0]].wait_for(lambda: time.monotonic() - started >= RATE_WINDOW_S, TIMEOUT_S,
                                       "the counting window")
            counting[0] = False
            for sub in subs:
                sub.undeclare()
            stamps = {(car, key): set() for car in names for key in (keys.SCAN, keys.DRIVE_OUT)}
            for car, key, payload in heard:
                stamps[car, key].add(decode(keys.message_type(key), payload).stamp)
            lidar_hz = load(LidarParams).rate_hz
            for car in names:
                scans, answers = stamps[car, keys.SCAN], stamps[car, keys.DRIVE_OUT]
                per_sim_s = (len(scans) - 1) / (max(scans) - min(scans))
                wall_hz = len(scans) / (time.monotonic() - started)
                answered = len(scans & answers) / len(scans)
                print(f"\n{car} at the base station: {per_sim_s:.1f} scans per sim s ({wall_hz:.1f} per wall s: "
                      f"the sim's real-time factor), {answered:.0%} answered on drive/out")
                assert per_sim_s >= SCAN_FRACTION * lidar_hz and answered >= ANSWERED, car

            cut, others = names[0], names[1:]
            before = at_base[cut].latest_state()
            proxies[cut].partition()
            at_base[cut].wait_for(lambda: speed(cut) < REST, TIMEOUT_S, f"{cut} at rest, its link cut")
            stopped_at = next(st.stamp for st in at_base[cut].states if st.stamp > before.stamp and st.speed < REST)
            # The watchdog's bound, in sim time: its timeout after the last command (up to a scan older than the
            # cut), then braking from the speed it had, seen at the next state (one a scan).
            car, scan = load(CarParams), 1.0 / lidar_hz
            bound = car.command_timeout + scan + car.braking_time(before.speed) + scan
            print(f"{cut} at rest {stopped_at - before.stamp:.3f} s (sim) after its link was cut at "
                  f"{before.speed:.2f} m/s; the watchdog's bound {bound:.3f} s")
            assert stopped_at - before.stamp <= bound
            for car in others:
                at_base[car].wait_for(lambda c=car: at_base[c].latest_state().stamp > stopped_at + 1.0, TIMEOUT_S,
                                      f"a second more of {car}")
                # The others drive on: waited for, since on a loaded machine a car's own safety may have stopped
                # it for a moment for want of scans (real time: the fail-safe stale-scan stop).
                at_base[car].wait_for(lambda c=car: speed(c) > DRIVING, TIMEOUT_S, f"{car} driving on")
            assert speed(cut) < REST and at_base[cut].latest_state().watchdog  # stopped by its watchdog
            proxies[cut].heal()
            at_base[cut].wait_for(lambda: speed(cut) > DRIVING, TIMEOUT_S, f"{cut} driving again, healed")
        finally:
            if probe is not None:
                probe.close()
            for m in watching:
                m.close()
            unclean = fleet.stop()
            for proxy in proxies.values():
                proxy.stop()
        assert unclean == {}
