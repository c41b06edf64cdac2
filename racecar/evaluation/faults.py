"""The fault matrix: what the car does when a part of the stack fails.

    racecar faults [--json] [--case NAME] [--speeds 2 4]

For each speed, one stack (router and the five services as separate
processes) drives the U-course on its outer wall. Each case puts the car at
its start, lets the wall follower bring it up to speed, and injects one fault
when the car is `FAULT_X` along the first corridor, heading for the end wall:
from there, a car that kept its speed and steering would hit that wall within
the longer outage. The faulty process is SIGKILLed (then restarted) or
SIGSTOPped (then resumed with SIGCONT) after `outage` seconds; the router is
SIGKILLed and restarted on its port. Measured from the sim's ground truth and
its own log (`sim/status`, which also covers the router outage, when nothing
reaches the monitor): the time to the stop command (the mux's stop or the
car's watchdog), the time to rest, the distance travelled from the fault to
rest, a collision, and the time from the process being back to the car
driving on.

A case is safe when the car did not collide, came to rest within
`timeout + command_delay + the braking time from v + 0.1 s` of the fault (the
speed loop's: CarParams.braking_time) (or, when the
process was back sooner than that, had begun to brake within `timeout +
0.1 s`), and drove on within 2 s of the process being back. When the sim
itself fails, the car fails with it (frozen, or gone and started afresh at
its start): only the drive-on is judged.
"""
from __future__ import annotations

import json
import signal
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from racecar.evaluation.observer import Observer
from racecar.stack.launch import ALIVE_TIMEOUT_S, SERVICES, Stack, StackSpec, flags
from racecar.tables import cell, markdown_table
from runtime import keys
from runtime.params import CarParams, MuxParams, load
from schemas import Pose2D, SimStatus
from services.sim.courses import u_course
from services.sim.maps import builtin

TARGETS = (*SERVICES, "router")
SIGNALS = {"kill": signal.SIGKILL, "stop": signal.SIGSTOP}
OUTAGES_S = (0.5, 3.0)
SPEEDS = (2.0, 4.0)
FAULT_X = 8.0  # m along the U-course's first corridor (the end wall is at 14.5 m): ~6 m of run-out
DRIVE_ON_SPEED = 0.3  # m/s: moving again under its own control
DRIVE_ON_LIMIT_S = 2.0  # the target: drives on within this of the process being back
REST_MARGIN_S = 0.1  # the target's slack on top of timeout + delay + braking
CASE_TIMEOUT_S = 30.0  # wall seconds any one wait of a case may take
DRIVE_ON_WAIT_S = DRIVE_ON_LIMIT_S + ALIVE_TIMEOUT_S  # wall seconds to wait for it: the target plus a restart
AT_SPEED = 0.95  # the fault is injected once the car cruises at this fraction of its speed
RUN_UP_M = 1.5  # past FAULT_X by this much without being at speed: something else holds the car


@dataclass(frozen=True)
class Case:
    target: str
    action: str  # "kill" or "stop"
    outage_s: float
    speed: float

    @property
    def name(self) -> str:
        return f"{self.action}-{self.target}-{self.outage_s:g}s-{self.speed:g}mps"


@dataclass(frozen=True)
class Row:
    case: str
    speed: float
    stop_command_s: float | None  # fault to the first stop command (mux stop or watchdog)
    rest_s: float | None  # fault to rest
    distance_m: float | None  # travelled from the fault to rest
    collided: bool
    drive_on_s: float | None  # process back to the car moving again
    safe: bool
    note: str


def cases(speeds=SPEEDS) -> list[Case]:
    out = []
    for speed in speeds:
        for outage in OUTAGES_S:
            for target in TARGETS:
                for action in ("kill",) if target == "router" else ("kill", "stop"):
                    out.append(Case(target, action, outage, speed))
    return out


def reaction_bound(speed: float) -> tuple[float, float]:
    """(time to the stop command, time to rest) the targets allow at `speed`."""
    car, mux = load(CarParams), load(MuxParams)
    timeout = max([car.command_timeout, *(i.timeout for i in mux.inputs), *(lock.timeout for lock in mux.locks)])
    return timeout + REST_MARGIN_S, timeout + car.command_delay + car.braking_time(speed) + REST_MARGIN_S


