"""Start the router and the services as separate OS processes, watch them,
and stop them cleanly. Used by `racecar up` and by the integration tests.

Each process runs in its own session (process group) so a Ctrl-C in the
terminal reaches only the launcher, which then stops the services first and
the router last, each with SIGTERM (SIGKILL only if one hangs).
"""
from __future__ import annotations

import errno
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from racecar.stack import forkserver
from runtime.access import MONITOR, OPERATOR, SERVICES, split_endpoint
from runtime.bus import BusConfig
from runtime.host_tuning import HOST_PARAMS_ENV
from runtime.session import listening

VIEW = "view"  # the live view's process name (racecar/view)
STOP_TIMEOUT_S = 10.0  # SIGTERM grace before SIGKILL
ROUTER_START_TIMEOUT_S = 15.0
LOG_TAIL_LINES = 10  # of a process that died, shown to the user
# Wall seconds for every service to declare its liveliness token: on a fresh install numba first
# compiles perception's and the sim's kernels (10-20 s on a loaded 2-core machine; ahead of time:
# python -m racecar.stack.compile_kernels).
ALIVE_TIMEOUT_S = 60.0


Process = subprocess.Popen | forkserver.ForkedProcess  # a fork server's child, or an interpreter of its own


def flags(**values: object) -> list[str]:
    """Command-line flags `--name=value` (None skipped, lists repeated). Always
    the attached form: a value such as `-4.0,2,0` (a pose left of a map's
    origin) would otherwise be taken for an option of its own."""
    out: list[str] = []
    for name, value in values.items():
        if value is None:
            continue
        for item in value if isinstance(value, (list, tuple)) else [value]:
            out.append(f"--{name.replace('_', '-')}={item}")
    return out


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def host_port(endpoint: str) -> tuple[str, int]:
    """The host and port of a TCP or TLS endpoint (`tcp/10.0.0.1:7447`)."""
    host, port = split_endpoint(endpoint)
    return host, int(port)


