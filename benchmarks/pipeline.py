"""Scan to actuation through the real stack, against the bare Zenoh floor of the same run.

    python -m benchmarks.pipeline [--seconds S] [--blocks B] [--json]

Starts a router on a free port and the five services (racecar.stack.launch), driving
the `loop` course at the wall follower's default 1 m/s, and a probe (this
process) on the same router that notes the arrival of every `scan`,
`perception/wall`, `drive/nav_0`, `drive/safety` and `drive/out`. A drive
command's stamp is the stamp of the scan it answers (perception stamps its
estimate with the scan's, the wall follower its command with the estimate's,
safety its stop with the scan's, and the mux forwards a command with its
stamp), so the latency of a scan is the first arrival of a command with its
stamp minus the scan's arrival:
  - scan -> drive/out while the wall follower drives (sim -> perception ->
    wall_follower -> mux), counted once the car cruises at the follower's
    velocity (below local_map.max_speed perception adds the local map's arcs,
    whose cost benchmarks.control gives),
  - scan -> drive/safety while the safety controller stops the car (switched
    at run time to the seed's rule with a threshold beyond every wall, so it
    stops on every scan).
The floor is the same topology of bare zenoh-python relays that only forward
bytes (benchmarks/bare_relay.py: a source at the LiDAR's rate, relays chained
as sim -> perception -> wall_follower -> mux and sim -> safety, payloads of
the sizes the stack sent), through the same router to the same probe. Stack
and floor take turns in blocks (the sim paused while the floor runs), so both
see the same load on the machine; the ratio of the two is the figure.

Per stage, from the nodes' own timing counters (runtime/bus/; means per
message over the run): decode (on Zenoh's thread), the inbox hand-off to the
node's thread, compute (the handler's time before the put of the key the
chain goes on, less any earlier put: a status built after the command is not
in it), encode and put of that key; the hop at the probe less all of these is
transport (and what the timers do not see: the Zenoh callback's hand-over,
the router); beside them, the whole handler's CPU time (the status
included).

The services and the router apply host.yaml as they always do
(runtime/host_tuning.py: the CPUs' wake-up latency held, SCHED_FIFO for the
control loop); the floor's relays are scheduled as the processes they stand in
for, and the probe as the router, so the floor runs under the same settings.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import services.safety  # noqa: F401  (registers the safety policies safety.yaml names)
import services.wall_follower  # noqa: F401  (registers the wall followers wall_follower.yaml names)
from benchmarks.bare_relay import HALT, RUN
from racecar.stack.launch import ALIVE_TIMEOUT_S, Stack, StackSpec
from runtime import keys
from runtime.access import SERVICES
from runtime.bus import BusConfig, Node
from runtime.host_tuning import set_scheduling
from runtime.params import HostParams, LidarParams, SafetyParams, WallFollowerParams, load
from schemas import (
    DriveCommand,
    NodeHealth,
    Odometry,
    ParamsReply,
    ParamsUpdate,
    SimControlReply,
    WallEstimate,
    decode,
    encode,
)
from schemas.wire import encode_json

FLOOR = "floor"  # the floor's keys: the stack's, under this prefix
TYPED = "typed"  # the typed floor's keys (benchmarks/typed_relay.py), likewise
QUERY_TIMEOUT_S = 5.0
SETTLE_S = 1.0  # after a switch (resume, the source on, the safety rule), before counting: the chain refills
STOP_SETTLE_S = 1.5  # the seed's rule engaging and the car braking to rest
HEALTH_WAIT_S = 1.5  # a fresh NodeHealth from every node (they report every HEALTH_PERIOD_S = 1 s)
CRUISE_FRACTION = 0.9  # of the follower's velocity: the car is cruising (it accelerates from rest after a stop block)
CRUISE_WAIT_S = 10.0  # deadline for getting up to it
WARM_UP_S = 3.0  # driving before the first block: caches, the pursuit's state, the car up to speed
PERCENTILES = (50, 90, 99)
# The safety controller switched to the seed's rule with a threshold past the LiDAR's range: every scan
# of a walled course has a return within it, so every scan is answered by a stop on drive/safety.
STOP_ALWAYS = {"controller": "seed", "seed": {"threshold": 2 * load(LidarParams).range_max}}
# The chains, as (published key, the key it answers): each hop the probe times.
NAV_CHAIN = (keys.SCAN, keys.WALL, keys.DRIVE_NAV, keys.DRIVE_OUT)
SAFETY_CHAIN = (keys.SCAN, keys.DRIVE_SAFETY)
# Who handles each hop of the chains, and on which key it receives.
HOP_NODES = {keys.WALL: ("perception", keys.SCAN), keys.DRIVE_NAV: ("wall_follower", keys.WALL),
             keys.DRIVE_OUT: ("mux", keys.DRIVE_NAV), keys.DRIVE_SAFETY: ("safety", keys.SCAN)}
PROBED = (keys.SCAN, keys.WALL, keys.DRIVE_NAV, keys.DRIVE_SAFETY, keys.DRIVE_OUT)
STAMP = struct.Struct("<d")  # the floor's payloads start with the stamp
STAGES = ("decode", "inbox", "compute", "encode", "put", "transport", "cpu")  # the per-stage table's columns


# ------------------------------------------------------------------ probe
class Probe:
    """Arrival times (perf_counter ns) and payloads of the probed keys, kept while recording; decoded later,
    so the probe's Zenoh callbacks do nothing but note the time."""

    def __init__(self, node: Node, prefix: str = "") -> None:
        self.recording = False
        self.arrivals: list[tuple[str, int, bytes]] = []
        self._subs = [node.session.declare_subscriber(node.key(prefix + key), self._note(key)) for key in PROBED]

    def _note(self, key: str):
        def on_sample(sample) -> None:
            if self.recording:
                self.arrivals.append((key, time.perf_counter_ns(), sample.payload.to_bytes()))
        return on_sample

    def take(self) -> list[tuple[str, int, bytes]]:
        taken, self.arrivals = self.arrivals, []
        return taken

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()


