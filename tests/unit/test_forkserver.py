"""The fork server: its children are the processes `python -m module` would make (argv, environment,
working directory, log, exit codes, signals, their own random state), a child that leaves a Zenoh
session open hangs at exit as an interpreter would, and the server leaves nothing running."""
from __future__ import annotations

import os
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import pytest

from racecar.stack.forkserver import ForkServer

CHILD = textwrap.dedent("""
    import os, random, sys, time
    print("argv", sys.argv[1:], "env", os.environ.get("FORKED_VALUE"), "cwd", os.getcwd(),
          "sid", os.getsid(0) == os.getpid(), "random", random.random(), flush=True)
    if sys.argv[1] == "sleep":
        time.sleep(60)
    if sys.argv[1] == "leak":
        import zenoh
        session = zenoh.open(zenoh.Config())  # never closed: an interpreter hangs at exit on
        subscriber = session.declare_subscriber("leak", lambda sample: None)  # its callback's thread
    if sys.argv[1] == "fail":
        raise RuntimeError("boom")
    raise SystemExit(int(sys.argv[1]) if sys.argv[1].isdigit() else 0)
""")


@pytest.fixture
def server(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    (tmp_path / "forked_child.py").write_text(CHILD)
    monkeypatch.chdir(tmp_path)
    fork_server = ForkServer()
    yield fork_server
    fork_server.close()


def spawn(server: ForkServer, tmp_path: Path, arg: str, log: str = "child.log"):
    env = {"PATH": os.environ["PATH"], "FORKED_VALUE": f"value-{arg}"}
    return server.spawn("forked_child", [arg], env, str(tmp_path / log))


def test_a_child_gets_its_argv_environment_directory_session_and_exit_code(server, tmp_path):
    children = [spawn(server, tmp_path, str(code), f"{code}.log") for code in (0, 3, 7)]
    assert [child.wait(10) for child in children] == [0, 3, 7]
    lines = [(tmp_path / f"{code}.log").read_text().split() for code in (0, 3, 7)]
    for code, words in zip((0, 3, 7), lines):
        assert words[:8] == ["argv", f"['{code}']", "env", f"value-{code}", "cwd", str(tmp_path), "sid", "True"]
    assert len({words[-1] for words in lines}) == 3, "children of one server must not share its random state"


def test_signals_reach_the_child_and_an_uncaught_error_exits_one_with_its_traceback(server, tmp_path):
    sleeper = spawn(server, tmp_path, "sleep", "sleep.log")
    deadline = time.monotonic() + 10
    log = tmp_path / "sleep.log"
    while not (log.exists() and "argv" in log.read_text()) and time.monotonic() < deadline:
        time.sleep(0.02)  # poll interval while the child starts
    with pytest.raises(subprocess.TimeoutExpired):
        sleeper.wait(0.2)
    sleeper.send_signal(signal.SIGTERM)
    assert sleeper.wait(10) == -signal.SIGTERM
    failing = spawn(server, tmp_path, "fail", "fail.log")
    assert failing.wait(10) == 1
    assert "RuntimeError: boom" in (tmp_path / "fail.log").read_text()


def test_a_child_that_leaves_a_session_open_hangs_at_exit_as_an_interpreter_would(server, tmp_path):
    leaking = spawn(server, tmp_path, "leak", "leak.log")
    with pytest.raises(subprocess.TimeoutExpired):
        leaking.wait(3.0)
    leaking.kill()
    assert leaking.wait(10) == -signal.SIGKILL


def test_the_server_exits_when_its_client_closes_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fork_server = ForkServer()
    pid = fork_server._server.pid
    fork_server.close()
    assert fork_server._server.poll() is not None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


CLIENT = textwrap.dedent("""
    import os, sys
    from racecar.stack.forkserver import ForkServer
    child = ForkServer().spawn("forked_child", ["sleep"], {"PATH": os.environ["PATH"]}, "child.log")
    print(child.pid, flush=True)
    sys.stdin.read()  # until killed
""")


def test_a_client_killed_outright_leaves_no_child_running(tmp_path):
    (tmp_path / "forked_child.py").write_text(CHILD)
    (tmp_path / "client.py").write_text(CLIENT)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    client = subprocess.Popen([os.sys.executable, "client.py"], cwd=tmp_path, env=env, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    child = int(client.stdout.readline())
    os.kill(child, 0)  # running
    client.kill()  # no chance to stop its children: the server must
    client.wait(timeout=10)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and Path(f"/proc/{child}").exists() and \
            Path(f"/proc/{child}/stat").read_text().split()[2] != "Z":
        time.sleep(0.05)
    assert not Path(f"/proc/{child}").exists() or Path(f"/proc/{child}/stat").read_text().split()[2] == "Z"
