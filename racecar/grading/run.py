"""Running a suite's cases through the stack, in lockstep, and scoring them (the engine of
`racecar grade`).

One router for the whole grade; per case, the stack's services are started on it afresh (a case
never sees another's state) and stopped once the sim has ended the run. Whose follower drives:

- `builtin`: the stack's own wall_follower service, started with the case's parameters;
- `command`: the stack without its follower, and a command (yours: `python follower.py`) started for
  every case in its place, with RACECAR_CONNECT naming the router;
- `external`: the stack without its follower, and whatever process declares `alive/wall_follower`
  on the router (started by you, from anywhere), graded case after case.

A follower that is not the stack's gets each case's side, speed and desired distance on
`wall_follower/params` before the case starts, and must account for its traffic on
`lockstep/wall_follower` (LoopAck) for the sim to wait for its answers: the template's wire.py
does both (docs/tutorial.md)."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import zenoh

from racecar.evaluation.metrics import scenario_metrics
from racecar.evaluation.observer import Observer
from racecar.evaluation.runner import (
    Clocking,
    RunFailed,
    heard_everything,
    interrupted,
    pause_for_closing_status,
    safety_stops,
    stack_spec,
)
from racecar.evaluation.scenario import ScenarioError
from racecar.grading.scoring import CaseResult, case_result
from racecar.grading.suite import Case, LoadedSuite
from racecar.stack.launch import ALIVE_TIMEOUT_S, SERVICES, STOP_TIMEOUT_S, Stack, StackSpec, flags, free_port
from racecar.stack.preflight import check_sim
from runtime import keys
from runtime.bus import BusConfig, Node
from runtime.params import CarParams, SafetyParams, WallFollowerParams, load
from schemas import FollowerParamsUpdate, ParamsReply
from services.wall_follower.limits import check_speeds

FOLLOWER = "wall_follower"
BUILTIN, COMMAND, EXTERNAL = "builtin", "command", "external"
ZENOH_PORT = 7447  # Zenoh's default port: where a follower started with no RACECAR_CONNECT looks (wire.py)
# Wall seconds for a follower to declare alive/wall_follower: a process started by the grader imports
# zenoh and its own code (a second or two); someone else's is started by hand (launch.py's ALIVE_TIMEOUT_S).
FOLLOWER_WAIT_S = ALIVE_TIMEOUT_S
# Wall seconds, once the sim runs, for a foreign follower's first lockstep account: lockstep.yaml's
# answer_timeout, what the sim gives the loop for any one scan.
ACCOUNT_WAIT_S = 10.0
PARAMS_TIMEOUT_S = 5.0  # wall seconds for wall_follower/params to answer (the Observer's query default)
LOG_TAIL_CHARS = 300  # of a follower's last output line, in the error that says it died
KILLED = "killed"  # a follower that did not stop on SIGTERM within launch.py's STOP_TIMEOUT_S


class GradeFailed(RuntimeError):
    """A case could not be run: the message says why in one line."""


@dataclass(frozen=True)
class FollowerSpec:
    """Whose follower drives, and what the grader needs to know about it."""

    kind: str = BUILTIN
    params: WallFollowerParams | None = None  # builtin: its parameters (controller, gains); None: packaged
    command: tuple[str, ...] = ()  # command: what to run (in the grader's directory), once per case
    wait_s: float = FOLLOWER_WAIT_S

    @property
    def foreign(self) -> bool:
        return self.kind != BUILTIN

    def describe(self) -> str:
        if self.kind == COMMAND:
            return " ".join(self.command)
        if self.kind == EXTERNAL:
            return "the follower on the bus"
        return f"the stack's own ({(self.params or load(WallFollowerParams)).controller})"


@dataclass
class _Bus:
    """The grader's own view of the router: who is alive, and how many lockstep accounts the follower gave."""

    alive: set[str] = field(default_factory=set)
    follower_accounts: int = 0
    changed: threading.Condition = field(default_factory=threading.Condition)


