"""What the router's access control refused, read from Zenoh's own log: pure (lines in, refusals out).

Zenoh (eclipse-zenoh 1.10.2) says nothing of a refusal above TRACE, counts none (its admin space's
metrics carry only its build), and writes its log to stdout, not to Python's logging. At TRACE, its
target `zenoh::net::routing::interceptor::access_control` writes, for a client's first message on a key,
the permissions it caches for that key, one line per action, naming the subject it matched:

    <zid> on Interface(lo)+Username(monitor)+Transport(Tcp)+<zid> is unauthorized to Put (ingress) on drive/teleop

and then, for every message it checks against that cache (each one it drops, measured: 20 refused puts,
20 lines):

    Using cached result: <zid> is unauthorized to Put (ingress) on drive/teleop

The first kind is the cache being filled (every action, tried or not); the second is a decision. A
refusal here is a decision to deny a client's message coming in (ingress): what a client sent and was
refused. Egress denials are the roles working as designed (a declaration withheld from a role that may
not hear of it) and are not counted as refusals."""
from __future__ import annotations

import re
from collections import OrderedDict
from dataclasses import dataclass

ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
ACL_DIRECTIVE = f"{ACL_TARGET}=trace"  # the only level at which zenoh 1.10.2 names a refusal
MAX_SESSIONS = 4096  # zid -> user entries kept (oldest forgotten): clients come and go, memory must not grow
MAX_LINE_CHARS = 4096  # a longer line is not zenoh's ACL line; never parsed
UNKNOWN_USER = "?"  # a session whose subject line was not seen (or named no user)
ROLE_SEPARATOR = "."  # a fleet's users are `car1.operator` (runtime/access.py fleet_user)

_ANSI = re.compile(r"\x1b\[[0-9;]*m")  # zenoh colours its log even into a pipe
_DECISION = re.compile(r"(?P<zid>[0-9a-f]+) is (?P<verdict>authorized|unauthorized) to (?P<action>[A-Za-z/ ]+?) "
                       r"\((?P<flow>ingress|egress)\) on (?P<key>\S+)$")
_CACHED = re.compile(r"Using cached result: " + _DECISION.pattern)
_SUBJECT = re.compile(r"(?P<zid>[0-9a-f]+) on (?P<subject>\S+) is (?:authorized|unauthorized) to ")
_USERNAME = re.compile(r"Username\((?P<user>[^)]*)\)")


@dataclass(frozen=True)
class Refusal:
    """A message a client sent and the router's access control dropped."""

    user: str  # the username it authenticated as, UNKNOWN_USER if zenoh did not say
    session: str  # its Zenoh session id
    action: str  # zenoh's name of it: `Put`, `Declare Queryable`, `Liveliness Query`, ...
    key: str  # the key expression, as the client sent it

    @property
    def role(self) -> str:
        """Its role: the user itself, or a fleet user's part after the car (`car1.operator` -> operator)."""
        return self.user.rsplit(ROLE_SEPARATOR, 1)[-1]

    @property
    def action_name(self) -> str:
        """The action as a counter's part: `Declare Queryable` -> declare_queryable."""
        return re.sub(r"[^a-z]+", "_", self.action.lower()).strip("_")


def strip_ansi(line: str) -> str:
    return _ANSI.sub("", line)


class RefusalReader:
    """Zenoh's ACL log lines, one at a time, into refusals; remembers which user each session is."""

    def __init__(self, max_sessions: int = MAX_SESSIONS) -> None:
        self._users: OrderedDict[str, str] = OrderedDict()
        self._max_sessions = max_sessions

    def feed(self, line: str) -> Refusal | None:
        """The refusal this line records, if any; any other line (or garbage) is None, never an error."""
        if len(line) > MAX_LINE_CHARS or ACL_TARGET not in line:
            return None
        if "Using cached result" in line and "unauthorized" not in line:
            return None  # the common line by far, an allowed message: spared the regexes
        text = strip_ansi(line).rstrip()
        cached = _CACHED.search(text)
        if cached is None:
            subject = _SUBJECT.search(text)
            if subject is not None:
                self._remember(subject["zid"], subject["subject"])
            return None
        if cached["verdict"] != "unauthorized" or cached["flow"] != "ingress":
            return None
        zid = cached["zid"]
        return Refusal(user=self._users.get(zid, UNKNOWN_USER), session=zid, action=cached["action"],
                       key=cached["key"])

    def _remember(self, zid: str, subject: str) -> None:
        named = _USERNAME.search(subject)
        self._users[zid] = named["user"] if named and named["user"] else UNKNOWN_USER
        self._users.move_to_end(zid)
        while len(self._users) > self._max_sessions:
            self._users.popitem(last=False)


def refusal_counters(refusal: Refusal) -> tuple[tuple[str, int], ...]:
    """The health counters one refusal adds to: the total and one per user and action (a user's name comes from
    the router's dictionary, an action from zenoh's few, so their number is bounded; keys are not: only logged)."""
    return (("acl.refused", 1), (f"acl.refused.{refusal.user}.{refusal.action_name}", 1))


class LogFolding:
    """Which refusals to log: the first of each (user, action, key) at once, then at most one line per
    `every_s` for it with how many came meanwhile, so a client hammering a denied key cannot flood the log.
    At most `max_kinds` kinds are tracked; beyond that, the rest share one."""

    OTHERS = ("*", "*", "*")

    def __init__(self, every_s: float, max_kinds: int = MAX_SESSIONS) -> None:
        self.every_s = every_s
        self.max_kinds = max_kinds
        self._kinds: dict[tuple[str, str, str], list[float | int]] = {}  # kind -> [last logged at, unlogged count]

    def due(self, refusal: Refusal, now: float) -> int:
        """How many refusals of its kind this line reports (0: do not log it now)."""
        kind = (refusal.user, refusal.action, refusal.key)
        if kind not in self._kinds and len(self._kinds) >= self.max_kinds:
            kind = self.OTHERS
        entry = self._kinds.setdefault(kind, [now - self.every_s, 0])
        entry[1] += 1
        if now - entry[0] < self.every_s:
            return 0
        count = int(entry[1])
        entry[0], entry[1] = now, 0
        return count
