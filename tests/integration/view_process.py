"""Stopping a `racecar view` process as a user does: SIGINT, then how it ended."""
from __future__ import annotations

import signal
import subprocess

EXIT_TIMEOUT_S = 10.0  # SIGINT to exit: the loop looks every 0.2 s, closing the servers and session takes a moment


def interrupt(view: subprocess.Popen) -> tuple[int | str, str, str]:
    """SIGINT the view (unless it has ended), wait for it; its exit code (or why there is none), stdout, stderr."""
    if view.poll() is None:
        view.send_signal(signal.SIGINT)
    try:
        code: int | str = view.wait(timeout=EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        view.kill()
        code = "killed: no exit within the timeout"
    out, err = view.communicate()
    return code, out, err
