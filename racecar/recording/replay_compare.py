"""`racecar replay FILE --compare`: the recorded scans, odometry, clock and navigation requests
through the *current* perception and safety cores, offline, and where their outputs differ from
the recorded perception/wall and safety/status (a regression check on recorded data).

It handles the inputs as the nodes do (services/perception/node.py, services/safety/node.py):
each output answers one scan and carries its stamp; it is computed with the latest odometry (and,
for safety, navigation request) the node had handled. Which one that was depends on the node's
timing: the sim publishes a scan and its odometry in the same instant, and a node that is still
busy handles them in either order. Perception's output says which it used (`odometry`), so that
one is used here. Safety's does not: the order the recording has them in (the order they reached
the recorder, a client of the same router) is used, and a status computed from another odometry
shows as a difference. A scan the node never handled (a node keeps only the newest unhandled
scan, so a busy node skips one) has no recorded answer and is skipped here too, so perception's
local map sees exactly the scans the node's saw. Pure: no bus; the same file gives the same report.
"""
from __future__ import annotations

import math
from collections import defaultdict, deque
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel

from racecar.recording import bags
from runtime import keys
from runtime.params import (
    CarParams,
    LidarParams,
    ParamError,
    PerceptionParams,
    PredictiveParams,
    SafetyParams,
    ThresholdParams,
    load,
    read_mapping,
    revised,
)
from schemas import Clock, DriveCommand, LaserScan, Odometry, SafetyStatus
from services.perception.estimate import ScanPerception
from services.safety.core import SafetyCore

INPUTS = (keys.SCAN, keys.ODOM, keys.CLOCK, keys.DRIVE_NAV)
OUTPUTS = (keys.WALL, keys.SAFETY_STATUS)
FIRST_STAMPS = 5  # differing stamps listed per output: enough to find them in the file
MISSING = object()  # a field one side has and the other has not


# safety.yaml's names before each policy had a section of its own, by the section each went to: a
# recording made then is read as it was meant.
FLAT_SAFETY = {**{name: "seed" for name in ThresholdParams.model_fields},
               **{name: "predictive" for name in PredictiveParams.model_fields}}


def sectioned_safety(recorded: dict[str, object]) -> dict[str, object]:
    """A recording's safety parameters in safety.yaml's sections (those of an older recording moved there)."""
    out: dict[str, object] = {}
    for name, value in recorded.items():
        section = FLAT_SAFETY.get(name)
        if section is None:
            out[name] = value
        else:
            out.setdefault(section, {})[name] = value  # type: ignore[index]
    return out


@dataclass(frozen=True)
class CompareConfig:
    perception: PerceptionParams
    safety: SafetyParams
    car: CarParams
    notes: tuple[str, ...] = ()  # where each came from, for the report


def configure(summary: bags.Summary, perception_file: Path | None = None, safety_file: Path | None = None,
              car_file: Path | None = None) -> CompareConfig:
    """The packaged parameters, the recording's (its `params/<service>` metadata) on top, and a
    file given on the command line on top of that. ParamError if one does not validate."""
    notes = []
    chosen: dict[str, object] = {}
    for service, model, override in (("perception", PerceptionParams, perception_file),
                                     ("safety", SafetyParams, safety_file)):
        params = load(model)
        recorded = summary.params(service)
        if recorded is not None and model is SafetyParams:
            recorded = sectioned_safety(recorded)
        source = "packaged"
        if recorded is not None:
            try:
                params = revised(params, recorded)
            except ParamError as exc:
                raise ParamError(f"the recording's params/{service} do not validate: {exc}") from None
            source = "the recording's"
        if override is not None:
            try:
                params = revised(params, read_mapping(Path(override)))
            except ParamError as exc:
                raise ParamError(f"{override}: {exc}") from None
            source += f" + {override}"
        notes.append(f"{service} parameters: {source}")
        chosen[service] = params
    return CompareConfig(chosen["perception"], chosen["safety"], load(CarParams, car_file), tuple(notes))


