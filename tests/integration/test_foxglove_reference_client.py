"""`racecar view`'s Foxglove server and the protocol's reference client:
@foxglove/ws-protocol's FoxgloveClient (npm) over the `ws` package, in node,
offering its own subprotocol name `foxglove.websocket.v1` (what older Lichtblick,
roslibjs-foxglove and custom dashboards offer too), and again offering the new
name `foxglove.sdk.v1`. Both connect to the same view of a running stack and get
the scan, the transforms and the map with Foxglove's schemas.

The npm packages are installed once into a cache directory (pinned versions,
reused between runs); without node or npm the test is skipped, a failed install fails it."""
from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from racecar.stack.launch import free_port, wait_for_port
from racecar.view.foxglove_live import MAP_TOPIC, SCAN_TOPIC, TF_TOPIC
from racecar.view.subprotocols import LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL
from tests.integration.view_process import interrupt

pytest.importorskip("foxglove")

WS_PROTOCOL_VERSION = "0.8.0"  # @foxglove/ws-protocol: FoxgloveClient, SUPPORTED_SUBPROTOCOL foxglove.websocket.v1
WS_VERSION = "8.18.3"  # the `ws` package: node's WebSocket client for FoxgloveClient
NPM_PACKAGES = {"@foxglove/ws-protocol": WS_PROTOCOL_VERSION, "ws": WS_VERSION}
NPM_CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "racecar-npm"
NPM_INSTALL_TIMEOUT_S = 180.0  # a first install from the registry (six small packages); later runs reuse it
CLIENT_SCRIPT = Path(__file__).with_name("foxglove_ws_client.cjs")
START_TIMEOUT_S = 30.0  # the view's process: Python, zenoh and the sdk imported, the session opened (a loaded machine)
CLIENT_TIMEOUT_S = 20.0  # the client's own deadline: connect, subscribe, one message of each topic (40 Hz, the map)
CLIENT_EXIT_SLACK_S = 10.0  # node's start-up and its clean close, beyond its own deadline
MIN_MESSAGES = 1  # of each topic: the map is sent once per subscription
EXPECTED_SCHEMAS = {SCAN_TOPIC: "foxglove.LaserScan", TF_TOPIC: "foxglove.FrameTransforms", MAP_TOPIC: "foxglove.Grid"}


def _installed(prefix: Path) -> bool:
    for name, version in NPM_PACKAGES.items():
        manifest = prefix / "node_modules" / name / "package.json"
        if not manifest.is_file() or json.loads(manifest.read_text()).get("version") != version:
            return False
    return True


@pytest.fixture(scope="session")
def node_modules() -> Path:
    """The pinned packages' node_modules, installed on first use (under a lock: xdist workers share the cache)."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm run Foxglove's reference client (apt-get install nodejs npm)")
    prefix = NPM_CACHE / "-".join(f"{name.replace('/', '+')}@{version}" for name, version in NPM_PACKAGES.items())
    prefix.mkdir(parents=True, exist_ok=True)
    with open(prefix.parent / f"{prefix.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _installed(prefix):
            specs = [f"{name}@{version}" for name, version in NPM_PACKAGES.items()]
            done = subprocess.run([npm, "install", "--prefix", str(prefix), "--no-audit", "--no-fund",
                                   "--ignore-scripts", *specs],
                                  capture_output=True, text=True, timeout=NPM_INSTALL_TIMEOUT_S)
            if done.returncode != 0 or not _installed(prefix):
                pytest.fail(f"npm install into {prefix} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return prefix / "node_modules"


def start_client(node_modules: Path, url: str, subprotocol: str) -> subprocess.Popen:
    topics = ",".join(EXPECTED_SCHEMAS)
    return subprocess.Popen(["node", str(CLIENT_SCRIPT), url, topics, str(MIN_MESSAGES),
                             str(round(CLIENT_TIMEOUT_S * 1000)), subprotocol],
                            env={**os.environ, "NODE_PATH": str(node_modules)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish_client(client: subprocess.Popen) -> tuple[int | str, dict | None, str]:
    """The client's exit code, its JSON report, its stderr; killed if it outlives its own deadline."""
    try:
        out, err = client.communicate(timeout=CLIENT_TIMEOUT_S + CLIENT_EXIT_SLACK_S)
        code: int | str = client.returncode
    except subprocess.TimeoutExpired:
        client.kill()
        out, err = client.communicate()
        code = "killed: no exit within its deadline"
    lines = out.strip().splitlines()
    return code, json.loads(lines[-1]) if lines else None, err


def test_foxglove_reference_client_connects_with_either_subprotocol_name(stack_factory, node_modules):
    port = free_port()
    with stack_factory() as (stack, _mon):
        view = subprocess.Popen([sys.executable, "-m", "racecar.cli", "view", f"--connect={stack.spec.endpoint}",
                                 f"--foxglove-port={port}", "--no-web"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        clients: dict[str, subprocess.Popen] = {}
        results = {}
        try:
            wait_for_port(f"tcp/127.0.0.1:{port}", START_TIMEOUT_S, view)
            url = f"ws://127.0.0.1:{port}"
            # The old name is the client's default (what it offers when the script is given none).
            clients = {name: start_client(node_modules, url, name) for name in (LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL)}
            results = {name: finish_client(client) for name, client in clients.items()}
        finally:
            for client in clients.values():
                if client.poll() is None:
                    client.kill()
                    client.wait()
            code, _, view_err = interrupt(view)
        assert code == 0, f"racecar view exited {code} on SIGINT:\n{view_err}"
    for offered, (client_code, report, client_err) in results.items():
        print(f"{offered}: exit {client_code}: {json.dumps(report)}")  # shown with -s, or beside a failure
        assert client_code == 0 and report is not None, f"{offered}: exit {client_code}, {report}\n{client_err}"
        assert report["offered"] == offered and report["protocol"] == offered, report  # answered as offered
        assert report["serverInfo"]["name"] == "racecar"
        for topic, schema in EXPECTED_SCHEMAS.items():
            assert report["topics"][topic]["schemaName"] == schema, report
            assert report["topics"][topic]["encoding"] == "protobuf"
            assert report["topics"][topic]["messages"] >= MIN_MESSAGES and report["topics"][topic]["bytes"] > 0
    # Neither client was refused, nor left the sdk a broken connection to complain about.
    for complaint in ("handshake failed", "foxglove front:", "Connection reset without closing handshake"):
        assert complaint not in view_err, view_err[-2000:]
