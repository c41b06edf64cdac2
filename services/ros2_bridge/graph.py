"""The bridge on ROS 2's graph: the liveliness tokens rmw_zenoh declares for a node and for each of its
publishers and subscriptions, so that `ros2 node list` and `ros2 topic list` on an rmw_zenoh machine show
the bridge. Pure: keys built and parsed here, declared by node.py. The tokens' format, rmw_zenoh_cpp's of
the Jazzy branch: docs/operating/real-car.md."""
from __future__ import annotations

import enum
from dataclasses import dataclass

from runtime.params import Ros2Params
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec
from services.ros2_bridge.layout import dds_type_name

ADMIN_SPACE = "@ros2_lv"  # liveliness_utils.cpp ADMIN_SPACE: a verbatim chunk, never matched by `*` or `**`
SLASH_REPLACEMENT = "%"  # liveliness_utils.cpp SLASH_REPLACEMENT
QOS_DELIMITER = ":"  # between the QoS policies (liveliness_utils.cpp QOS_DELIMITER)
QOS_COMPONENT_DELIMITER = ","  # within one policy (liveliness_utils.cpp QOS_COMPONENT_DELIMITER)
NODE_PARTS = 9  # a node token's parts, admin space to node name (KeyexprIndex::NodeName + 1)
ENTITY_PARTS = 13  # a publisher's, subscription's, service's or client's (KeyexprIndex::TopicQoS + 1)
QOS_POLICIES = 6  # reliability, durability, history, deadline, lifespan, liveliness
QOS_COMPONENTS = (1, 1, 2, 2, 2, 3)  # numbers in each policy, in that order
ROOT = "/"  # rcl's root namespace, and the enclave of a node without SROS
ROS_NODE_NAME = "racecar_bridge"  # ours: what `ros2 node list` shows, /racecar_bridge


class EntityKind(str, enum.Enum):
    """liveliness_utils.cpp NODE_STR, PUB_STR, SUB_STR, SRV_STR, CLI_STR."""

    NODE = "NN"
    PUBLISHER = "MP"
    SUBSCRIPTION = "MS"
    SERVICE = "SS"
    CLIENT = "SC"


# rmw/types.h enum values, as qos_to_keyexpr writes them.
RELIABLE, BEST_EFFORT = 1, 2  # rmw_qos_reliability_policy_e
TRANSIENT_LOCAL, VOLATILE = 1, 2  # rmw_qos_durability_policy_e
KEEP_LAST, KEEP_ALL = 1, 2  # rmw_qos_history_policy_e


@dataclass(frozen=True)
class RosQos:
    """The policies the bridge sets; deadline, lifespan and liveliness stay rmw_zenoh's defaults (infinite,
    infinite, automatic), so their fields are empty."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = KEEP_LAST
    depth: int = 10


# rmw_zenoh_cpp/src/detail/qos.cpp: RMW_ZENOH_DEFAULT_{RELIABILITY,DURABILITY,HISTORY,HISTORY_DEPTH}.
RMW_ZENOH_DEFAULT = RosQos(reliability=RELIABLE, durability=VOLATILE, history=KEEP_LAST, depth=42)
# rmw/qos_profiles.h rmw_qos_profile_default (rclcpp's `create_publisher(topic, 10)`): the car's drive
# input is a command stream its own nodes subscribe to with this profile.
DEFAULT_PROFILE = RosQos(reliability=RELIABLE, durability=VOLATILE, history=KEEP_LAST, depth=10)
# rmw/qos_profiles.h rmw_qos_profile_sensor_data: what a LiDAR or odometry driver's readers use; a best-effort
# subscription matches both reliable and best-effort publishers (ROS 2's QoS compatibility rules).
SENSOR_DATA_PROFILE = RosQos(reliability=BEST_EFFORT, durability=VOLATILE, history=KEEP_LAST, depth=5)


def qos_to_keyexpr(qos: RosQos) -> str:
    """liveliness_utils.cpp qos_to_keyexpr: a field only where it differs from rmw_zenoh's default."""
    def field(value: int, default: int) -> str:
        return "" if value == default else str(value)

    d = RMW_ZENOH_DEFAULT
    history = QOS_COMPONENT_DELIMITER.join((field(qos.history, d.history), field(qos.depth, d.depth)))
    unset_duration = QOS_COMPONENT_DELIMITER  # seconds and nanoseconds both at the default (infinite)
    liveliness = QOS_COMPONENT_DELIMITER * 2  # automatic, with an infinite lease
    return QOS_DELIMITER.join((field(qos.reliability, d.reliability), field(qos.durability, d.durability), history,
                               unset_duration, unset_duration, liveliness))


