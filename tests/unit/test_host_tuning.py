"""What a process asks of the machine (runtime/host_tuning.py): the CPU wake-up latency request,
written as the kernel reads it and held while open; real-time scheduling, on this thread and the
threads it starts; and anything refused leaves the process running, saying why."""
from __future__ import annotations

import logging
import os
import struct
import threading
from pathlib import Path

import pytest

from runtime import host_tuning
from runtime.bus import service_main
from runtime.params import HostParams, ParamError, load

HOST = load(HostParams)


def test_the_request_is_a_native_int32_held_until_released(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    wake = host_tuning.hold(7, device)
    assert wake.held and wake.latency_us == 7
    assert struct.unpack("=i", device.read_bytes()) == (7,)
    wake.release()
    assert not wake.held
    wake.release()  # twice is harmless


def test_a_missing_device_is_not_held_nor_created_and_says_why(tmp_path):
    wake = host_tuning.hold(0, tmp_path / "absent")
    assert not wake.held
    assert "cannot open" in wake.reason and "absent" in wake.reason
    assert not (tmp_path / "absent").exists()


def test_nothing_is_asked_when_the_figure_is_null(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    wake = host_tuning.hold(None, device)
    assert not wake.held and "null" in wake.reason
    assert device.read_bytes() == b""


def test_the_packaged_figures():
    assert HOST.cpu_wake_latency_us == 0
    rt = HOST.realtime_priority
    # The stop's path (safety, then the mux) goes ahead of the wall follower's chain, and the router
    # that carries both ahead of all; the sim stays under the normal scheduler.
    assert rt["router"] > rt["safety"] == rt["mux"] > rt["perception"] == rt["wall_follower"]
    assert rt["sim"] is None


@pytest.mark.parametrize("bad", ["cpu_wake_latency_us: -1", "cpu_wake_latency_us: fast",
                                 "cpu_wake_latency_us: 4294967296", "realtime_priority: {safety: 100}",
                                 "realtime_priority: {safety: 0}", "realtime_priority: [safety]"])
def test_a_bad_figure_is_a_parameter_error(tmp_path, bad):
    path = tmp_path / "host.yaml"
    path.write_text(bad + "\n")
    with pytest.raises(ParamError, match=bad.split(":")[0]):
        load(HostParams, path)


def in_a_thread(fn):
    """`fn()` on a thread of its own (scheduling is per thread: the test's own is left alone)."""
    out = {}
    thread = threading.Thread(target=lambda: out.update(value=fn()))
    thread.start()
    thread.join()
    return out["value"]


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root or CAP_SYS_NICE")
def test_real_time_scheduling_is_set_and_inherited_by_the_threads_started_after():
    def run():
        refused = host_tuning.set_scheduling(HOST.realtime_priority["safety"])
        child = in_a_thread(lambda: (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority))
        mine = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        back = host_tuning.set_scheduling(None)
        return refused, mine, child, back, os.sched_getscheduler(0)

    refused, mine, child, back, after = in_a_thread(run)
    assert refused is None and back is None
    assert mine == child == (os.SCHED_FIFO, HOST.realtime_priority["safety"])
    assert after == os.SCHED_OTHER


def test_a_refused_priority_says_why_and_changes_nothing():
    def run():
        before = os.sched_getscheduler(0)
        refused = host_tuning.set_scheduling(100)  # above SCHED_FIFO's 99: refused by the kernel
        return before, refused, os.sched_getscheduler(0)

    before, refused, after = in_a_thread(run)
    assert refused is not None and "SCHED_FIFO 100 refused" in refused
    assert after == before


def test_tune_logs_what_it_could_not_do_and_releases_what_it_holds(tmp_path, caplog):
    # Past validation (which refuses 100 too), so the kernel is the one refusing.
    params = HostParams.model_construct(cpu_wake_latency_us=0, realtime_priority={"probe": 100})
    caplog.set_level(logging.INFO)
    tuning = in_a_thread(lambda: host_tuning.tune("probe", params, logging.getLogger("probe"),
                                                  device=tmp_path / "absent"))
    assert tuning.realtime == 0 and not tuning.wake.held
    assert "normal scheduling (SCHED_FIFO 100 refused" in caplog.text
    assert "CPU wake-up latency not held (cannot open" in caplog.text
    tuning.release()


def test_a_service_given_a_bad_host_file_exits_with_a_configuration_error(tmp_path, caplog):
    path = tmp_path / "host.yaml"
    path.write_text("cpu_wake_latency_us: -5\n")

    def run(_node, _config):
        raise AssertionError("the service must not start")

    code = service_main("probe", "test", lambda _parser: None, lambda _args: None, run,
                        ["--host-params", str(path)])
    assert code == 2
    assert "bad configuration" in caplog.text and "cpu_wake_latency_us" in caplog.text


def test_a_lockstep_stack_runs_every_process_under_the_normal_scheduler(tmp_path):
    """Lockstep has no deadline and works flat out: under SCHED_FIFO it would take the cores from a
    stack on the wall clock beside it. Its launcher names the lockstep profile, which clears every
    priority host.yaml sets, and keeps the rest of host.yaml."""
    from racecar.evaluation.runner import Clocking, stack_spec
    from racecar.evaluation.scenario import load_scenario

    loaded = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "u_course_right.yaml")
    assert stack_spec(loaded, Clocking(lockstep=True), tmp_path).host_params == host_tuning.LOCKSTEP_PROFILE
    assert stack_spec(loaded, Clocking(lockstep=False), tmp_path).host_params is None
    lockstep = load(HostParams, host_tuning.LOCKSTEP_PROFILE)
    assert HOST.realtime_priority and set(HOST.realtime_priority) <= set(lockstep.realtime_priority)
    assert all(priority is None for priority in lockstep.realtime_priority.values())
    assert lockstep.cpu_wake_latency_us == HOST.cpu_wake_latency_us
