"""Sim time as a node sees it. Time that jumps back means a new simulator (a
restarted sim starts again at 0, like a replayed bag or a reset /clock in ROS):
what a node remembers from the old timeline is void, so it must start over."""
from __future__ import annotations

TIME_EPS = 1e-9  # sim time is kept to the nanosecond: a boundary must not flip on float noise
JUMP_BACK_S = 1e-6  # stamps are kept to the nanosecond: anything earlier than this is a jump, not noise


class SimTime:
    """The latest sim time a node has seen, and whether a stamp jumped back to a new timeline."""

    def __init__(self) -> None:
        self.now: float | None = None  # None until the first stamp

    def update(self, stamp: float) -> bool:
        """Take `stamp` as the latest time; True if time jumped back (start over)."""
        jumped = self.now is not None and stamp < self.now - JUMP_BACK_S
        if self.now is None or jumped or stamp > self.now:
            self.now = stamp
        return jumped
