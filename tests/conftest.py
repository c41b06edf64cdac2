"""Shared fixtures. Integration tests launch real processes: a router on a
free loopback port and the services, each a separate OS process. The wall
followers and safety policies are registered before any test module loads
their parameters, as every service and tool has them (importing their package
registers them)."""
from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import Iterator

import pytest

import services.safety  # noqa: F401  (registers the policies safety.yaml names)
import services.wall_follower  # noqa: F401  (registers the followers wall_follower.yaml names)
from racecar.evaluation.observer import Observer
from racecar.stack.launch import ALIVE_TIMEOUT_S, SERVICES, Stack, StackSpec
from runtime import keys

POLL_S = 0.05  # how often wait_until looks


def wait_until(predicate, timeout_s: float, what: str, period_s: float = POLL_S):
    """`predicate()`'s first truthy value, looked at every `period_s`; TimeoutError naming `what`
    after `timeout_s` (for conditions nothing can be blocked on: a process's state, docker's CLI)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period_s)  # poll interval
    raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}")


@contextlib.contextmanager
def running_stack(log_dir: Path, args: dict[str, list[str]] | None = None,
                  services: tuple[str, ...] = SERVICES,
                  credentials: str | None = None) -> Iterator[tuple[Stack, Observer]]:
    """Router + services + a monitor (the operator, when `credentials` make the
    bus authenticated); the sim starts paused and is resumed once every
    service is alive. On exit every process must stop cleanly."""
    args = dict(args or {})
    if "sim" in services:
        args["sim"] = ["--paused", *args.get("sim", [])]
    stack = Stack(StackSpec(args=args, services=services, log_dir=log_dir, credentials=credentials))
    monitor = None
    try:
        stack.start()
        monitor = Observer(stack.spec.bus(), name="test_monitor")
        monitor.wait_alive(services, ALIVE_TIMEOUT_S)
        if "sim" in services:
            assert monitor.sim_control(keys.SIM_RESUME).ok
        yield stack, monitor
        assert not stack.dead(), f"processes died during the test: {stack.dead()}"
    finally:
        if monitor is not None:
            monitor.close()
        codes = stack.stop()
    unclean = {name: code for name, code in codes.items() if code != 0 and name not in stack.killed}
    assert not unclean, f"processes did not exit cleanly on SIGTERM: {unclean}; logs in {log_dir}"


@pytest.fixture
def stack_factory(tmp_path: Path):
    return lambda **kw: running_stack(tmp_path / "logs", **kw)