class FaultRig:
    """One stack at one speed, and the monitor that judges it."""

    def __init__(self, speed: float, log_dir: Path) -> None:
        self.speed = speed
        self.course = u_course()
        self.start = self.course.starts["right"]
        spec = StackSpec(log_dir=log_dir, args={
            "sim": ["--paused", *flags(map=builtin(self.course.name), start="right")],
            "wall_follower": flags(side=-1, velocity=speed),
        })
        self.stack = Stack(spec).start()
        self.monitor = Observer(spec.bus(), name="fault_matrix")
        self.monitor.wait_alive(SERVICES, ALIVE_TIMEOUT_S, check=self.stack.check_running)
        self.monitor.sim_control(keys.SIM_RESUME)

    def close(self) -> dict[str, int | None]:
        self.monitor.close()
        return self.stack.stop()

    # ------------------------------------------------------------ one case
    def run(self, case: Case) -> Row:
        mon = self.monitor
        self.place_at_start()
        before = mon.wait_for(lambda: self._at_fault_point(), CASE_TIMEOUT_S, f"{case.name}: the car at speed")
        t0, d0 = before.stamp, before.distance_driven
        wall0 = time.monotonic()
        self._inject(case)
        time.sleep(case.outage_s)  # the fault's duration: what is measured, not a wait for a condition
        back_wall = self._recover(case)
        # Sim time at which the process was back (sim time runs with the wall clock at time scale 1).
        t_back = t0 + (back_wall - wall0) if case.target != "sim" else None
        row = self._judge(case, t0, d0, t_back, back_wall - wall0)
        if case.target == "router":
            # Each service checks its router link with its health report (every HEALTH_PERIOD_S): wait for
            # a report from every one after the restart, so each has logged the router's return.
            restarted = time.time() - (time.monotonic() - back_wall)
            mon.wait_for(lambda: all(h is not None and h.wall_time > restarted
                                     for h in (mon.health.get(name) for name in SERVICES)),
                         ALIVE_TIMEOUT_S, "every service's health report after the router's restart")
        return row

    def place_at_start(self) -> None:
        mon = self.monitor
        reply = mon.sim_control(keys.SIM_RESET, Pose2D(x=self.start.x, y=self.start.y, yaw=self.start.yaw))
        if not reply.ok:
            raise RuntimeError(f"cannot reset the car: {reply.message}")
        placed = reply.stamp
        mon.wait_for(lambda: mon.states and mon.states[-1].stamp >= placed and not mon.states[-1].collided,
                     CASE_TIMEOUT_S, "the car placed at its start")
        self.mark = len(mon.states)  # this case's first state and mux status: a restarted sim reuses old stamps
        self.mux_mark = len(mon.mux)

    def _at_fault_point(self):
        """The latest state once the car is past FAULT_X at its cruising speed,
        under navigation (not held by the safety controller)."""
        mon = self.monitor
        states = mon.states
        last = states[-1] if len(states) > self.mark else None
        if last is None or last.x < FAULT_X or last.collided:
            return None
        if last.speed < AT_SPEED * self.speed:
            if last.x > FAULT_X + RUN_UP_M:
                raise RuntimeError(f"the car passed x = {last.x:.1f} m at {last.speed:.2f} m/s, short of its "
                                   f"{self.speed:g} m/s (mux: {mon.mux[-1].active if mon.mux else None})")
            return None
        return last

    def _inject(self, case: Case) -> None:
        if case.action == "stop":
            self.stack.freeze(case.target)
        else:
            self.stack.kill(case.target, SIGNALS[case.action])

    def _recover(self, case: Case) -> float:
        """Undo the fault; returns the wall time the process was back."""
        mon = self.monitor
        if case.action == "stop":
            self.stack.thaw(case.target)
            return time.monotonic()
        self.stack.restart(case.target)  # the router: returns once it listens again
        if case.target != "router":
            mon.wait_alive((case.target,), ALIVE_TIMEOUT_S, check=self.stack.check_running)

        back = time.monotonic()
        if case.target == "sim":
            mon.sim_control(keys.SIM_RESUME)  # a fresh sim starts paused, at its start pose
        return back

    def _judge(self, case: Case, t0: float, d0: float, t_back: float | None, outage_wall: float) -> Row:
        mon = self.monitor
        start = len(mon.states)
        fresh_sim = case.target == "sim" and case.action == "kill"

        def back(s) -> bool:
            if fresh_sim:
                return not s.paused
            return s.stamp > (t0 if case.target == "sim" else t_back)

        def moving_again():
            """The first state after the process is back in which the car speeds up
            past DRIVE_ON_SPEED (not one still coasting down from before), or collided."""
            states = mon.states[start:] if fresh_sim else mon.states[self.mark:]
            frozen_car = case.target == "sim" and case.action == "stop"  # it resumes as it was, at speed
            for before, s in zip(states, states[1:]):
                speeding_up = s.speed > DRIVE_ON_SPEED and (frozen_car or s.speed > before.speed)
                if back(s) and (s.collided or speeding_up):
                    return s
            return None

        try:
            moved = mon.wait_for(moving_again, DRIVE_ON_WAIT_S, f"{case.name}: the car driving on")
        except TimeoutError:
            moved = None
        if case.target == "sim":
            drive_on = _drive_on_of_sim(mon, case, start, moved)
            collided = moved is not None and moved.collided
            safe = not collided and drive_on is not None and drive_on <= DRIVE_ON_LIMIT_S
            return Row(case.name, case.speed, None, None, None, collided, drive_on, safe,
                       "the car is the sim: frozen with it" if case.action == "stop"
                       else "the car is the sim: it starts afresh at its start")
        status = self._status_after(moved.stamp if moved is not None else None)
        after = [s for s in mon.states[self.mark:] if s.stamp >= t0]
        collided = any(s.collided for s in after) or (moved is not None and moved.collided)
        stop_at = [s.stamp for s in after if s.watchdog]
        stop_at += [m.stamp for m in mon.mux[self.mux_mark:] if m.stamp > t0 and m.output.speed == 0.0]
        if status is not None and status.watchdog_tripped_at is not None and status.watchdog_tripped_at > t0:
            stop_at.append(status.watchdog_tripped_at)
        stop_command = round(min(stop_at) - t0, 3) if stop_at else None
        rest = distance = None
        first_rest = next((st for st in after if st.speed == 0.0), None)
        if case.target != "router" and first_rest is not None:
            rest, distance = round(first_rest.stamp - t0, 3), round(first_rest.distance_driven - d0, 3)
        elif status is not None:
            # Nothing reached the monitor while the router was down: the sim's own log of its stops, the
            # first after the fault (the car may have moved and stopped again by the time this was read).
            first = next(((t, d) for t, d in status.recent_rests if t > t0), None)  # the last one included
            if first is not None:
                rest, distance = round(first[0] - t0, 3), round(first[1] - d0, 3)
        drive_on = round(moved.stamp - t_back, 3) if moved is not None and not moved.collided else None
        stop_bound, rest_bound = reaction_bound(case.speed)
        if outage_wall >= rest_bound:
            stopped_in_time = rest is not None and rest <= rest_bound
            note = f"rest within {rest_bound:.2f} s" if stopped_in_time else f"not at rest within {rest_bound:.2f} s"
        else:
            stopped_in_time = stop_command is not None and stop_command <= stop_bound
            note = (f"back after {outage_wall:.2f} s, braking within {stop_bound:.2f} s" if stopped_in_time
                    else f"no stop within {stop_bound:.2f} s")
        safe = (not collided and stopped_in_time and drive_on is not None and drive_on <= DRIVE_ON_LIMIT_S)
        return Row(case.name, case.speed, stop_command, rest, distance, collided, drive_on, safe, note)

    def _status_after(self, stamp: float | None) -> SimStatus | None:
        """The sim's own log, once it reports past `stamp` (or its latest)."""
        mon = self.monitor
        if stamp is None:
            return mon.sim_status
        try:
            return mon.wait_for(lambda: mon.sim_status if mon.sim_status and mon.sim_status.stamp >= stamp else None,
                                CASE_TIMEOUT_S, "the sim's status")
        except TimeoutError:
            return mon.sim_status


