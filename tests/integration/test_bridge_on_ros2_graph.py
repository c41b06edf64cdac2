"""The ROS 2 bridge on ROS 2's graph: run as a real process on rmw_zenoh's layout, it declares the
liveliness tokens an rmw_zenoh node would (services/ros2_bridge/graph.py), which another session reads
back into the bridge's node, its drive publisher and its subscriptions; and they go when it stops. With
credentials, the router's roles let the bridge declare them and the monitor see them."""
from __future__ import annotations

import threading

import zenoh

from racecar.security.credentials import init
from racecar.stack.launch import ALIVE_TIMEOUT_S, STOP_TIMEOUT_S, Stack, StackSpec, flags
from runtime.access import MONITOR, client_credentials
from runtime.params import Ros2Params, load
from runtime.session import zenoh_config
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, LASER_SCAN, ODOMETRY, Codec
from services.ros2_bridge.graph import (
    DEFAULT_PROFILE,
    ROS_NODE_NAME,
    SENSOR_DATA_PROFILE,
    EntityKind,
    GraphEntity,
    parse_key,
)
from services.ros2_bridge.layout import dds_type_name
from tests.conftest import wait_until

BRIDGE = "ros2_bridge"
PARAMS = load(Ros2Params)
CODEC = Codec(PARAMS.distro)
EVERY_DOMAIN = "@ros2_lv/**"
DOMAIN_0 = f"@ros2_lv/{PARAMS.domain_id}/**"  # what a role's grant names (runtime/access.py ROS2_GRAPH_TOKENS)
TOKENS = 4  # the node, the drive publisher, the scan and odometry subscriptions (no /clock configured)
GET_TIMEOUT_S = 2.0


class GraphWatch:
    """Every @ros2_lv token a liveliness subscriber has seen come (PUT) and go (DELETE), for waits with deadlines."""

    def __init__(self, session: zenoh.Session, key_expr: str) -> None:
        self.live: set[str] = set()
        self.deleted: set[str] = set()
        self._cond = threading.Condition()
        self._sub = session.liveliness().declare_subscriber(key_expr, self._on_sample, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:  # a Zenoh thread
        with self._cond:
            key = str(sample.key_expr)
            if sample.kind == zenoh.SampleKind.PUT:
                self.live.add(key)
            else:
                self.live.discard(key)
                self.deleted.add(key)
            self._cond.notify_all()

    def wait(self, predicate, timeout_s: float, what: str) -> None:
        with self._cond:
            if not self._cond.wait_for(lambda: predicate(self), timeout_s):
                raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}: live {sorted(self.live)}")

    def close(self) -> None:
        self._sub.undeclare()


def tokens_by_kind(keys: set[str]) -> dict[EntityKind, list[GraphEntity]]:
    entities = [parse_key(key) for key in keys]
    return {kind: [e for e in entities if e.kind is kind] for kind in EntityKind}


def check_the_bridges_graph(keys: set[str]) -> None:
    """One node, one drive publisher, one subscription per car topic, all of one session, as configured."""
    by_kind = tokens_by_kind(keys)
    (node,), (drive,) = by_kind[EntityKind.NODE], by_kind[EntityKind.PUBLISHER]
    assert (node.node.name, node.node.namespace, node.node.domain_id) == (ROS_NODE_NAME, "/", PARAMS.domain_id)
    assert drive.topic.name == PARAMS.drive_topic
    assert drive.topic.dds_type == dds_type_name(ACKERMANN_DRIVE_STAMPED)
    assert drive.topic.type_hash == CODEC.type_hash(ACKERMANN_DRIVE_STAMPED) and drive.topic.qos == DEFAULT_PROFILE
    subscriptions = {e.topic.name: e.topic for e in by_kind[EntityKind.SUBSCRIPTION]}
    assert set(subscriptions) == {PARAMS.scan_topic, PARAMS.odom_topic}
    for name, typename in ((PARAMS.scan_topic, LASER_SCAN), (PARAMS.odom_topic, ODOMETRY)):
        topic = subscriptions[name]
        assert (topic.dds_type, topic.type_hash, topic.qos) == (
            dds_type_name(typename), CODEC.type_hash(typename), SENSOR_DATA_PROFILE)
    entities = [parse_key(key) for key in keys]
    assert len({e.node.session_id for e in entities}) == 1  # one Zenoh session: one rmw_zenoh context
    assert sorted(e.entity_id for e in entities) == list(range(TOKENS))
    assert not by_kind[EntityKind.SERVICE] and not by_kind[EntityKind.CLIENT]


def liveliness_keys(session: zenoh.Session, key_expr: str) -> set[str]:
    return {str(reply.ok.key_expr) for reply in session.liveliness().get(key_expr, timeout=GET_TIMEOUT_S)
            if reply.ok is not None}


def run_bridge_and_watch(tmp_path, key_expr: str, credentials: str | None = None) -> dict[str, int | None]:
    """The router and the bridge (rmw_zenoh's layout) as processes; the tokens seen by another session (the
    monitor, with credentials), read back, and gone when the bridge stops (SIGTERM). Every exit code."""
    stack = Stack(StackSpec(services=(BRIDGE,), log_dir=tmp_path, credentials=credentials,
                            args={BRIDGE: flags(layout="rmw_zenoh")}))
    auth, tls = client_credentials(credentials, MONITOR) if credentials else (None, None)
    session = watch = None
    try:
        stack.start()
        session = zenoh.open(zenoh_config("client", connect=(stack.spec.endpoint,), auth=auth, tls=tls))
        watch = GraphWatch(session, key_expr)
        watch.wait(lambda w: len(w.live) >= TOKENS, ALIVE_TIMEOUT_S, "the bridge's tokens")
        seen = set(watch.live)
        check_the_bridges_graph(seen)
        # A query sees what the subscriber saw (asked again while a reply is late on a loaded machine).
        wait_until(lambda: liveliness_keys(session, key_expr) == seen, ALIVE_TIMEOUT_S, "a liveliness query's tokens")
        stack.processes[BRIDGE].terminate()
        watch.wait(lambda w: seen <= w.deleted and not w.live, STOP_TIMEOUT_S, "every token's DELETE")
        assert not liveliness_keys(session, key_expr)
    finally:
        if watch is not None:
            watch.close()
        if session is not None:
            session.close()
        codes = stack.stop()
    return codes


def test_the_bridge_is_a_node_with_its_topics_on_ros2s_graph_and_leaves_it_when_it_stops(tmp_path):
    codes = run_bridge_and_watch(tmp_path, EVERY_DOMAIN)
    assert codes == {BRIDGE: 0, "router": 0}, codes


def test_the_roles_let_the_bridge_join_ros2s_graph_and_the_monitor_see_it(tmp_path):
    credentials = tmp_path / "credentials"
    init(credentials)
    logs = tmp_path / "logs"
    codes = run_bridge_and_watch(logs, DOMAIN_0, str(credentials))
    assert codes == {BRIDGE: 0, "router": 0}, codes
    router_log = (logs / "router.log").read_text()
    assert "roles enforced" in router_log and "refused:" not in router_log, router_log  # nothing of the bridge's