def stack_stamp(key: str, payload: bytes) -> float:
    return decode(keys.message_type(key), payload).stamp


def floor_stamp(_key: str, payload: bytes) -> float:
    return STAMP.unpack_from(payload)[0]


@dataclass
class Timeline:
    """First arrival (ns) of each stamp on each key, and payload sizes."""

    first: dict[str, dict[float, int]] = field(default_factory=lambda: {k: {} for k in PROBED})
    sizes: dict[str, list[int]] = field(default_factory=lambda: {k: [] for k in PROBED})
    counters: dict[str, dict[str, int]] = field(default_factory=dict)  # the nodes' counters' change over it
    estimates_with_arcs: int = 0  # perception's estimates carrying the local map's arcs (the car below their speed)
    last: dict[str, bytes] = field(default_factory=dict)  # the last payload on each key

    def add(self, arrivals: list[tuple[str, int, bytes]], stamp_of) -> None:
        for key, t, payload in arrivals:
            self.sizes[key].append(len(payload))
            self.first[key].setdefault(stamp_of(key, payload), t)
            self.last[key] = payload

    def latencies_ms(self, start: str, end: str) -> np.ndarray:
        a, b = self.first[start], self.first[end]
        return np.array([(b[s] - a[s]) / 1e6 for s in a if s in b and b[s] >= a[s]])

    def answered(self, start: str, end: str) -> tuple[int, int]:
        return sum(s in self.first[end] for s in self.first[start]), len(self.first[start])

    def count(self, before: dict[str, dict[str, int]], after: dict[str, dict[str, int]]) -> None:
        """Add the change of the nodes' counters from `before` to `after`."""
        for service, counters in after.items():
            mine = self.counters.setdefault(service, {})
            for name, value in counters.items():
                mine[name] = mine.get(name, 0) + value - before.get(service, {}).get(name, 0)

    def size(self, key: str) -> int:
        return int(np.median(self.sizes[key])) if self.sizes[key] else 0


