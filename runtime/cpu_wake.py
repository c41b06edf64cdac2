"""Holding the CPUs' wake-up latency down while a service runs (Linux PM QoS).

Writing a 32-bit microsecond figure to /dev/cpu_dma_latency asks the kernel
to use no idle state slower to leave than that, for as long as the file stays
open: the request ends when the holder closes it or dies, so a crashed
service never leaves the machine polling. Every service holds its own (the
kernel takes the smallest), so the stack keeps it while any of it runs.
Where the file is missing or not writable (a container without the device, a
user without the right) the service runs on, with a warning."""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

PM_QOS_DEVICE = Path("/dev/cpu_dma_latency")
REQUEST = struct.Struct("=i")  # the device takes the figure as a native 32-bit int


@dataclass
class CpuWakeHold:
    """An open PM QoS request, or why there is none."""

    latency_us: int | None
    device: BinaryIO | None = None
    reason: str = ""

    @property
    def held(self) -> bool:
        return self.device is not None

    def release(self) -> None:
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