# ----------------------------------------------------------------- the nodes, offline
class SafetyReplay:
    """The safety node's core (services/safety/core.py) off the bus, built on the first scan,
    whose scan_time is the scan period the node would have been configured with."""

    def __init__(self, params: SafetyParams, car: CarParams) -> None:
        self.params, self.car = params, car
        self.core: SafetyCore | None = None
        self.early: dict[type, BaseModel] = {}  # the last odometry and request before the first scan

    def on_odom(self, odom: Odometry) -> None:
        if self.core is None:
            self.early[Odometry] = odom
        else:
            self.core.on_odom(odom)

    def on_nav(self, command: DriveCommand) -> None:
        if self.core is None:
            self.early[DriveCommand] = command
        else:
            self.core.on_nav(command)

    def on_scan(self, scan: LaserScan) -> SafetyStatus:
        if self.core is None:
            period = scan.scan_time if scan.scan_time > 0 else 1.0 / load(LidarParams).rate_hz
            self.core = SafetyCore(self.params, self.car, period)
            if Odometry in self.early:
                self.core.on_odom(self.early[Odometry])
            if DriveCommand in self.early:
                self.core.on_nav(self.early[DriveCommand])
        return self.core.on_scan(scan)

    def on_clock(self, clock: Clock) -> SafetyStatus | None:
        if self.core is None:
            return None
        self.core.jumped_back(clock.stamp)
        return self.core.on_clock(clock.stamp)


# ----------------------------------------------------------------- comparing
def leaves(value: object, path: str = "") -> dict[str, object]:
    """A message's fields as flat `path: value` (lists indexed: `clearance[3].forward`)."""
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for name, item in value.items():
            out.update(leaves(item, f"{path}.{name}" if path else name))
        return out
    if isinstance(value, (list, tuple)):
        out = {}
        for i, item in enumerate(value):
            out.update(leaves(item, f"{path}[{i}]"))
        return out
    return {path: value}


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def differences(recorded: BaseModel, replayed: BaseModel) -> dict[str, float | None]:
    """The fields that differ: their absolute difference where both are numbers, else None."""
    a, b = leaves(recorded.model_dump()), leaves(replayed.model_dump())
    out: dict[str, float | None] = {}
    for path in sorted(a.keys() | b.keys()):
        x, y = a.get(path, MISSING), b.get(path, MISSING)
        if type(x) is type(y) and x == y:
            continue
        out[path] = abs(float(x) - float(y)) if _number(x) and _number(y) else None
    return out


def field_name(path: str) -> str:
    """A leaf's path with its list indices dropped, to total differences per field."""
    out, depth = [], 0
    for char in path:
        if char == "[":
            depth += 1
            out.append("[]")
        elif char == "]":
            depth -= 1
        elif depth == 0:
            out.append(char)
    return "".join(out)


@dataclass
class FieldTally:
    messages: int = 0
    max_abs: float | None = None  # None: never both numbers


@dataclass
class Tally:
    """One output key's comparison."""

    key: str
    recorded: int = 0
    compared: int = 0
    equal: int = 0
    skipped: int = 0  # inputs the node did not answer (no recorded output at their stamp)
    extra: int = 0  # outputs the current core made that the recording has not
    unanswered: int = 0  # recorded outputs with no recorded input (the recording began between them)
    fields: dict[str, FieldTally] = field(default_factory=dict)
    first: list[float] = field(default_factory=list)

    @property
    def different(self) -> int:
        return self.compared - self.equal + self.extra

    def add(self, stamp: float, recorded: BaseModel, replayed: BaseModel) -> None:
        self.compared += 1
        diff = differences(recorded, replayed)
        if not diff:
            self.equal += 1
            return
        if len(self.first) < FIRST_STAMPS:
            self.first.append(stamp)
        seen: set[str] = set()
        for path, amount in diff.items():
            name = field_name(path)
            tally = self.fields.setdefault(name, FieldTally())
            if name not in seen:
                tally.messages += 1
                seen.add(name)
            if amount is not None:
                tally.max_abs = amount if tally.max_abs is None else max(tally.max_abs, amount)