def percentiles(ms: np.ndarray) -> dict[str, float]:
    if len(ms) == 0:
        return {f"p{p}": float("nan") for p in PERCENTILES} | {"samples": 0}
    return {f"p{p}": float(np.percentile(ms, p)) for p in PERCENTILES} | {"mean": float(ms.mean()),
                                                                          "samples": int(len(ms))}


# ----------------------------------------------------------------- stages
def counters_of(health: dict[str, bytes]) -> dict[str, dict[str, int]]:
    return {decode(NodeHealth, payload).service: decode(NodeHealth, payload).counters for payload in health.values()}


def per_message_us(counters: dict[str, dict[str, int]], service: str, total: str, count: str) -> float:
    """Mean µs per message of a node's timing counter `total` (ns) over its `count` (NaN: none counted)."""
    d_total = counters.get(service, {}).get(total, 0)
    d_count = counters.get(service, {}).get(count, 0)
    return d_total / d_count / 1000.0 if d_count > 0 else float("nan")


def node_stages(counters: dict[str, dict[str, int]], published: str) -> dict[str, float]:
    """Mean µs per message of each stage inside the node that publishes `published` (HOP_NODES), from its
    counters: decode, the inbox hand-off, compute, encode and put."""
    service, received = HOP_NODES[published]
    return {
        "decode": per_message_us(counters, service, f"{received}.decode_ns", f"{received}.received"),
        "inbox": per_message_us(counters, service, f"{received}.queue_ns", f"{received}.handled"),
        "compute": per_message_us(counters, service, f"{received}->{published}.compute_ns",
                                  f"{received}->{published}.computed"),
        "encode": per_message_us(counters, service, f"{published}.encode_ns", f"{published}.sent"),
        "put": per_message_us(counters, service, f"{published}.put_ns", f"{published}.sent"),
    }


def stage_means(timeline: Timeline, hops: tuple[str, ...]) -> dict[str, dict[str, float]]:
    """Mean µs per message of each stage of the `hops` (published keys), from the change of the nodes'
    counters over the timeline's blocks."""
    out: dict[str, dict[str, float]] = {}
    hop_ms = hop_means(timeline)
    counters = timeline.counters
    for published in hops:
        service, received = HOP_NODES[published]
        stages = node_stages(counters, published)
        in_node = sum(v for v in stages.values() if np.isfinite(v))
        stages["transport"] = hop_ms.get(published, float("nan")) * 1000.0 - in_node
        stages["cpu"] = per_message_us(counters, service, f"{received}.handle_cpu_ns", f"{received}.handled")
        out[f"{service} ({received} -> {published})"] = stages
    if keys.WALL in hops:  # the chain from the sim
        out["sim (scan)"] = {"encode": per_message_us(counters, "sim", f"{keys.SCAN}.encode_ns", f"{keys.SCAN}.sent"),
                             "put": per_message_us(counters, "sim", f"{keys.SCAN}.put_ns", f"{keys.SCAN}.sent")}
    return out


def hop_means(timeline: Timeline, chains: tuple[tuple[str, ...], ...] = (NAV_CHAIN, SAFETY_CHAIN)
              ) -> dict[str, float]:
    """Mean ms of each hop (its key's arrival minus the previous key's, same stamp) at the probe."""
    hops = {}
    for chain in chains:
        for start, end in zip(chain, chain[1:]):
            ms = timeline.latencies_ms(start, end)
            hops[end] = float(ms.mean()) if len(ms) else float("nan")
    return hops


