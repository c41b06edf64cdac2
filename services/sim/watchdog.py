"""The car-side command watchdog, as the VESC's: with no drive command for
`command_timeout` the motor controller brakes to rest at its braking limit,
whatever happened upstream (a dead mux, a lost router, a frozen process).
Pure: time is whatever the caller passes (the sim's)."""
from __future__ import annotations

from runtime.sim_time import TIME_EPS


class CommandWatchdog:
    """The VESC's command watchdog: engaged (braking) until the first command and again once `timeout` s pass without
    one; it counts its trips."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.last_command_at: float | None = None  # None: no command yet, the car stays at rest
        self.engaged = True
        self.trips = 0  # times it went from fed to braking
        self.tripped_at: float | None = None  # when it last did

    def fresh(self, now: float, stamp: float) -> bool:
        """Whether a command stamped `stamp` is recent enough to obey at `now`: an
        older one (queued across an outage, say) must not move the car, nor one
        from the future (made for a sim that ran before this one restarted)."""
        return -TIME_EPS <= now - stamp <= self.timeout + TIME_EPS

    def feed(self, now: float) -> None:
        """A command obeyed at `now`: the watchdog is fed and lets go."""
        self.last_command_at = now
        self.engaged = False

    def expired(self, now: float) -> bool:
        """True once, at the moment the last command becomes too old."""
        if self.engaged or self.last_command_at is None:
            return False
        if now - self.last_command_at > self.timeout + TIME_EPS:
            self.engaged = True
            self.trips += 1
            self.tripped_at = now
            return True
        return False
