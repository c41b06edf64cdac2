"""A fork server: one process that imports the stack's modules once and forks every service from
that warm state, so starting a stack costs a fork per process instead of an interpreter and its
imports (zenoh, numpy, pydantic, numba's kernels: 0.3-0.9 s of CPU each, 2.5 s for a stack on two
cores). Experiments and the tests start hundreds of stacks; multiprocessing's forkserver is the
model, with each child a separate OS process in a session of its own, as `subprocess` would make it.

The server never opens a Zenoh session (a session opened before a fork is dead in the child), and
exits when its client's socket closes, so it outlives no one; a client killed outright (SIGKILL, its
Ray worker gone) leaves its children to the server, which stops them before it exits. Children are the server's, so it
reports their exit codes; `ForkedProcess` answers the part of `subprocess.Popen` the launcher uses.
"""
from __future__ import annotations

import atexit
import builtins
import importlib
import importlib.util
import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
import types

# The modules every stack process imports (racecar.stack.launch SERVICES and the router); others still
# run, importing what they need in the child.
PRELOAD = ("zenoh", "numpy", "pydantic", "yaml", "runtime.bus", "services.sim.node", "services.perception.node",
           "services.wall_follower.node", "services.safety.node", "services.mux.node", "racecar.stack.router")
DISABLE_ENV = "RACECAR_FORKSERVER"  # "0": exec a fresh interpreter per process, as before (debugging)
ORPHAN_STOP_S = 5.0  # a service's own shutdown on SIGTERM (closing its Zenoh session) takes well under this
ORPHAN_POLL_S = 0.05  # how often the server looks whether they have gone
SERVER_START_TIMEOUT_S = 60.0  # the preload compiles numba's kernels on a fresh install (racecar.stack.compile_kernels)


class ForkServerError(RuntimeError):
    pass


# ---------------------------------------------------------------- the server process
class _ChildExit(BaseException):
    """Unwinds a forked child out of the server's loop, to exit there (_exit_as_an_interpreter_does)."""

    def __init__(self, code: int) -> None:
        self.code = code


