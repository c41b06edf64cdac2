"""`racecar replay FILE.mcap`: publish a recording's scans, odometry and clock back on the bus on
their recorded timing, like `ros2 bag play`, so perception, the wall follower and safety run
open-loop on recorded data. It stands in for the sim: on an authenticated bus it signs in with
the `replay` role (publishes scan, odom, clock and sim/state; answers sim/map; hears
perception/wall). Reads our recordings (`racecar record`) and ROS 2 MCAP bags (LaserScan on /scan,
Odometry on /odom or /vesc/odom; their stamps become seconds since the bag's first message, and a
Clock at each scan's stamp stands in for our sim's).

What the services compute (their outputs, drive commands, statuses) is never replayed: the live
services on the bus make it again. The sim's ground truth (sim/state: the car's pose) is, when
recorded, so `racecar view` and Foxglove draw the car where it was; and while the replay runs it
answers `sim/map` with the recording's map (its first), unless a sim on the bus answers already
(the live map is then the one in use, and two answers would race).

    racecar replay run.mcap                      # scan, odom, clock and sim/state at the recorded pace
    racecar replay run.mcap --rate 0.5 --keys scan odom
    racecar replay run.mcap --compare            # offline: the current perception and safety vs the recorded

--compare needs no bus: it runs the recorded inputs through the current perception and safety
cores and reports where their outputs differ from the recorded ones; exit 1 if any do.
A file that cannot be read exits 2 with the reason.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import threading
import time
from collections import Counter, defaultdict, deque
from pathlib import Path
from typing import Callable, Iterable, Iterator

import zenoh

from racecar.operate.client import add_client_arguments, open_tool
from racecar.recording import bags
from racecar.screen import LiveLine
from runtime import access, keys
from runtime.bus import Node, Shutdown
from runtime.params import CarParams, LockstepParams, ParamError, load
from schemas import OccupancyMap, WallEstimate, WireError, decode, encode

DEFAULT_KEYS = (keys.SCAN, keys.ODOM, keys.CLOCK)  # the sensors: what the services compute with
# Published by default too when recorded: the sim's ground truth, which only views read (the car's
# pose); no service waits for it, so neither does the replay (see _wait_for_subscribers).
GROUND_TRUTH = (keys.SIM_STATE,)
ROLE = access.REPLAY  # whose credential: replay stands in for the sim (sensors, ground truth, map), hears perception
SIM_CHECK_TIMEOUT_S = 2.0  # asking whether a sim answers sim/map: one does at once, none is known at once
PROGRESS_PERIOD_S = 1.0
SUBSCRIBER_WAIT_S = 5.0  # for the bus to tell us of a subscriber before the first message (then: anyway)
POLL_S = 0.05  # longest sleep between checks of Ctrl-C while waiting
# --lockstep: how long perception may take over one scan before the replay goes on without its
# answer (a dropped scan is never answered): the sim's lockstep `answer_timeout`, as a loaded machine
# can stall a process for seconds; once a scan has gone unanswered, this much until one is answered
# again, so a perception that cannot answer (no access to perception/wall) does not hold every scan.
UNANSWERED_TIMEOUT_S = 2.0
# Zenoh keeps the order of one key's messages but not across keys (a client's callbacks run on
# several threads: measured, 195 of 2000 alternating puts on two keys arrived swapped), so the
# odometry meant to precede a scan is sent at least this long before it: a few scheduling delays.
ODOM_LEAD_S = 0.005
BAD_FILE = 2
DIFFERENT = 1


def positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("replay", help="publish a recording (ours or a ROS 2 bag) back on the bus, "
                                           "or --compare it with the current perception and safety",
                            description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", type=Path, help="an MCAP file (`racecar record`'s or a ROS 2 bag) or a rosbag2 bag's "
                                                "directory (`racecar bag convert`'s, `ros2 bag record -s mcap`'s)")
    parser.add_argument("--rate", type=positive, default=1.0,
                        help="replay speed: recorded seconds per wall second (default %(default)s)")
    parser.add_argument("--keys", nargs="+", metavar="KEY",
                        help=f"which recorded keys to publish (default: {' '.join(DEFAULT_KEYS)}, and "
                             f"{' '.join(GROUND_TRUTH)} if recorded)")
    parser.add_argument("--lockstep", action="store_true",
                        help="after each scan, wait for perception's answer before going on: a replay that "
                             "does not depend on how busy perception is (the replay role may read perception/wall)")
    parser.add_argument("--compare", action="store_true",
                        help="offline: run the recorded inputs through the current perception and safety "
                             "and report where their outputs differ from the recorded ones")
    parser.add_argument("--perception-params", type=Path, help="--compare: a perception parameter file on top")
    parser.add_argument("--safety-params", type=Path,
                        help="--compare: a safety parameter file on top of the recording's")
    parser.add_argument("--car-params", type=Path, help="a car parameter file (default: packaged car.yaml)")
    add_client_arguments(parser, ROLE)
    parser.set_defaults(func=cmd_replay)


def fail(path: Path, reason: object) -> int:
    print(f"racecar replay: {path}: {reason}", file=sys.stderr)
    return BAD_FILE


def cmd_replay(args: argparse.Namespace) -> int:
    try:
        summary = bags.inspect(args.file)
        car = load(CarParams, args.car_params)
    except (bags.RecordingError, ParamError) as exc:
        return fail(args.file, exc)
    if args.compare:
        return cmd_compare(args, summary)
    wanted = args.keys if args.keys is not None else default_keys(summary)
    unknown = [k for k in wanted if not bags.is_ours(k)]
    if unknown:
        return fail(args.file, f"not keys the stack publishes: {' '.join(unknown)}")
    opened = open_tool(args, "replay")
    if isinstance(opened, int):
        return opened
    node, shutdown = opened
    with node:
        try:
            with RecordedMap(node, summary):
                return Player(summary, wanted, args.rate, car, args.lockstep).play(node, shutdown, args.file)
        except bags.RecordingError as exc:  # the file changed under us
            return fail(args.file, exc)


def default_keys(summary: bags.Summary) -> list[str]:
    """The sensors, and the ground truth where the file has it (our recordings; a ROS 2 bag has none)."""
    return [*DEFAULT_KEYS, *(key for key in GROUND_TRUTH if key in summary.topics)]


def map_to_answer(recorded: bags.Entry | None, sim_answers: bool) -> tuple[OccupancyMap | None, str]:
    """The map to answer `sim/map` with (None: answer nothing), and why, in a line."""
    if recorded is None:
        return None, f"no map in the file: {keys.SIM_MAP} not answered (views draw no map)"
    if recorded.message is None:
        return None, f"the recorded map does not decode ({recorded.error}): {keys.SIM_MAP} not answered"
    if sim_answers:
        return None, f"a sim on the bus answers {keys.SIM_MAP}: the replay leaves the map to it"
    occupancy = recorded.message
    return occupancy, (f"answering {keys.SIM_MAP} with the recorded map {occupancy.name!r} "
                       f"({occupancy.width}x{occupancy.height} cells of {occupancy.resolution:g} m)")


class RecordedMap:
    """`sim/map` answered with the recording's map for as long as the replay runs (views ask it of
    the sim, and would draw no map without it): a queryable declared on entering, undeclared on
    leaving (the end of the file, or Ctrl-C/SIGTERM through the node's Shutdown). Not when a sim
    on the bus answers already. One that starts later answers beside it: the asker takes the
    first reply, either map; replaying into a live sim is a conflict of scans already."""

    def __init__(self, node: Node, summary: bags.Summary) -> None:
        self.node, self.summary = node, summary
        self._queryable: zenoh.Queryable | None = None
        self._payload = b""

    def __enter__(self) -> RecordedMap:
        recorded = bags.first_map(self.summary)
        sim_answers = recorded is not None and recorded.message is not None and self._sim_answers()
        occupancy, note = map_to_answer(recorded, sim_answers)
        print(f"racecar replay: {note}", file=sys.stderr)
        if occupancy is not None:
            self._payload = encode(occupancy)  # once: every query is answered with the same bytes
            self._queryable = self.node.session.declare_queryable(self.node.key(keys.SIM_MAP), self._on_query)
        return self

    def _sim_answers(self) -> bool:
        try:
            return self.node.ask(keys.SIM_MAP, None, OccupancyMap, SIM_CHECK_TIMEOUT_S) is not None
        except WireError:
            return True  # something answers, if not with a map: not ours to answer beside it

    def _on_query(self, query: zenoh.Query) -> None:  # a Zenoh thread: the bytes are ready, reply and return
        try:
            query.reply(self.node.key(keys.SIM_MAP), self._payload)  # a payload asks nothing of a map: ignored
        except zenoh.ZError:
            pass  # the session closing under a late query: nobody left to answer

    def __exit__(self, *exc_info: object) -> None:
        if self._queryable is not None:
            self._queryable.undeclare()
            self._queryable = None


def cmd_compare(args: argparse.Namespace, summary: bags.Summary) -> int:
    from racecar.recording import replay_compare

    if not any(key in summary.topics for key in replay_compare.OUTPUTS):
        return fail(args.file, f"no {' or '.join(replay_compare.OUTPUTS)} recorded: nothing to compare")
    try:
        config = replay_compare.configure(summary, args.perception_params, args.safety_params, args.car_params)
        comparison = replay_compare.compare(summary, config)
    except (bags.RecordingError, ParamError) as exc:
        return fail(args.file, exc)
    print(replay_compare.report(comparison, args.file))
    return 0 if comparison.equal else DIFFERENT


def perception_pairing(summary: bags.Summary) -> tuple[dict[float, deque], dict[float, bags.Entry]]:
    """Which odometry the recorded perception handled each scan with (scan stamp -> odometry
    stamps, None: none yet, in order: a stamp may recur), and the odometry by stamp: as recorded,
    or as perception's answer carries it where the recorder missed it (Zenoh drops what a
    congested link cannot take)."""
    pairing: dict[float, deque] = defaultdict(deque)
    odometry: dict[float, bags.Entry] = {}
    carried: dict[float, bags.Entry] = {}
    for entry in bags.messages(summary, (keys.WALL, keys.ODOM)):
        if entry.message is None:
            continue
        if entry.key == keys.WALL:
            used = entry.message.odometry
            pairing[entry.message.stamp].append(used.stamp if used is not None else None)
            if used is not None:
                carried.setdefault(used.stamp, bags.Entry(entry.log_time, keys.ODOM, used))
        else:
            odometry.setdefault(entry.message.stamp, entry)
    return pairing, {**carried, **odometry}


def in_pairing_order(entries: Iterable[bags.Entry], pairing: dict[float, deque],
                     odometry: dict[float, bags.Entry]) -> Iterator[bags.Entry]:
    """The entries with each odometry moved, if need be, so that the last one published before a
    scan is the one the recorded perception handled it with. The sim publishes a scan and its
    odometry in the same instant and a busy node handles them in either order; replayed in this
    order, a node that keeps up pairs them as the recorded one did. An odometry moved earlier
    takes the scan's log time; one the pairing needs again (a node far behind) is sent again."""
    sent: set[float] = set()
    last: float | None = None
    stamps, next_unsent = sorted(odometry), 0  # the odometry in stamp order, and how far it is all out
    for entry in entries:
        message = entry.message
        if entry.key == keys.ODOM and message is not None:
            if message.stamp in sent:
                continue  # went out early, before the scan that needed it
            sent.add(message.stamp)
            last = message.stamp
            yield entry
            continue
        wanted = pairing.get(message.stamp) if entry.key == keys.SCAN and message is not None else None
        if wanted:
            used = wanted.popleft()
            if used is not None and used != last and used in odometry:
                while next_unsent < len(stamps) and stamps[next_unsent] < used:  # earlier ones first
                    stamp = stamps[next_unsent]
                    next_unsent += 1
                    if stamp not in sent:
                        sent.add(stamp)
                        yield dataclasses.replace(odometry[stamp], log_time=entry.log_time)
                sent.add(used)
                last = used
                yield dataclasses.replace(odometry[used], log_time=entry.log_time)
        yield entry