# ------------------------------------------------------------------- run
class Bench:
    def __init__(self, args: argparse.Namespace, log_dir: Path) -> None:
        self.args = args
        self.log_dir = log_dir
        self.router = Stack(StackSpec(services=(), log_dir=log_dir))
        spec = self.router.spec
        follower = load(WallFollowerParams)
        self.stack = Stack(StackSpec(port=spec.port, start_router=False, log_dir=log_dir, args={
            "sim": ["--paused", f"--map={args.map}"], "wall_follower": [f"--velocity={follower.velocity}"]}))
        self.relays: list[subprocess.Popen] = []
        self.controls: dict[str, object] = {}  # FLOOR, TYPED -> the publisher that runs its source
        self.node: Node | None = None
        self.health: dict[str, bytes] = {}
        self.odometry = b""  # the latest payload, decoded when waited on (the callback stays short)
        self.cruise = CRUISE_FRACTION * follower.velocity

    def _on_odometry(self, sample) -> None:
        self.odometry = sample.payload.to_bytes()

    def speed(self) -> float:
        return decode(Odometry, self.odometry).speed if self.odometry else 0.0

    def fresh_health(self) -> dict[str, dict[str, int]]:
        """The counters of every node's next health report."""
        last = dict(self.health)
        deadline = time.monotonic() + HEALTH_WAIT_S * 2
        while any(self.health.get(key) is payload for key, payload in last.items()):
            if time.monotonic() > deadline:
                raise TimeoutError("no fresh health report from every node")
            time.sleep(0.05)
        return counters_of(self.health)

    def wait_cruising(self) -> None:
        """Until the car drives at the follower's velocity: perception's cruise path, not the local map's
        arcs it adds below their max_speed (the start from rest after a stop block; benchmarks.control has
        their cost)."""
        deadline = time.monotonic() + CRUISE_WAIT_S
        while self.speed() < self.cruise:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the car did not reach {self.cruise:g} m/s within {CRUISE_WAIT_S} s "
                                   f"(at {self.speed():.2f})")
            time.sleep(0.05)

    def start(self) -> None:
        self.router.start()
        self.stack.start()
        # The probe's arrival times are the measure: it is scheduled as the router is, so a busy core
        # does not delay them, for the stack and the floor alike (after starting the stack, whose
        # processes would inherit it; the relays, started later, set their own).
        refused = set_scheduling(load(HostParams).realtime_priority.get("router"))
        if refused is not None:
            print(f"probe: normal scheduling ({refused})", file=sys.stderr)
        self.node = Node("probe", BusConfig(connect=(self.router.spec.endpoint,)), health=False)
        self.node.session.declare_subscriber(self.node.key(keys.HEALTH.format(service="*")),
                                             lambda s: self.health.__setitem__(str(s.key_expr), s.payload.to_bytes()))
        self.node.session.declare_subscriber(self.node.key(keys.ODOM), self._on_odometry)
        self.stack_probe = Probe(self.node)
        self.floor_probe = Probe(self.node, f"{FLOOR}/")
        self.typed_probe = Probe(self.node, f"{TYPED}/")
        deadline = time.monotonic() + ALIVE_TIMEOUT_S
        prefix = self.node.key(keys.ALIVE.format(service=""))
        while True:
            self.stack.check_running()
            replies = self.node.session.liveliness().get(self.node.key(keys.ALIVE.format(service="*")), timeout=2.0)
            alive = {str(r.ok.key_expr)[len(prefix):] for r in replies if r.ok is not None}
            if set(SERVICES) <= alive:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"not alive after {ALIVE_TIMEOUT_S} s: {sorted(set(SERVICES) - alive)}")
            time.sleep(0.2)

    def start_relays(self, sizes: dict[str, int], templates: dict[str, bytes]) -> None:
        """The floors: for each, a source and four relays, one process each, like the stack's. The bare
        floor's carry bytes of the stack's sizes; the typed floor's, messages like the stack's last ones."""
        rate = load(LidarParams).rate_hz

        def bare(key: str) -> str:
            return f"{FLOOR}/{key}"

        def typed(key: str) -> str:
            return f"{TYPED}/{key}"

        template_files = {key: self.log_dir / f"{key.replace('/', '_')}.json" for key in templates}
        for key, payload in templates.items():
            template_files[key].write_bytes(payload)

        def template(key: str) -> list:
            return ["--template", template_files[key]]

        floors = {  # module -> {the service a relay stands in for: its arguments}
            "benchmarks.bare_relay": {
                "sim": ["--pub", bare(keys.SCAN), "--size", sizes[keys.SCAN], "--source-hz", rate,
                        "--control", bare("run")],
                "perception": ["--sub", bare(keys.SCAN), "--pub", bare(keys.WALL), "--size", sizes[keys.WALL]],
                "wall_follower": ["--sub", bare(keys.WALL), "--pub", bare(keys.DRIVE_NAV), "--size",
                                  sizes[keys.DRIVE_NAV]],
                "mux": ["--sub", bare(keys.DRIVE_NAV), "--listen", bare(keys.DRIVE_SAFETY), "--pub",
                        bare(keys.DRIVE_OUT), "--size", sizes[keys.DRIVE_OUT]],
                "safety": ["--sub", bare(keys.SCAN), "--pub", bare(keys.DRIVE_SAFETY), "--size",
                           sizes[keys.DRIVE_SAFETY]],
            },
            "benchmarks.typed_relay": {
                "sim": ["--pub", typed(keys.SCAN), *template(keys.SCAN), "--source-hz", rate,
                        "--control", typed("run")],
                "perception": ["--sub", typed(keys.SCAN), "--pub", typed(keys.WALL), *template(keys.WALL)],
                "wall_follower": ["--sub", typed(keys.WALL), "--pub", typed(keys.DRIVE_NAV),
                                  *template(keys.DRIVE_NAV)],
                "mux": ["--sub", typed(keys.DRIVE_NAV), "--listen", typed(keys.DRIVE_SAFETY), "--pub",
                        typed(keys.DRIVE_OUT), *template(keys.DRIVE_OUT)],
                "safety": ["--sub", typed(keys.SCAN), "--pub", typed(keys.DRIVE_SAFETY),
                           *template(keys.DRIVE_SAFETY)],
            },
        }
        priorities = load(HostParams).realtime_priority
        for module, roles in floors.items():
            for service, role in roles.items():
                if priorities.get(service) is not None:
                    role = [*role, "--realtime-priority", priorities[service]]
                log = open(self.log_dir / f"{module.split('.')[-1]}-{service}.log", "ab")
                self.relays.append(subprocess.Popen(
                    [sys.executable, "-m", module, "--connect", self.router.spec.endpoint, *map(str, role)],
                    stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True))
        self.controls = {prefix: self.node.session.declare_publisher(f"{prefix}/run") for prefix in (FLOOR, TYPED)}
        time.sleep(SETTLE_S)  # the relays' sessions open and their subscriptions reach the router

    def sim(self, key: str) -> None:
        reply = self.node.ask(key, None, SimControlReply, QUERY_TIMEOUT_S)
        if reply is None or not reply.ok:
            raise RuntimeError(f"{key}: {reply.message if reply else 'no reply'}")

    def safety(self, values: dict) -> None:
        reply = self.node.ask(keys.PARAMS_SET.format(service="safety"), ParamsUpdate(values=values), ParamsReply,
                              QUERY_TIMEOUT_S)
        if reply is None or not reply.ok:
            raise RuntimeError(f"safety/params/set: {reply.message if reply else 'no reply'}")

    def record(self, probe: Probe, seconds: float) -> list[tuple[str, int, bytes]]:
        probe.take()
        probe.recording = True
        time.sleep(seconds)
        probe.recording = False
        return probe.take()

    def stack_block(self, timeline: Timeline, seconds: float, stopping: bool) -> None:
        """A block of the stack running, between health reports of it paused (or, driving, of it cruising):
        the change of the nodes' counters over the block is all the block's (nothing flows while the sim
        is paused)."""
        before = counters_of(self.health)
        self.sim(keys.SIM_RESUME)
        if not stopping:
            self.wait_cruising()
            before = self.fresh_health()  # from here on: the counters of the cruise alone
        time.sleep(STOP_SETTLE_S if stopping else SETTLE_S)
        arrivals = self.record(self.stack_probe, seconds)
        self.sim(keys.SIM_PAUSE)
        self.stack.check_running()
        timeline.add(arrivals, stack_stamp)
        timeline.estimates_with_arcs += sum(decode(WallEstimate, payload).clearance is not None
                                            for key, _, payload in arrivals if key == keys.WALL)
        time.sleep(HEALTH_WAIT_S)
        timeline.count(before, counters_of(self.health))

    def floor_block(self, timeline: Timeline, seconds: float, prefix: str = FLOOR) -> None:
        """A block of one floor's source running (the bare floor's, or the typed floor's)."""
        self.controls[prefix].put(RUN)
        time.sleep(SETTLE_S)
        probe = self.floor_probe if prefix == FLOOR else self.typed_probe
        arrivals = self.record(probe, seconds)
        self.controls[prefix].put(HALT)
        timeline.add(arrivals, floor_stamp if prefix == FLOOR else stack_stamp)

    def run(self) -> dict:
        args = self.args
        block_s = args.seconds / args.blocks
        load_start = os.getloadavg()
        self.sim(keys.SIM_RESUME)
        time.sleep(WARM_UP_S)
        self.sim(keys.SIM_PAUSE)
        drive, stop, floor, typed = Timeline(), Timeline(), Timeline(), Timeline()
        time.sleep(HEALTH_WAIT_S)
        for block in range(args.blocks):
            if block > 0:
                self.safety({"controller": load(SafetyParams).controller})  # back to driving
            self.stack_block(drive, block_s, stopping=False)
            if block == 0:  # the floor's payloads are the sizes the stack just sent
                stop_command = DriveCommand(stamp=1.0, speed=0.0, steering_angle=0.0, source="safety")
                sizes = {key: drive.size(key) for key in NAV_CHAIN}
                sizes[keys.DRIVE_SAFETY] = len(encode(stop_command))
                templates = {key: encode_json(decode(keys.message_type(key), drive.last[key])) for key in NAV_CHAIN}
                templates[keys.DRIVE_SAFETY] = encode_json(stop_command)
                self.start_relays(sizes, templates)
            self.floor_block(floor, block_s)
            self.floor_block(typed, block_s, TYPED)
            self.safety(STOP_ALWAYS)
            self.stack_block(stop, block_s, stopping=True)
            self.floor_block(floor, block_s)
            self.floor_block(typed, block_s, TYPED)
        load_end = os.getloadavg()
        hops = hop_means(drive, (NAV_CHAIN,)) | hop_means(stop, (SAFETY_CHAIN,))
        floor_hops = hop_means(floor, (NAV_CHAIN, SAFETY_CHAIN))
        result = {"cores": os.cpu_count(), "load_average_start": load_start, "load_average_end": load_end,
                  "seconds_per_kind": args.seconds, "blocks": args.blocks, "cruise_speed": self.cruise,
                  "payload_bytes": {k: v for k, v in sizes.items()}, "paths": {}}
        for name, (start, end), stack_line in (("scan -> drive/out", (keys.SCAN, keys.DRIVE_OUT), drive),
                                                 ("scan -> drive/safety", (keys.SCAN, keys.DRIVE_SAFETY), stop)):
            s, f = percentiles(stack_line.latencies_ms(start, end)), percentiles(floor.latencies_ms(start, end))
            t = percentiles(typed.latencies_ms(start, end))
            answered, scans = stack_line.answered(start, end)
            result["paths"][name] = {"stack": s, "floor": f, "typed": t, "answered": answered, "scans": scans,
                                     "ratio": {p: s[p] / f[p] for p in s if p != "samples" and f[p] > 0},
                                     "typed_ratio": {p: t[p] / f[p] for p in t if p != "samples" and f[p] > 0}}
        result["hops_ms"] = {"stack": hops, "floor": floor_hops, "typed": hop_means(typed, (NAV_CHAIN, SAFETY_CHAIN))}
        result["estimates"] = {"with_arcs": drive.estimates_with_arcs, "all": len(drive.first[keys.WALL])}
        result["stages_us"] = stage_means(drive, NAV_CHAIN[1:]) | stage_means(stop, SAFETY_CHAIN[1:])
        return result

    def close(self) -> None:
        for relay in self.relays:
            relay.terminate()
        for relay in self.relays:
            try:
                relay.wait(5.0)
            except subprocess.TimeoutExpired:
                relay.kill()
        if self.node is not None:
            self.node.close()
        self.stack.stop()
        self.router.stop()


