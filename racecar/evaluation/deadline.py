"""A wait's deadline, fixed or renewed by progress (pure: the caller gives the time)."""
from __future__ import annotations


class Deadline:
    """`timeout_s` from the start; with `stall_s`, renewed to `stall_s` after each change of the watched
    value: a lockstep run goes as fast as the machine lets it, so what fails it is standing still."""

    def __init__(self, now: float, timeout_s: float, stall_s: float | None = None, value: object = None) -> None:
        self.timeout_s, self.stall_s = timeout_s, stall_s
        self.at = now + timeout_s
        self.value = value
        self.renewed = False

    def watch(self, now: float, value: object) -> None:
        """Note the watched value now: a change renews the deadline (when a stall window is set)."""
        if self.stall_s is not None and value != self.value:
            self.value, self.at, self.renewed = value, now + self.stall_s, True

    def remaining(self, now: float) -> float:
        """Seconds left; 0 or less once it has passed."""
        return self.at - now

    def expired_message(self, what: str) -> str:
        """Why the wait for `what` failed."""
        if self.renewed:
            return f"no progress for {self.stall_s} s waiting for {what} (last at {self.value})"
        return f"timed out after {self.timeout_s} s waiting for {what}"
