"""What a process of the car asks of the machine it runs on (host.yaml), for the control loop's latency:
the CPUs' wake-up latency held down, and real-time scheduling; where either is refused the process runs
on without it, with a warning. How each works: docs/operating/real-car.md."""
from __future__ import annotations

import logging
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from runtime.params import HostParams

PM_QOS_DEVICE = Path("/dev/cpu_dma_latency")
HOST_PARAMS_ENV = "RACECAR_HOST_PARAMS"  # a host.yaml (or profile) for every process a launcher starts
LOCKSTEP_PROFILE = "lockstep"  # host_lockstep.yaml: no real-time priority, for a stack without a deadline
REQUEST = struct.Struct("=i")  # the device takes the figure as a native 32-bit int


@dataclass
class CpuWakeHold:
    """An open PM QoS request, or why there is none."""

    latency_us: int | None
    device: BinaryIO | None = None
    reason: str = ""

    @property
    def held(self) -> bool:
        """Whether the request is in force (the device is held open)."""
        return self.device is not None

    def release(self) -> None:
        """End the request by closing the device; nothing if none is held."""
        if self.device is not None:
            self.device.close()
            self.device = None


def hold(latency_us: int | None, device: Path = PM_QOS_DEVICE) -> CpuWakeHold:
    """Ask for at most `latency_us` of CPU wake-up latency (None: ask nothing)."""
    if latency_us is None:
        return CpuWakeHold(None, reason="not asked (host.yaml cpu_wake_latency_us: null)")
    try:
        # Never created: open() for writing would leave a plain file where the device was missing.
        handle = os.fdopen(os.open(device, os.O_WRONLY), "wb", buffering=0)
    except OSError as exc:
        return CpuWakeHold(latency_us, reason=f"cannot open {device}: {exc.strerror}")
    try:
        handle.write(REQUEST.pack(latency_us))
    except OSError as exc:
        handle.close()
        return CpuWakeHold(latency_us, reason=f"{device} refused {latency_us} us: {exc.strerror}")
    return CpuWakeHold(latency_us, handle)


def set_scheduling(priority: int | None) -> str | None:
    """Put this thread, and the threads and processes it starts from now on, under SCHED_FIFO at
    `priority`, or (None) the normal scheduler, whatever it inherited; None if done, else why not."""
    try:
        if priority is None:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        else:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        return f"{'SCHED_OTHER' if priority is None else f'SCHED_FIFO {priority}'} refused: {exc.strerror}"
    return None


@dataclass
class HostTuning:
    """What one process holds of the machine while it runs."""

    wake: CpuWakeHold
    realtime: int  # the SCHED_FIFO priority in effect, 0 for the normal scheduler

    def release(self) -> None:
        """Give back the wake-up latency request (the scheduling stays the process's until it exits)."""
        self.wake.release()


def tune(process: str, params: HostParams, log: logging.Logger, device: Path = PM_QOS_DEVICE) -> HostTuning:
    """Apply host.yaml for `process` (a service, the router; one not named there gets the normal
    scheduler, even if it inherited another), log what took effect and what was refused. Before the
    process opens its Zenoh session."""
    priority = params.realtime_priority.get(process)
    refused = set_scheduling(priority)
    if priority is not None and refused is None:
        log.info("real-time scheduling: SCHED_FIFO priority %d", priority)
    elif refused is not None:
        log.warning("normal scheduling (%s): messages may wait behind other processes for a core", refused)
    wake = hold(params.cpu_wake_latency_us, device)
    if wake.held:
        log.info("CPU wake-up latency held at %d us while running", wake.latency_us)
    elif wake.latency_us is not None:
        log.warning("CPU wake-up latency not held (%s): the first work after each idle period runs "
                    "with cold caches", wake.reason)
    return HostTuning(wake, priority if priority is not None and refused is None else 0)