class Pacer:
    """When each message is due on the wall clock: its log time after the first, divided by the
    rate. Messages recorded out of order (a clock stepped back) are due at once."""

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.rate = rate
        self.clock = clock
        self.first_log: int | None = None
        self.started = 0.0  # when the first message was due, moved on by every hold
        self.began = 0.0  # when it was
        self.last_log = 0

    def due(self, log_time: int) -> float:
        if self.first_log is None:
            self.first_log = log_time
            self.started = self.began = self.clock()
        self.last_log = max(self.last_log, log_time)
        return self.started + (log_time - self.first_log) / bags.NS_PER_S / self.rate

    def hold(self, seconds: float) -> None:
        """Everything after is due `seconds` later (the replay waited that long for a node)."""
        if seconds > 0:
            self.started += seconds

    def achieved(self) -> float | None:
        """Recorded seconds per wall second so far."""
        elapsed = self.clock() - self.began
        if self.first_log is None or elapsed <= 0:
            return None
        return (self.last_log - self.first_log) / bags.NS_PER_S / elapsed


class Answers:
    """Perception's answers as they come (their stamps), for --lockstep to wait on."""

    def __init__(self, node: Node) -> None:
        self._cond = threading.Condition()
        self._stamps: set[float] = set()
        self._subscriber = node.session.declare_subscriber(node.key(keys.WALL), self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:  # a Zenoh thread: note the stamp, nothing more
        try:
            stamp = decode(WallEstimate, sample.payload.to_bytes()).stamp
        except WireError:
            return
        with self._cond:
            self._stamps.add(stamp)
            self._cond.notify_all()

    def wait(self, stamp: float, timeout_s: float, shutdown: Shutdown) -> bool:
        """Until perception has answered the scan at `stamp`; False if it did not in time."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while stamp not in self._stamps and not shutdown.requested:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(min(remaining, POLL_S))
            self._stamps.discard(stamp)
            return True

    def close(self) -> None:
        self._subscriber.undeclare()


class Player:
    """The bus side: a publisher per key, the recording paced onto them, a progress line."""

    def __init__(self, summary: bags.Summary, wanted: list[str], rate: float, car: CarParams,
                 lockstep: bool = False) -> None:
        self.summary, self.rate, self.car, self.lockstep = summary, rate, car, lockstep
        self.unanswered = 0
        self.answer_timeout = load(LockstepParams).answer_timeout
        self.wanted = [k for k in wanted if k in summary.topics or (k == keys.CLOCK and summary.kind == bags.CDR)]
        self.missing = [k for k in wanted if k not in self.wanted]
        self.sent: Counter = Counter()
        self.undecodable: Counter = Counter()

    def play(self, node: Node, shutdown: Shutdown, path: Path) -> int:
        publishers = {key: node.publisher(key, keys.message_type(key)) for key in self.wanted}
        total = sum(self.summary.counts[k] for k in self.wanted if k in self.summary.topics)
        if keys.CLOCK in self.wanted and not self.summary.has_clock:
            total += self.summary.counts[keys.SCAN]
        kind = "ROS 2 bag" if self.summary.kind == bags.CDR else "recording"
        print(f"racecar replay: {path} ({kind}, {self.summary.duration_s:.1f} s): {' '.join(self.wanted)} "
              f"at {self.rate:g}x" + (f"; not in the file: {' '.join(self.missing)}" if self.missing else ""),
              file=sys.stderr)
        entries: Iterable[bags.Entry] = bags.messages(self.summary, self.wanted, self.car, time_scale=self.rate)
        if {keys.SCAN, keys.ODOM} <= set(self.wanted) and keys.WALL in self.summary.topics:
            entries = in_pairing_order(entries, *perception_pairing(self.summary))
        answers = Answers(node) if self.lockstep else None
        self._wait_for_subscribers(node, shutdown)
        pacer = Pacer(self.rate)
        next_progress = time.monotonic() + PROGRESS_PERIOD_S
        progress = LiveLine(sys.stderr)
        last_odom = -ODOM_LEAD_S
        missed_last = False  # the last scan went unanswered (--lockstep)
        for entry in entries:
            due = pacer.due(entry.log_time)
            while not shutdown.requested and time.monotonic() < due:
                time.sleep(min(POLL_S, max(due - time.monotonic(), 0.0)))  # pacing, not synchronisation
            if shutdown.requested:
                break
            if entry.message is None:
                self.undecodable[entry.key] += 1
                continue
            if entry.key == keys.SCAN:
                lead = last_odom + ODOM_LEAD_S - time.monotonic()
                if lead > 0:
                    time.sleep(lead)  # ordering across keys, see ODOM_LEAD_S
                    pacer.hold(lead)
            elif entry.key == keys.ODOM:
                last_odom = time.monotonic()
            publishers[entry.key].put(entry.message)
            self.sent[entry.key] += 1
            if answers is not None and entry.key == keys.SCAN:
                timeout = UNANSWERED_TIMEOUT_S if missed_last else self.answer_timeout
                missed_last = not answers.wait(entry.message.stamp, timeout, shutdown)
                if missed_last:
                    self.unanswered += 1
                    if self.unanswered == 1:
                        progress.done()
                        print(f"racecar replay: no answer from perception within {timeout:g} s "
                              "(is it running, and may this role read perception/wall?)", file=sys.stderr)
                pacer.hold(time.monotonic() - due)  # the recorded gaps from here on, not a burst
            if time.monotonic() >= next_progress:
                next_progress += PROGRESS_PERIOD_S
                progress.show(f"replaying {path}: {sum(self.sent.values())}/{total} messages, "
                              f"{(pacer.last_log - pacer.first_log) / bags.NS_PER_S:.1f}/"
                              f"{self.summary.duration_s:.1f} s at {pacer.achieved() or 0.0:.2f}x")
        if answers is not None:
            answers.close()
        achieved = pacer.achieved()
        counts = ", ".join(f"{k} {self.sent[k]}" for k in self.wanted)
        bad = sum(self.undecodable.values())
        progress.done(f"{'stopped' if shutdown.requested else 'replayed'} {path}: {sum(self.sent.values())} sent "
                      f"for {total} recorded ({counts}) at {achieved or 0.0:.2f}x (asked {self.rate:g}x), {bad} "
                      "undecodable"
                      + (f" ({', '.join(f'{k} {n}' for k, n in sorted(self.undecodable.items()))})" if bad else "")
                      + (f", {self.unanswered} scans perception did not answer" if self.lockstep else ""))
        return 0

    def _wait_for_subscribers(self, node, shutdown) -> None:
        """Zenoh sends only where it knows of a subscriber: let the router tell us of them first,
        or the first messages go nowhere."""
        awaited = [key for key in self.wanted if key not in GROUND_TRUTH] or self.wanted
        probes = [node.session.declare_publisher(node.key(key)) for key in awaited]
        deadline = time.monotonic() + SUBSCRIBER_WAIT_S
        try:
            while not shutdown.requested and time.monotonic() < deadline:
                if all(probe.matching_status.matching for probe in probes):
                    return
                time.sleep(POLL_S)  # polling the bus's knowledge, with a deadline
            waiting = [k for k, p in zip(awaited, probes) if not p.matching_status.matching]
            if waiting:
                print(f"racecar replay: no subscriber to {' '.join(waiting)} yet: replaying anyway", file=sys.stderr)
        finally:
            for probe in probes:
                probe.undeclare()