class Grader:
    """Grade cases one after another on one router. Use as a context manager: the router and every
    process started are stopped on the way out, however it is left."""

    def __init__(self, suite: LoadedSuite, follower: FollowerSpec, log_dir: Path, port: int | None = None,
                 safety: SafetyParams | None = None) -> None:
        self.suite = suite
        self.follower = follower
        self.log_dir = log_dir
        self.safety = safety
        self.router = Stack(StackSpec(port=port or free_port(), services=(), log_dir=log_dir))
        self.node: Node | None = None
        self.bus = _Bus()

    @property
    def endpoint(self) -> str:
        return self.router.spec.endpoint

    # ------------------------------------------------------------ the grade's router
    def __enter__(self) -> "Grader":
        try:
            self.router.start()
        except (RuntimeError, TimeoutError) as exc:  # PortInUse is one
            self.router.stop()
            raise GradeFailed(str(exc)) from None
        try:
            self.node = Node("grader", BusConfig(connect=(self.endpoint,)), health=False)  # a tool, no part of the car
            session = self.node.session
            session.liveliness().declare_subscriber(keys.ALIVE.format(service="*"), self._on_alive, history=True)
            session.declare_subscriber(keys.LOOP_ACK.format(service=FOLLOWER), self._on_account)
        except Exception:
            self.close()
            raise
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self.node is not None:
            self.node.close()
            self.node = None
        self.router.stop()

    def _on_alive(self, sample: zenoh.Sample) -> None:  # a Zenoh thread
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self.bus.changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self.bus.alive.add(name)
            else:
                self.bus.alive.discard(name)
            self.bus.changed.notify_all()

    def _on_account(self, _sample: zenoh.Sample) -> None:  # a Zenoh thread
        with self.bus.changed:
            self.bus.follower_accounts += 1
            self.bus.changed.notify_all()

    def _wait(self, predicate: Callable[[], bool], timeout_s: float, check: Callable[[], None] = lambda: None) -> bool:
        """Whether `predicate()` came true within `timeout_s`; `check()` may raise to give up sooner."""
        deadline = time.monotonic() + timeout_s
        with self.bus.changed:
            while not predicate():
                check()
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self.bus.changed.wait(min(remaining, 0.1))  # also looks at `check` ten times a second
        return True

    def wait_for_follower(self) -> None:
        """An external follower: wait (its wait_s) for it to declare itself; GradeFailed if it does not."""
        if not self._wait(lambda: FOLLOWER in self.bus.alive, self.follower.wait_s, _not_interrupted):
            raise GradeFailed(f"no follower on the bus: nothing declared alive/{FOLLOWER} on {self.endpoint} within "
                              f"{self.follower.wait_s:g} s (start yours with RACECAR_CONNECT={self.endpoint})")

    # ------------------------------------------------------------ one case
    def run(self, case: Case) -> CaseResult:
        loaded = self.suite.scenario(case, self.follower.params, self.safety)
        log = self.log_dir / case.name
        spec = stack_spec(loaded, Clocking(lockstep=True), log)
        spec.port, spec.start_router = self.router.spec.port, False
        if self.follower.foreign:
            spec.services = tuple(s for s in SERVICES if s != FOLLOWER)
        if case.end_at_rest is not None:
            spec.args["sim"] += flags(end_at_rest=case.end_at_rest)
        try:
            check_sim(spec.args["sim"])  # a start in a wall: refused before any process
            check_speeds(loaded.follower, load(CarParams))
        except ValueError as exc:
            raise ScenarioError(f"{self.suite.path.name}: {case.name}: {exc}") from None
        stack = Stack(spec)
        process: subprocess.Popen | None = None
        monitor: Observer | None = None
        accounts_before = self.bus.follower_accounts
        try:
            stack.start()
            if self.follower.kind == COMMAND:
                process = self._start_command(log)
            check = lambda: self._check(case, stack, process, log)  # noqa: E731
            monitor = Observer(spec.bus(), name="grader_monitor")
            self._await_services(spec.services, check)
            if self.follower.foreign:
                self._give_parameters(case, monitor)
            monitor.sim_control(keys.SIM_RESUME)
            record = self._drive(case, stack, monitor, check, accounts_before, log)
        except (TimeoutError, RuntimeError) as exc:
            if isinstance(exc, GradeFailed):
                raise
            raise GradeFailed(f"{case.name}: {exc} (logs in {log})") from None
        finally:
            if monitor is not None:
                monitor.close()
            follower_code = _stop(process)
            codes = stack.stop()
            # The next case starts on this router: its processes' tokens gone first.
            started = set(spec.services) | ({FOLLOWER} if self.follower.kind != EXTERNAL else set())
            self._wait(lambda: not (started & self.bus.alive), STOP_TIMEOUT_S)
        unclean = {n: c for n, c in codes.items() if c != 0}
        if unclean:
            raise GradeFailed(f"{case.name}: processes did not exit cleanly: {unclean} (logs in {log})")
        if follower_code == KILLED:
            raise GradeFailed(f"{case.name}: the follower `{self.follower.describe()}` did not stop within "
                              f"{STOP_TIMEOUT_S:g} s of SIGTERM and was killed (its output: {log / 'follower.log'})")
        if follower_code not in (None, 0, -signal.SIGTERM):  # -SIGTERM: it let the signal end it, as Python does
            raise GradeFailed(f"{case.name}: the follower `{self.follower.describe()}` exited with code "
                              f"{follower_code} on SIGTERM (its output: {log / 'follower.log'})")
        states, metrics = record
        return case_result(case, states, metrics)

    def _start_command(self, log: Path) -> subprocess.Popen:
        log.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "RACECAR_CONNECT": self.endpoint, "PYTHONUNBUFFERED": "1"}
        with open(log / "follower.log", "ab") as out:
            try:
                return subprocess.Popen(list(self.follower.command), stdout=out, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, env=env, start_new_session=True)
            except OSError as exc:
                raise GradeFailed(f"cannot start the follower `{self.follower.describe()}`: {exc.strerror}") from None

    def _check(self, case: Case, stack: Stack, process: subprocess.Popen | None, log: Path) -> None:
        """GradeFailed if the follower died or left, or a process of the stack exited; on any thread."""
        _not_interrupted()
        if process is not None and process.poll() is not None:
            raise GradeFailed(f"{case.name}: the follower `{self.follower.describe()}` exited with code "
                              f"{process.returncode}{_last_words(log / 'follower.log')}")
        if self.follower.kind == EXTERNAL and FOLLOWER not in self.bus.alive:
            raise GradeFailed(f"{case.name}: the follower left the bus (its alive/{FOLLOWER} token went away)")
        dead = stack.dead()
        if dead:
            raise GradeFailed(f"{case.name}: processes exited during the run: {dead} (logs in {log})")

    def _await_services(self, services: Iterable[str], check: Callable[[], None]) -> None:
        needed = set(services) | {FOLLOWER}
        timeout = max(ALIVE_TIMEOUT_S, self.follower.wait_s)
        if not self._wait(lambda: needed <= self.bus.alive, timeout, check):
            missing = ", ".join(sorted(needed - self.bus.alive))
            if missing == FOLLOWER and self.follower.foreign:
                raise GradeFailed(f"no follower on the bus: `{self.follower.describe()}` declared no "
                                  f"alive/{FOLLOWER} within {timeout:g} s (on {self.endpoint})")
            raise GradeFailed(f"services not alive after {timeout:g} s: {missing}")

    def _give_parameters(self, case: Case, monitor: Observer) -> None:
        update = FollowerParamsUpdate(side=case.side, velocity=case.speed, desired_distance=case.desired_distance)
        try:
            reply = monitor.query(keys.FOLLOWER_PARAMS, update, ParamsReply, PARAMS_TIMEOUT_S)
        except TimeoutError:
            raise GradeFailed(f"{case.name}: the follower does not answer {keys.FOLLOWER_PARAMS} (the case's side, "
                              f"speed and desired distance) within {PARAMS_TIMEOUT_S:g} s") from None
        except ValueError as exc:  # WireError: an answer that is no ParamsReply
            raise GradeFailed(f"{case.name}: the follower's answer on {keys.FOLLOWER_PARAMS} is no ParamsReply: "
                              f"{exc}") from None
        if not reply.ok:
            raise GradeFailed(f"{case.name}: the follower refused the case's parameters: {reply.message}")

    def _drive(self, case: Case, stack: Stack, monitor: Observer, check: Callable[[], None], accounts_before: int,
               log: Path) -> tuple[list, dict]:
        """From the resume to the run's end (the sim's own), then every state and safety status of it."""
        resumed = time.monotonic()

        def finished() -> bool:
            if stack.dead():
                failure = monitor.sim_status.lockstep_error if monitor.sim_status else None
                raise GradeFailed(f"{case.name}: processes exited during the run: {stack.dead()}"
                                  + (f": {failure}" if failure else "") + f" (logs in {log})")
            check()
            if (self.follower.foreign and self.bus.follower_accounts == accounts_before
                    and time.monotonic() - resumed > ACCOUNT_WAIT_S):
                raise GradeFailed(f"{case.name}: the follower gives no lockstep account (no LoopAck on "
                                  f"lockstep/{FOLLOWER} within {ACCOUNT_WAIT_S:g} s), so the sim cannot wait for its "
                                  "answers: see docs/tutorial.md, 'The lockstep clock'")
            status = monitor.sim_status
            return bool(monitor.states) and status is not None and status.end_reason is not None

        clocking = Clocking(lockstep=True)
        monitor.wait_for(finished, clocking.wall_budget(case.time_limit), f"the end of {case.name}",
                         progress=lambda: monitor.states[-1].stamp if monitor.states else None,
                         stall_s=clocking.stall_s)  # a run fails on standing still, not on a slow machine
        ended_at = time.time()
        status = pause_for_closing_status(monitor)
        _heard_everything(monitor, status.stamp, ended_at)
        limit = case.time_limit + 1e-9
        states = [s for s in monitor.states if s.stamp <= limit]
        end = (case.end.x, case.end.y, case.end.radius) if case.end else None
        metrics = scenario_metrics(states, case.side, case.desired_distance, end, status.realtime_factor,
                                   status.late_commands)
        metrics["safety_stops"] = safety_stops([m for m in monitor.safety if m.stamp <= limit])
        metrics["trajectory_hash"] = status.trajectory_hash
        return states, metrics