# ----------------------------------------------------------------- print
def report(result: dict) -> str:
    lines = [f"scan -> actuation through the stack, and the bare Zenoh floor (same router, same run, "
             f"{result['blocks']} blocks of each)",
             f"load average {' '.join(f'{v:.2f}' for v in result['load_average_start'])} at start, "
             f"{' '.join(f'{v:.2f}' for v in result['load_average_end'])} at end, {result['cores']} cores",
             "payloads: " + ", ".join(f"{k} {v} B" for k, v in result["payload_bytes"].items()), "",
             f"{'':<24}{'p50':>9}{'p90':>9}{'p99':>9}{'samples':>9}  (ms)"]
    for name, path in result["paths"].items():
        for kind, label in (("stack", f"{name} stack"), ("floor", "  floor"), ("typed", "  typed floor")):
            p = path[kind]
            lines.append(f"{label:<24}" + "".join(f"{p[f'p{q}']:9.2f}" for q in PERCENTILES) + f"{p['samples']:9d}")
        for ratio, label in (("ratio", "  stack / floor"), ("typed_ratio", "  typed / floor")):
            lines.append(f"{label:<24}" + "".join(f"{path[ratio].get(f'p{q}', float('nan')):8.2f}x"
                                                  for q in PERCENTILES)
                         + (f"   ({path['answered']} of {path['scans']} scans answered)" if ratio == "ratio" else ""))
    lines.append(f"  (driving at {result['cruise_speed']:g} m/s or more; {result['estimates']['with_arcs']} of "
                 f"{result['estimates']['all']} estimates carried the local map's arcs)")
    lines += ["", "per hop at the probe (mean ms): stack / floor / typed floor"]
    hops = result["hops_ms"]
    for key, ms in hops["stack"].items():
        lines.append(f"  -> {key:<20}{ms:8.3f} / {hops['floor'].get(key, float('nan')):.3f}"
                     f" / {hops['typed'].get(key, float('nan')):.3f}")
    lines += ["", "per stage (mean us per message, the nodes' own timers; compute = the handler up to the put;",
              "  transport = the hop less the rest; cpu = the whole handler's CPU time, what it does after the put",
              "  (a status) included)",
              f"  {'node':<46}" + "".join(f"{s:>10}" for s in STAGES)]
    for node, stages in result["stages_us"].items():
        lines.append(f"  {node:<46}" + "".join(f"{stages[s]:10.1f}" if s in stages else f"{'':>10}"
                                               for s in STAGES))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.pipeline", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0,
                        help="seconds of each kind measured (stack driving, stack stopping; the floor twice "
                             "that), split into blocks (default %(default)s)")
    parser.add_argument("--blocks", type=int, default=4, help="turns of each kind (default %(default)s)")
    parser.add_argument("--map", default="builtin:loop", help="the course driven (default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args(argv)
    bench = Bench(args, Path(tempfile.mkdtemp(prefix="racecar-pipeline-")))
    try:
        bench.start()
        result = bench.run()
    finally:
        bench.close()
    print(json.dumps(result) if args.json else report(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
