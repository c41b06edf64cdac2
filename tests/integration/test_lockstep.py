"""The lockstep clock through real processes: the same scenario gives the same trajectory, to the
bit, on an idle machine and on one whose every core is kept busy; a service that stops answering
ends the run with its name, not a hang."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.determinism import identical, runs_of
from racecar.evaluation.runner import Clocking
from runtime import keys
from tests.conftest import running_stack, wait_until

ROOT = Path(__file__).resolve().parents[2]
STOP_TIMEOUT_S = 30.0


@pytest.mark.parametrize("name", ["u_course_right.yaml", "straight_wall_cone.yaml"])
def test_a_scenario_gives_the_same_trajectory_idle_and_with_every_core_busy(name):
    runs = runs_of(ROOT / "scenarios" / name, Clocking(lockstep=True), idle=1, loaded=1)
    for run in runs:
        print(f"\n{name}: {run.line()}", end="")
    assert identical(runs), [run.metrics for run in runs]
    assert all(run.metrics["clock"] == "lockstep" and run.metrics["late_commands"] == 0 for run in runs)
    assert not runs[0].metrics["collided"]


def test_a_service_that_stops_answering_ends_the_run_naming_it(tmp_path):
    params = tmp_path / "lockstep.yaml"
    params.write_text("answer_timeout: 1.0\n")
    args = {"sim": ["--clock=lockstep", f"--lockstep-params={params}"]}
    with running_stack(tmp_path / "logs", args=args) as (stack, mon):
        mon.wait_for(lambda: mon.states and mon.states[-1].stamp > 0.5, STOP_TIMEOUT_S, "the run under way")
        stack.freeze("perception")  # alive (its token stays), deaf: as a hung process is
        code = wait_until(lambda: stack.processes["sim"].poll(), STOP_TIMEOUT_S, "the sim to give up")
        status = mon.wait_for(lambda: mon.sim_status if mon.sim_status and mon.sim_status.lockstep_error else None,
                              STOP_TIMEOUT_S,
                              "the sim's last word")
        stack.killed.add("sim")  # it exited on purpose, with its own code
        stack.thaw("perception")
    assert code == 3
    assert "perception has not handled" in status.lockstep_error and "scan" in status.lockstep_error, status
    assert status.paused and status.clock == "lockstep"
    assert "perception has not handled" in (tmp_path / "logs" / "sim.log").read_text()


def test_every_sim_message_of_a_lockstep_run_is_reliable_and_garbage_accounts_change_nothing(tmp_path):
    """The runner's metrics come from the states a monitor hears: in lockstep none may be lost. Bad
    payloads on a service's account key are refused and counted; the run goes on."""
    garbage = [b"", b"{", b'{"service": "perception"}', b'{"service": "perception", "incarnation": "x", '
               b'"sent": {"perception/wall": NaN}, "consumed": {}}', b"\xff" * 64]
    with running_stack(tmp_path / "logs", args={"sim": ["--clock=lockstep", "--end-time=3"]}) as (_stack, mon):
        rogue = mon.node.session.declare_publisher(keys.LOOP_ACK.format(service="perception"))
        for payload in garbage:
            rogue.put(payload)
        status = mon.wait_for(lambda: mon.sim_status if mon.sim_status and mon.sim_status.end_reason else None,
                              STOP_TIMEOUT_S, "the end of the run")
        mon.wait_for(lambda: mon.sim_status.states <= len(mon.states) + 1, STOP_TIMEOUT_S, "every state heard")
        assert mon.sim_control(keys.SIM_PAUSE).message == "already paused"
        invalid = mon.wait_for(lambda: mon.health.get("sim") and mon.health["sim"].counters.get("lockstep/*.invalid"),
                               STOP_TIMEOUT_S, "the sim's count of refused accounts")
        rogue.undeclare()
    assert invalid == len(garbage)
    assert status.end_reason == "time limit" and status.stamp == pytest.approx(3.0)
    stamps = [s.stamp for s in mon.states if not s.paused]
    assert stamps == sorted(stamps) and len(stamps) >= 3.0 * 40 - 1  # a state per scan, in order, none lost


def test_a_tool_listening_to_everything_leaves_a_real_time_car_as_it_is(tmp_path):
    """Only the lockstep sim's token switches the loop's nodes to accounting and reliable sends: a
    recorder or `racecar echo '**'` on a real-time car must not."""
    services = ("sim", "perception", "safety")
    with running_stack(tmp_path / "logs", services=services) as (_stack, mon):
        accounts: list[str] = []
        listener = mon.node.session.declare_subscriber("**", lambda sample: accounts.append(str(sample.key_expr))
                                                       if str(sample.key_expr).startswith("lockstep/") else None)
        mon.wait_for(lambda: mon.states and mon.states[-1].stamp > 1.5, STOP_TIMEOUT_S, "1.5 s of driving")
        listener.undeclare()
        assert "lockstep" not in mon.alive()
    assert accounts == []


@pytest.mark.parametrize("argv", [["scenario", "scenarios/u_course_right.yaml", "--lockstep", "--time-scale", "2"],
                                  ["experiment", "table1", "--lockstep", "--time-scale", "2"],
                                  ["up", "--lockstep", "--time-scale", "2"]])
def test_a_time_scale_with_lockstep_is_refused_at_once(argv):
    result = subprocess.run([sys.executable, "-m", "racecar.cli", *argv], capture_output=True, text=True,
                            timeout=STOP_TIMEOUT_S, cwd=ROOT)
    assert result.returncode == 2
    assert "--time-scale" in result.stderr and "lockstep" in result.stderr, result.stderr