def local_endpoint(listen: str) -> str:
    """Where a process on this host reaches a router listening on `listen` (any address: loopback)."""
    protocol = listen.split("/", 1)[0]
    host, port = host_port(listen)
    host = {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(host, host)
    return f"{protocol}/[{host}]:{port}" if ":" in host else f"{protocol}/{host}:{port}"


class PortInUse(RuntimeError):
    """The router's port is taken already: nothing was started."""


def check_port_free(listen: str) -> None:
    """PortInUse if something listens on `listen`'s port already (another router, another stack): a
    connect there would reach it and take it for ours. Bound as the router will bind it (address
    reuse on, so a port in TIME_WAIT is free)."""
    host, port = host_port(listen)
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUse(f"port {port} is in use already ({listen}): another router or stack runs there "
                                "(7447 is also Zenoh's default); stop it, or choose another port (--port 0: any "
                                "free one)") from None
            raise PortInUse(f"cannot listen on {listen}: {exc.strerror}") from None


def wait_for_port(endpoint: str, timeout_s: float, process: "Process | None" = None) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process is not None and process.poll() is not None:
            raise RuntimeError(f"exited with code {process.returncode} before listening on {endpoint}")
        if listening(endpoint):
            return
        time.sleep(0.05)  # poll interval while the router binds its port
    raise TimeoutError(f"nothing listening on {endpoint} after {timeout_s} s")


@dataclass
class StackSpec:
    """What to run: extra flags per service, on a router at `port`."""

    port: int = field(default_factory=free_port)
    namespace: str = ""
    args: dict[str, list[str]] = field(default_factory=dict)  # service -> extra flags
    services: tuple[str, ...] = SERVICES
    log_dir: Path | None = None
    start_router: bool = True
    listen: str | None = None  # the router's endpoint, default loopback at `port`
    credentials: str | None = None  # a credentials directory: authenticate everyone, enforce the roles
    view: list[str] | None = None  # `racecar view` flags (--view-host, ports): run the live view too; None: no view
    # host.yaml (or a profile of it) for every process, unless RACECAR_HOST_PARAMS names one; None: the packaged
    host_params: str | None = None
    uplink: str | None = None  # the router links to this one (a fleet car's router to the base station's)
    # Every process run through this command first, e.g. `ip netns exec car1`: a stack on a host of its own
    # (then each process its own interpreter: a fork server's children share its network namespace).
    prefix: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.listen is not None:
            self.port = host_port(self.listen)[1]

    @property
    def router_listen(self) -> str:
        return self.listen or f"tcp/127.0.0.1:{self.port}"

    def check_ports_free(self) -> None:
        """PortInUse if any endpoint the router would listen on is taken (check_port_free)."""
        for listen in self.router_listen.split(","):
            check_port_free(listen)

    @property
    def endpoint(self) -> str:
        """Where the car's own processes connect."""
        return local_endpoint(self.router_listen)

    def bus(self, role: str = OPERATOR) -> BusConfig:
        """A client's bus config for this stack (the launcher and the tests drive it as the operator)."""
        return BusConfig(connect=(self.endpoint,), namespace=self.namespace, credentials=self.credentials, role=role)


class Stack:
    def __init__(self, spec: StackSpec) -> None:
        self.spec = spec
        self.processes: dict[str, Process] = {}
        self._logs: dict[str, IO[bytes]] = {}
        self.exit_codes: dict[str, int | None] = {}
        self.killed: set[str] = set()  # stopped on purpose by kill(); not expected to exit 0
        self.frozen: set[str] = set()  # suspended by freeze() (SIGSTOP) until thaw()

    # -------------------------------------------------------------- start
    def start(self) -> "Stack":
        if self.spec.start_router:
            self.start_router()
        for name in self.spec.services:
            self.start_service(name)
        if self.spec.view is not None:
            self.start_view()
        return self

    def start_router(self) -> None:
        if not self.spec.prefix:  # another host's ports are its own: its router says if one is taken
            self.spec.check_ports_free()
        router = self._spawn("router", [sys.executable, "-m", "racecar.stack.router",
                                        *flags(listen=self.spec.router_listen, credentials=self.spec.credentials,
                                               namespace=self.spec.namespace or None, uplink=self.spec.uplink)])
        try:
            wait_for_port(self.spec.endpoint, ROUTER_START_TIMEOUT_S, router)
        except RuntimeError as exc:  # it exited: its own last words say why
            last = self.log_text("router").strip().splitlines()
            raise RuntimeError(f"the router {exc}" + (f": {last[-1]}" if last else "")) from None

    def start_service(self, name: str) -> Process:
        command = [sys.executable, "-m", f"services.{name}", *flags(connect=self.spec.endpoint,
                                                                     namespace=self.spec.namespace,
                                                                     credentials=self.spec.credentials),
                   *self.spec.args.get(name, [])]
        return self._spawn(name, command)

    def start_view(self) -> Process:
        """`racecar view`, a tool not a service: it signs in with the read-only monitor role."""
        return self._spawn(VIEW, [sys.executable, "-m", "racecar.cli", "view",
                                  *flags(connect=self.spec.endpoint, namespace=self.spec.namespace,
                                         credentials=self.spec.credentials,
                                         role=MONITOR if self.spec.credentials else None),
                                  *self.spec.view])

    def _spawn(self, name: str, command: list[str]) -> Process:
        if name in self.processes and self.processes[name].poll() is None:
            raise RuntimeError(f"{name} is already running")
        log_path = None
        if self.spec.log_dir is not None:
            self.spec.log_dir.mkdir(parents=True, exist_ok=True)
            log_path = self.spec.log_dir / f"{name}.log"
        # Its log is a file: INFO there (a `racecar` tool on a terminal logs warnings only), unless asked.
        env = {"RACECAR_LOG_LEVEL": "INFO", **os.environ, "PYTHONUNBUFFERED": "1"}
        if self.spec.host_params is not None:
            env.setdefault(HOST_PARAMS_ENV, self.spec.host_params)
        process: Process
        if self.spec.prefix:
            command = [*self.spec.prefix, *command]
        if forkserver.enabled() and command[:2] == [sys.executable, "-m"]:
            process = forkserver.shared().spawn(command[2], command[3:], env, log_path and str(log_path))
        else:
            out: int | IO[bytes] = subprocess.DEVNULL
            if log_path is not None:
                out = self._logs[name] = open(log_path, "ab")
            process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                       env=env, start_new_session=True)
        self.processes[name] = process
        return process

    # ------------------------------------------------------------ control
    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Stop one process abruptly (fault injection) and reap it."""
        process = self.processes[name]
        process.send_signal(sig)
        process.wait(STOP_TIMEOUT_S)
        self.killed.add(name)

    def freeze(self, name: str) -> None:
        """Suspend one process (SIGSTOP: a hung process, its sockets and tokens still open)."""
        self.processes[name].send_signal(signal.SIGSTOP)
        self.frozen.add(name)

    def thaw(self, name: str) -> None:
        self.processes[name].send_signal(signal.SIGCONT)
        self.frozen.discard(name)

    def restart(self, name: str) -> None:
        self.killed.discard(name)
        if name == "router":
            self.start_router()
        elif name == VIEW:
            self.start_view()
        else:
            self.start_service(name)

    def dead(self) -> dict[str, int]:
        """Processes that exited on their own (not stopped by us)."""
        return {n: p.returncode for n, p in self.processes.items() if p.poll() is not None and n not in self.killed}

    def check_running(self) -> None:
        """RuntimeError naming a process that exited on its own, with the end of its log."""
        dead = self.dead()
        if dead:
            name, code = next(iter(dead.items()))
            tail = "\n".join(self.log_text(name).splitlines()[-LOG_TAIL_LINES:])
            raise RuntimeError(f"{name} exited with code {code}" + (f"; the end of its log:\n{tail}" if tail else ""))

    def log_text(self, name: str) -> str:
        if self.spec.log_dir is None:
            return ""
        path = self.spec.log_dir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    # --------------------------------------------------------------- stop
    def stop(self) -> dict[str, int | None]:
        """SIGTERM every service, then the router; returns each exit code
        (None: it ignored SIGTERM and had to be killed)."""
        for name in list(self.frozen):  # a stopped process would not see SIGTERM
            self.thaw(name)
        services = [name for name in self.processes if name != "router"]
        for name in services:
            self._terminate(name)
        for name in services:
            self._reap(name)
        if "router" in self.processes:
            self._terminate("router")
            self._reap("router")
        for log in self._logs.values():
            log.close()
        self._logs.clear()
        return dict(self.exit_codes)

    def _terminate(self, name: str) -> None:
        process = self.processes[name]
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)

    def _reap(self, name: str) -> None:
        process = self.processes[name]
        try:
            code = process.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            self.exit_codes[name] = None  # did not stop on SIGTERM: a bug
            return
        self.exit_codes[name] = code

    def __enter__(self) -> "Stack":
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()