def _child(request: dict, closing: list) -> int:
    """In the forked child: become the process `python -m module args` would be and run it."""
    try:
        signal.set_wakeup_fd(-1)
        for sig in (signal.SIGCHLD, signal.SIGINT):
            signal.signal(sig, signal.SIG_DFL if sig == signal.SIGCHLD else signal.default_int_handler)
        for held in closing:  # the server's: not the child's to hold
            held.close()
        os.setsid()
        out = os.open(request["log"] or os.devnull, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(out, 1)
        os.dup2(out, 2)
        os.close(out)
        os.close(null)
        if sys.stdout is not None:
            sys.stdout.reconfigure(write_through=True)  # PYTHONUNBUFFERED, which the server read before
        os.environ.clear()
        os.environ.update(request["env"])
        os.chdir(request["cwd"])
        _reseed()
        sys.path[0] = request["cwd"]  # as `python -m` puts its working directory first
        sys.argv = [request["module"], *request["args"]]
        try:
            _run_as_main(request["module"])
        except SystemExit as exc:
            if exc.code is None or isinstance(exc.code, int):
                return exc.code or 0
            print(exc.code, file=sys.stderr)
            return 1
        return 0
    except BaseException:  # noqa: BLE001 - a child must never return into the server's loop
        traceback.print_exc()
        return 1


def _run_as_main(name: str) -> None:
    """What `python -m name` does: the module (a package's __main__) run as a fresh __main__ that
    stays in sys.modules, so what it holds at exit it holds until the end, as in any interpreter."""
    spec = importlib.util.find_spec(name)
    if spec is None:
        raise ImportError(f"No module named {name}")
    if spec.submodule_search_locations is not None:
        name = f"{name}.__main__"
        spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ImportError(f"No module named {name}")
    main = types.ModuleType("__main__")
    main.__dict__.update(__spec__=spec, __file__=spec.origin, __loader__=spec.loader, __package__=spec.parent,
                         __builtins__=builtins)
    sys.modules["__main__"] = main
    sys.argv[0] = spec.origin or name
    exec(spec.loader.get_code(name), main.__dict__)  # noqa: S102 - the module's own code, as -m runs it


def _exit_as_an_interpreter_does(code: int) -> None:
    """Join the non-daemon threads and run the atexit handlers, as interpreter finalisation does
    first (so a service that leaves its Zenoh session open hangs here as it would anywhere: the
    session's thread is never joined), then exit without tearing the modules down, which costs
    0.1-0.2 s of CPU a process and nothing else: the modules are the server's preloaded ones."""
    try:
        threading._shutdown()  # type: ignore[attr-defined]  # what Py_FinalizeEx calls first
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
        os._exit(code)


def _reseed() -> None:
    """Children of one server would otherwise share its random state (a fresh process seeds its own)."""
    import random
    random.seed()
    if "numpy" in sys.modules:
        sys.modules["numpy"].random.seed()


def _serve(sock: socket.socket) -> None:
    wake_r, wake_w = socket.socketpair()
    wake_r.setblocking(False)
    wake_w.setblocking(False)
    signal.set_wakeup_fd(wake_w.fileno())
    signal.signal(signal.SIGCHLD, lambda *_: None)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the client stops the children and then us (EOF)
    selector = selectors.DefaultSelector()
    selector.register(sock, selectors.EVENT_READ)
    selector.register(wake_r, selectors.EVENT_READ)
    buffered = b""
    children: set[int] = set()

    def send(message: dict) -> None:
        sock.sendall((json.dumps(message) + "\n").encode())

    def reap() -> None:
        while True:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                return
            children.discard(pid)
            send({"exited": pid, "code": os.waitstatus_to_exitcode(status)})

    while True:
        for key, _ in selector.select():
            if key.fileobj is wake_r:
                try:
                    while wake_r.recv(512):
                        pass
                except BlockingIOError:
                    pass
                reap()
                continue
            chunk = sock.recv(65536)
            if not chunk:  # the client is gone: so are we, and whatever it did not stop (it was killed)
                _stop_orphans(children)
                return
            buffered += chunk
            while b"\n" in buffered:
                line, buffered = buffered.split(b"\n", 1)
                request = json.loads(line)
                pid = os.fork()
                if pid == 0:
                    raise _ChildExit(_child(request, [selector, sock, wake_r, wake_w]))
                children.add(pid)
                send({"id": request["id"], "pid": pid})
        reap()


def _stop_orphans(children: set[int]) -> None:
    """The children a killed client left running: SIGTERM to each one's session (it may have started
    processes of its own), SIGKILL to what is left after ORPHAN_STOP_S; each reaped."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in list(children):
            try:
                os.killpg(pid, sig)
            except (ProcessLookupError, PermissionError):
                pass
        deadline = time.monotonic() + ORPHAN_STOP_S
        while children and time.monotonic() < deadline:
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                time.sleep(ORPHAN_POLL_S)
            else:
                children.discard(pid)


def server_main(fd: int) -> None:
    sock = socket.socket(fileno=fd)
    for name in PRELOAD:
        importlib.import_module(name)
    sock.sendall(b'{"ready": true}\n')
    try:
        _serve(sock)
    except _ChildExit as child:  # in a child, not the server: the child's own exit
        _exit_as_an_interpreter_does(child.code)
    except (BrokenPipeError, ConnectionResetError):
        pass


# ---------------------------------------------------------------- the client side
class ForkedProcess:
    """A child of the fork server, with the `subprocess.Popen` calls the launcher makes."""

    def __init__(self, pid: int, args: list[str]) -> None:
        self.pid = pid
        self.args = args
        self.returncode: int | None = None
        self._exited = threading.Event()

    def _set_exit(self, code: int) -> None:
        self.returncode = code
        self._exited.set()

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if not self._exited.wait(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, sig: int) -> None:
        if self.returncode is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:  # exited; its code is on its way
                pass

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class ForkServer:
    """The client: starts the server (an interpreter of its own, before any Zenoh session of ours
    matters), asks it for processes, and hears their exits on a reader thread."""

    def __init__(self) -> None:
        ours, theirs = socket.socketpair()
        self._server = subprocess.Popen([sys.executable, "-m", "racecar.stack.forkserver", str(theirs.fileno())],
                                        pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                                        start_new_session=True)
        theirs.close()
        self._sock = ours
        self._lock = threading.Lock()
        self._next_id = 0
        self._pending: dict[int, tuple[threading.Event, list]] = {}
        self._children: dict[int, ForkedProcess] = {}
        self._early_exits: dict[int, int] = {}  # exits heard before the pid's reply was handled
        self._ready = threading.Event()
        self._closed = False
        self._reader = threading.Thread(target=self._read, name="forkserver", daemon=True)
        self._reader.start()
        if not self._ready.wait(SERVER_START_TIMEOUT_S) or self._server.poll() is not None:
            self.close()
            raise ForkServerError("the fork server did not start (its imports failed?)")

    def _read(self) -> None:
        stream = self._sock.makefile("r", encoding="utf-8")
        for line in stream:
            message = json.loads(line)
            with self._lock:
                if "ready" in message:
                    self._ready.set()
                elif "exited" in message:
                    child = self._children.pop(message["exited"], None)
                    if child is None:
                        self._early_exits[message["exited"]] = message["code"]
                    else:
                        child._set_exit(message["code"])
                else:
                    event, slot = self._pending.pop(message["id"])
                    slot.append(message)
                    event.set()
        with self._lock:  # the server is gone: nobody will report these children again
            for event, slot in self._pending.values():
                slot.append({"error": "the fork server exited"})
                event.set()
            self._pending.clear()

    def spawn(self, module: str, args: list[str], env: dict[str, str], log: str | None) -> ForkedProcess:
        with self._lock:
            if self._closed:
                raise ForkServerError("the fork server is closed")
            self._next_id += 1
            request_id = self._next_id
            event, slot = threading.Event(), []
            self._pending[request_id] = (event, slot)
        request = {"id": request_id, "module": module, "args": args, "env": env, "log": log, "cwd": os.getcwd()}
        self._sock.sendall((json.dumps(request) + "\n").encode())
        if not event.wait(SERVER_START_TIMEOUT_S) or "pid" not in slot[0]:
            raise ForkServerError(f"the fork server did not start {module}: {slot[0] if slot else 'no answer'}")
        process = ForkedProcess(slot[0]["pid"], [sys.executable, "-m", module, *args])
        with self._lock:
            if process.pid in self._early_exits:
                process._set_exit(self._early_exits.pop(process.pid))
            else:
                self._children[process.pid] = process
        return process

    @property
    def alive(self) -> bool:
        return not self._closed and self._server.poll() is None

    def close(self) -> None:
        self._closed = True
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()
        try:
            self._server.wait(5.0)
        except subprocess.TimeoutExpired:
            self._server.kill()
            self._server.wait()


_shared: ForkServer | None = None
_shared_lock = threading.Lock()


def enabled() -> bool:
    return os.environ.get(DISABLE_ENV, "1") != "0"


def shared() -> ForkServer:
    """This process's fork server, started on first use and closed at exit."""
    global _shared
    with _shared_lock:
        if _shared is None or not _shared.alive:
            _shared = ForkServer()
            atexit.register(_shared.close)
        return _shared


if __name__ == "__main__":
    server_main(int(sys.argv[1]))