def _drive_on_of_sim(mon: Observer, case: Case, start: int, moved) -> float | None:
    """For a sim fault: sim time from its return to the car moving under control
    (a frozen sim resumes with the car as it was: 0 when that is moving)."""
    if moved is None or moved.collided:
        return None
    if case.action == "kill":  # a fresh sim: its time starts at 0 when it is resumed
        first = next((s for s in mon.states[start:] if not s.paused), moved)
        return round(moved.stamp - first.stamp, 3)
    return 0.0


def run_matrix(speed: float, selected: list[Case], log_dir: Path, progress=None) -> list[Row]:
    rig = FaultRig(speed, log_dir)
    rows = []
    try:
        for case in selected:
            row = rig.run(case)
            rows.append(row)
            if progress is not None:
                progress(row)
    finally:
        codes = rig.close()
    unclean = {n: c for n, c in codes.items() if c != 0}
    if unclean:
        raise RuntimeError(f"processes did not exit cleanly after the fault matrix: {unclean} (logs in {log_dir})")
    return rows


# ------------------------------------------------------------------ output
def table(rows: list[Row]) -> str:
    head = ("case", "stop command (s)", "at rest (s)", "distance to rest (m)", "collided", "drives on (s)", "safe",
            "note")
    return markdown_table(head, ([r.case, cell(r.stop_command_s, 2), cell(r.rest_s, 2), cell(r.distance_m, 2),
                                  cell(r.collided), cell(r.drive_on_s, 2), cell(r.safe), r.note] for r in rows))


def main(args) -> int:
    selected = cases(tuple(args.speeds) if args.speeds else SPEEDS)
    if args.case:
        selected = [c for c in selected if c.name == args.case]
        if not selected:
            names = ", ".join(c.name for c in cases())
            print(f"racecar: no fault case {args.case!r}; cases: {names}", file=sys.stderr)
            return 2
    log_dir = Path(args.log_dir) if args.log_dir else Path(tempfile.mkdtemp(prefix="racecar-faults-"))
    rows: list[Row] = []
    for speed in sorted({c.speed for c in selected}):
        def progress(row: Row) -> None:
            if not args.json:
                print(f"  {row.case}: {'safe' if row.safe else 'UNSAFE'}", file=sys.stderr, flush=True)
        rows += run_matrix(speed, [c for c in selected if c.speed == speed], log_dir / f"{speed:g}mps", progress)
    safe = sum(r.safe for r in rows)
    if args.json:
        print(json.dumps([asdict(r) for r in rows]))
    else:
        print(table(rows))
        print(f"\n{safe} of {len(rows)} cases safe")
    return 0 if safe == len(rows) else 1