def _heard_everything(monitor: Observer, end_stamp: float, ended_at: float) -> None:
    """Every state of the run and every safety status (the scores' inputs): runner.heard_everything, less
    the follower's status (a follower of your own need not publish one)."""
    try:
        heard_everything(monitor, end_stamp, ended_at, strict=True, series=(("safety", keys.SAFETY_STATUS),))
    except RunFailed as exc:
        raise GradeFailed(str(exc).replace("runner's", "grader's")) from None


def _not_interrupted() -> None:
    if interrupted.requested:
        raise GradeFailed(f"interrupted ({interrupted.signal_name})")


def _stop(process: subprocess.Popen | None) -> int | str | None:
    """SIGTERM a follower the grader started (its whole session), SIGKILL if it lingers: its exit code,
    KILLED if it had to be killed, None if there was none."""
    if process is None:
        return None
    code = process.poll()
    if code is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            code = process.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            code = KILLED
    try:
        os.killpg(process.pid, signal.SIGKILL)  # it, if it lingers, and whatever it started and left behind
    except ProcessLookupError:
        pass
    process.wait()
    return code


def _last_words(path: Path) -> str:
    """'; its last output: LINE' from a log, or ''."""
    try:
        lines = [line for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return ""
    return f"; its last output: {lines[-1][-LOG_TAIL_CHARS:]}" if lines else ""
