"""Stopping a process cleanly: SIGINT/SIGTERM as a polled flag, and a service's reasoned failure."""
from __future__ import annotations

import signal


class ServiceFailed(RuntimeError):
    """A service that cannot go on and says why: its process exits with `code` (service_main)."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


class Shutdown:
    """SIGINT/SIGTERM set a flag that every loop polls; nothing else happens in
    the signal handler, so it cannot deadlock against a lock the main thread holds."""

    def __init__(self) -> None:
        self.requested = False
        self.signal_name: str | None = None

    def install(self) -> "Shutdown":
        """Install the SIGINT and SIGTERM handlers; this object, for chaining."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: object) -> None:
        self.requested = True
        self.signal_name = signal.Signals(signum).name

    def request(self) -> None:
        """Ask the loops to stop, as a signal would (no signal name recorded)."""
        self.requested = True