def keyexpr_to_qos(text: str) -> RosQos:
    """liveliness_utils.cpp keyexpr_to_qos for the four policies RosQos holds; ValueError if `text` is not
    six policies of numbers (or empty fields), or sets a deadline, lifespan or liveliness of its own."""
    policies = text.split(QOS_DELIMITER)
    if len(policies) != QOS_POLICIES:
        raise ValueError(f"QoS {text!r}: {len(policies)} policies, not {QOS_POLICIES}")
    fields = [policy.split(QOS_COMPONENT_DELIMITER) for policy in policies]
    if [len(f) for f in fields] != list(QOS_COMPONENTS):
        raise ValueError(f"QoS {text!r}: not reliability:durability:history,depth:deadline:lifespan:liveliness")
    if any(value and not value.isdigit() for f in fields for value in f):
        raise ValueError(f"QoS {text!r}: a field that is not a number")
    if any(value for f in fields[3:] for value in f):
        raise ValueError(f"QoS {text!r}: a deadline, lifespan or liveliness other than rmw_zenoh's default")
    d = RMW_ZENOH_DEFAULT

    def number(value: str, default: int) -> int:
        return int(value) if value else default

    return RosQos(reliability=number(fields[0][0], d.reliability), durability=number(fields[1][0], d.durability),
                  history=number(fields[2][0], d.history), depth=number(fields[2][1], d.depth))


def mangle(name: str) -> str:
    """liveliness_utils.cpp mangle_name: each `/` to `%`; an empty name (a part rcl never leaves empty,
    and a Zenoh key cannot have) as `%` too."""
    return name.replace("/", SLASH_REPLACEMENT) or SLASH_REPLACEMENT


def demangle(part: str) -> str:
    """liveliness_utils.cpp demangle_name: each `%` back to `/`."""
    return part.replace(SLASH_REPLACEMENT, "/")


@dataclass(frozen=True)
class RosNode:
    """A node in one Zenoh session (rmw_zenoh's context): `node_id` is its id in that context."""

    domain_id: int
    session_id: str  # the Zenoh session id as Zenoh prints it (lower-case hex)
    name: str
    namespace: str = ROOT
    enclave: str = ROOT
    node_id: int = 0


@dataclass(frozen=True)
class RosTopic:
    """A publisher's or subscription's topic: its fully qualified name, DDS type name and type hash."""

    name: str
    dds_type: str
    type_hash: str
    qos: RosQos


@dataclass(frozen=True)
class GraphEntity:
    """One liveliness token read back: what rmw_zenoh's graph cache makes of it."""

    node: RosNode
    entity_id: int
    kind: EntityKind
    topic: RosTopic | None = None


def node_key(node: RosNode) -> str:
    """The node's token (NN): its own id stands in both id places."""
    return "/".join((ADMIN_SPACE, str(node.domain_id), node.session_id, str(node.node_id), str(node.node_id),
                     EntityKind.NODE.value, mangle(node.enclave), mangle(node.namespace), mangle(node.name)))


def entity_key(node: RosNode, entity_id: int, kind: EntityKind, topic: RosTopic) -> str:
    """A publisher's, subscription's, service's or client's token."""
    if kind is EntityKind.NODE:
        raise ValueError("a node's token is node_key's")
    return "/".join((ADMIN_SPACE, str(node.domain_id), node.session_id, str(node.node_id), str(entity_id), kind.value,
                     mangle(node.enclave), mangle(node.namespace), mangle(node.name), mangle(topic.name),
                     mangle(topic.dds_type), mangle(topic.type_hash), qos_to_keyexpr(topic.qos)))


