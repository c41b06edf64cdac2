"""The CPU wake-up latency request (runtime/cpu_wake.py): written as the kernel reads it, held
while open, and a missing or refused device leaves the service running without it."""
from __future__ import annotations

import struct

import pytest

from runtime import cpu_wake
from runtime.bus import service_main
from runtime.params import HostParams, ParamError, load


def test_the_request_is_a_native_int32_held_until_released(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    wake = cpu_wake.hold(7, device)
    assert wake.held and wake.latency_us == 7
    assert struct.unpack("=i", device.read_bytes()) == (7,)
    wake.release()
    assert not wake.held
    wake.release()  # twice is harmless


def test_a_missing_device_is_not_held_and_says_why(tmp_path):
    wake = cpu_wake.hold(0, tmp_path / "absent")
    assert not wake.held
    assert "cannot open" in wake.reason and "absent" in wake.reason


def test_nothing_is_asked_when_the_figure_is_null(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    wake = cpu_wake.hold(None, device)
    assert not wake.held and "null" in wake.reason
    assert device.read_bytes() == b""


def test_the_packaged_figure_is_zero():
    assert load(HostParams).cpu_wake_latency_us == 0


@pytest.mark.parametrize("bad", ["-1", "fast", "1.5", "4294967296"])
def test_a_bad_figure_is_a_parameter_error(tmp_path, bad):
    path = tmp_path / "host.yaml"
    path.write_text(f"cpu_wake_latency_us: {bad}\n")
    with pytest.raises(ParamError, match="cpu_wake_latency_us"):
        load(HostParams, path)


def test_a_service_given_a_bad_host_file_exits_with_a_configuration_error(tmp_path, caplog):
    path = tmp_path / "host.yaml"
    path.write_text("cpu_wake_latency_us: -5\n")

    def run(_node, _config):
        raise AssertionError("the service must not start")

    code = service_main("probe", "test", lambda _parser: None, lambda _args: None, run,
                        ["--host-params", str(path)])
    assert code == 2
    assert "bad configuration" in caplog.text and "cpu_wake_latency_us" in caplog.text


def test_a_missing_device_is_not_created(tmp_path):
    cpu_wake.hold(0, tmp_path / "absent")
    assert not (tmp_path / "absent").exists()