class Expected:
    """The recorded outputs of one key by stamp, in recorded order (a stamp may recur: a restarted sim)."""

    def __init__(self, tally: Tally) -> None:
        self.tally = tally
        self.by_stamp: dict[float, deque[BaseModel]] = defaultdict(deque)

    def add(self, message: BaseModel) -> None:
        self.by_stamp[message.stamp].append(message)
        self.tally.recorded += 1

    def answered(self, stamp: float) -> bool:
        return bool(self.by_stamp.get(stamp))

    def next_at(self, stamp: float) -> BaseModel:
        """The recorded output the next check at `stamp` will be held against."""
        return self.by_stamp[stamp][0]

    def check(self, replayed: BaseModel) -> None:
        pending = self.by_stamp.get(replayed.stamp)
        if not pending:
            self.tally.extra += 1
            if len(self.tally.first) < FIRST_STAMPS:
                self.tally.first.append(replayed.stamp)
            return
        self.tally.add(replayed.stamp, pending.popleft(), replayed)

    def finish(self) -> None:
        self.tally.unanswered = sum(len(q) for q in self.by_stamp.values())


@dataclass
class Comparison:
    tallies: list[Tally]
    undecodable: int
    notes: tuple[str, ...]

    @property
    def equal(self) -> bool:
        return all(t.different == 0 for t in self.tallies)


def compare(summary: bags.Summary, config: CompareConfig) -> Comparison:
    """Every recorded input through the cores; each output checked against the recorded one."""
    present = [key for key in OUTPUTS if key in summary.topics]
    expected = {key: Expected(Tally(key)) for key in present}
    undecodable = 0
    for entry in bags.messages(summary, present):
        if entry.message is None:
            undecodable += 1
        else:
            expected[entry.key].add(entry.message)
    wall = expected.get(keys.WALL)
    status = expected.get(keys.SAFETY_STATUS)
    perception = ScanPerception(config.perception, config.car)
    safety = SafetyReplay(config.safety, config.car)
    for entry in bags.messages(summary, INPUTS, config.car):
        message = entry.message
        if message is None:
            undecodable += 1
        elif entry.key == keys.SCAN:
            for outputs in (wall, status):
                if outputs is not None and not outputs.answered(message.stamp):
                    outputs.tally.skipped += 1
                elif outputs is wall:
                    wall.check(perception.on_scan(message, wall.next_at(message.stamp).odometry))
                elif outputs is status:
                    status.check(safety.on_scan(message))
        elif entry.key == keys.ODOM:
            safety.on_odom(message)
        elif entry.key == keys.DRIVE_NAV:
            safety.on_nav(message)
        elif entry.key == keys.CLOCK and status is not None:
            stale = safety.on_clock(message)
            if stale is not None:
                status.check(stale)
    for outputs in expected.values():
        outputs.finish()
    return Comparison([expected[key].tally for key in present], undecodable, config.notes)


def _amount(value: float | None) -> str:
    if value is None:
        return "-"
    return "0" if value == 0 else f"{value:.3g}" if math.isfinite(value) else str(value)


def report(comparison: Comparison, path: Path) -> str:
    """The comparison as text: per output, counts, the differing fields and the first stamps."""
    lines = [f"compare {path}: the current perception and safety on the recorded inputs",
             *(f"  {note}" for note in comparison.notes)]
    if comparison.undecodable:
        lines.append(f"  {comparison.undecodable} recorded messages did not decode (skipped)")
    for t in comparison.tallies:
        lines.append(f"{t.key}: {t.compared} compared, {t.equal} equal, {t.different} different"
                     + (f" ({t.extra} not in the recording)" if t.extra else "")
                     + f"; {t.skipped} inputs the node did not answer, {t.unanswered} recorded without their input")
        if t.fields:
            width = max(len(name) for name in t.fields)
            lines.append(f"  {'field':<{width}}  messages  max |diff|")
            for name, tally in sorted(t.fields.items()):
                lines.append(f"  {name:<{width}}  {tally.messages:8d}  {_amount(tally.max_abs)}")
        if t.first:
            lines.append("  first differing stamps: " + " ".join(f"{s:.3f}" for s in t.first))
    lines.append("all equal" if comparison.equal else "outputs differ")
    return "\n".join(lines)