def parse_key(key: str) -> GraphEntity:
    """A token's key back into its fields, as liveliness_utils.cpp Entity::make(keyexpr) reads it;
    ValueError for anything else (bad input from the bus: never trusted)."""
    parts = key.split("/")
    if parts[0] != ADMIN_SPACE:
        raise ValueError(f"{key!r}: not under {ADMIN_SPACE}")
    if len(parts) not in (NODE_PARTS, ENTITY_PARTS) or not all(parts):
        raise ValueError(f"{key!r}: {len(parts)} parts (or an empty one), not {NODE_PARTS} or {ENTITY_PARTS}")
    domain, session_id, node_id, entity_id, kind_text = parts[1:6]
    if not (domain.isdigit() and node_id.isdigit() and entity_id.isdigit()):
        raise ValueError(f"{key!r}: domain, node and entity ids must be numbers")
    try:
        kind = EntityKind(kind_text)
    except ValueError:
        raise ValueError(f"{key!r}: unknown entity kind {kind_text!r}") from None
    if (kind is EntityKind.NODE) != (len(parts) == NODE_PARTS):
        raise ValueError(f"{key!r}: a {kind.name.lower()} token of {len(parts)} parts")
    node = RosNode(domain_id=int(domain), session_id=session_id, node_id=int(node_id), enclave=demangle(parts[6]),
                   namespace=demangle(parts[7]), name=demangle(parts[8]))
    topic = None
    if kind is not EntityKind.NODE:
        topic = RosTopic(name=demangle(parts[9]), dds_type=demangle(parts[10]), type_hash=demangle(parts[11]),
                         qos=keyexpr_to_qos(parts[12]))
    return GraphEntity(node=node, entity_id=int(entity_id), kind=kind, topic=topic)


@dataclass(frozen=True)
class Endpoint:
    """One of the bridge's ROS 2 endpoints, before it has a session: publisher or subscription, and its topic."""

    kind: EntityKind
    topic: RosTopic


def graph_keys(node: RosNode, endpoints: tuple[Endpoint, ...]) -> list[str]:
    """The node's token, then one per endpoint with ids 1, 2, ... in order (rmw_zenoh numbers every entity of a
    context from one counter, the node first)."""
    return [node_key(node)] + [entity_key(node, i, e.kind, e.topic) for i, e in enumerate(endpoints, start=1)]


def bridge_endpoints(params: Ros2Params, codec: Codec) -> tuple[Endpoint, ...]:
    """What the bridge is on the car's graph: a publisher of the drive topic, a subscription to each of the
    car's topics it reads (scan, odometry, and /clock when configured)."""
    def topic(name: str, typename: str, qos: RosQos) -> RosTopic:
        return RosTopic(name=name, dds_type=dds_type_name(typename), type_hash=codec.type_hash(typename), qos=qos)

    subscriptions = [(params.scan_topic, LASER_SCAN), (params.odom_topic, ODOMETRY)]
    if params.clock_topic:
        subscriptions.append((params.clock_topic, CLOCK))
    return (Endpoint(EntityKind.PUBLISHER, topic(params.drive_topic, ACKERMANN_DRIVE_STAMPED, DEFAULT_PROFILE)),
            *(Endpoint(EntityKind.SUBSCRIPTION, topic(name, typename, SENSOR_DATA_PROFILE))
              for name, typename in subscriptions))


def bridge_graph_keys(params: Ros2Params, codec: Codec, session_id: str) -> list[str]:
    """Every token the bridge declares in session `session_id`: its node's and its endpoints'."""
    node = RosNode(domain_id=params.domain_id, session_id=session_id, name=ROS_NODE_NAME)
    return graph_keys(node, bridge_endpoints(params, codec))
