"""`racecar up --view`: the stack with its live view, whose addresses it prints; both
answer there, and Ctrl-C stops the view with everything else."""
from __future__ import annotations

import queue
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request

UP_S = 90.0  # router, five services and the view on a loaded 2-core machine
STOP_S = 30.0


def test_racecar_up_view_prints_where_to_watch_and_serves_there(tmp_path):
    """Port 0 is any free port, for the views as for the router: the lines say which."""
    up = subprocess.Popen([sys.executable, "-m", "racecar.cli", "up", "--view", "--port=0",
                           "--foxglove-port=0", "--web-port=0", f"--log-dir={tmp_path}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in up.stderr], daemon=True).start()
    announced: list[str] = []
    try:
        deadline = time.monotonic() + UP_S
        while len(announced) < 2 and time.monotonic() < deadline and up.poll() is None:
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                continue
            if line.startswith(("racecar: Foxglove", "racecar: web page")):
                announced.append(line.strip())
        found = re.fullmatch(r"racecar: Foxglove: ws://127\.0\.0\.1:(\d+) \(Foxglove: Open connection → Foxglove "
                             r"WebSocket\)racecar: web page: http://127\.0\.0\.1:(\d+)/", "".join(announced))
        assert found and 0 not in (foxglove := int(found[1]), web := int(found[2])) and foxglove != web, announced
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as page:
            assert page.status == 200 and b"<canvas" in page.read()
    finally:
        up.send_signal(signal.SIGINT)
        code = up.wait(STOP_S)
    assert code == 0
    view_log = (tmp_path / "view.log").read_text()
    assert "handshake failed" not in view_log  # nothing probed the Foxglove port
    assert "closed" in view_log.splitlines()[-1], view_log[-500:]
