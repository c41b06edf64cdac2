"""The lockstep clock's barrier (pure): after a scan goes out, the sim steps on only once the
control loop is quiet, that is, every message any of its services published since the last
barrier has been consumed (handled, rejected or dropped) by every one of them that subscribes to
its key, the sim's own drive/out included. The services' accounts (schemas.LoopAck) say what each
has published and consumed; counting, rather than waiting for named answers, covers a stop that
safety sends only when it engages, the mux's re-sent outputs and the follower hearing the mux's
status, with no list of who answers what to keep in step with the services.

Why it is deterministic: a message is consumed before the sim moves on, so nothing lands at a sim
time that depends on the machine; each service pairs its inputs by stamp (runtime/stamped.py); and
a node handles what arrives in arrival order (runtime/bus/inbox.py), while Zenoh delivers one
session's messages at one priority in the order they were sent."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from schemas import LoopAck

SIM = "sim"


@dataclass(frozen=True)
class Shortfall:
    """Who has not yet consumed what the loop sent it."""

    service: str
    key: str
    missing: int
    sent: int = 0  # messages sent on the key since the last barrier

    def __str__(self) -> str:
        return (f"{self.service} has not handled {self.missing} of the {self.sent} message(s) sent on {self.key} "
                f"since the last barrier")


def _zero(service: str, incarnation: str) -> LoopAck:
    return LoopAck(service=service, incarnation=incarnation, sent={}, consumed={})


class LoopBarrier:
    """One car's lockstep barrier: the latest LoopAck of each service of the loop, and the counts at the last barrier,
    from which `shortfall` says who has not yet consumed what was sent since."""

    def __init__(self, services: tuple[str, ...]) -> None:
        self.services = services
        self.latest: dict[str, LoopAck] = {}
        self._base: dict[str, LoopAck] = {}
        self._own_base: tuple[dict[str, int], dict[str, int]] = ({}, {})

    def on_ack(self, ack: LoopAck) -> None:
        """Keep a loop service's account (restarted: its counting starts from zero
        again); others' accounts are ignored."""
        if ack.service not in self.services:
            return  # not part of the loop: a bridge or a tool
        previous = self.latest.get(ack.service)
        if previous is not None and previous.incarnation != ack.incarnation:
            self._base[ack.service] = _zero(ack.service, ack.incarnation)  # restarted: counting from zero again
        self.latest[ack.service] = ack

    def absent(self) -> list[str]:
        """The loop's services that have not given an account yet."""
        return [s for s in self.services if s not in self.latest]

    def begin(self, own_sent: dict[str, int], own_consumed: dict[str, int]) -> None:
        """The loop is quiet: what comes next is the next barrier's."""
        self._base = dict(self.latest)
        self._own_base = (dict(own_sent), dict(own_consumed))

    def shortfall(self, own_sent: dict[str, int], own_consumed: dict[str, int]) -> Shortfall | None:
        """None once the loop is quiet; otherwise the first service (in the loop's order, the sim last)
        that has not consumed everything sent to it since `begin`."""
        absent = self.absent()
        if absent:
            return Shortfall(absent[0], "lockstep/" + absent[0], 1)
        sent: Counter = Counter()
        base_sent, base_consumed = self._own_base
        for key, count in own_sent.items():
            sent[key] += count - base_sent.get(key, 0)
        accounts = []
        for service in self.services:
            ack = self.latest[service]
            base = self._base.get(service) or _zero(service, ack.incarnation)
            for key, count in ack.sent.items():
                sent[key] += count - base.sent.get(key, 0)
            accounts.append((service, ack.consumed, base.consumed))
        accounts.append((SIM, own_consumed, base_consumed))
        for service, consumed, base_consumed in accounts:
            for key, count in consumed.items():
                missing = sent[key] - (count - base_consumed.get(key, 0))
                if missing > 0:
                    return Shortfall(service, key, missing, sent[key])
        return None
