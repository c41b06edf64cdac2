"""The bridge's liveliness tokens on ROS 2's graph (services/ros2_bridge/graph.py), against literal keys
derived from rmw_zenoh's documented format (ros2/rmw_zenoh docs/design.md "Graph Cache", Jazzy branch)."""
from __future__ import annotations

import pytest

from runtime.params import Ros2Params, load
from services.ros2_bridge.cdr import ACKERMANN_DRIVE_STAMPED, CLOCK, LASER_SCAN, ODOMETRY, Codec
from services.ros2_bridge.graph import (
    BEST_EFFORT,
    DEFAULT_PROFILE,
    KEEP_ALL,
    SENSOR_DATA_PROFILE,
    TRANSIENT_LOCAL,
    EntityKind,
    RosNode,
    RosQos,
    RosTopic,
    bridge_graph_keys,
    entity_key,
    keyexpr_to_qos,
    node_key,
    parse_key,
    qos_to_keyexpr,
)

CODEC = Codec("jazzy")
TALKER_ZID = "8b20917502ee955ac4476e0266340d5c"  # design.md's talker's session
STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"  # design.md, std_msgs String
# ROS 2 Jazzy's published hashes, as `ros2 topic info -v` reports them on a Jazzy machine (and rmw_zenoh keys
# them): LaserScan, Odometry and TFMessage as public rmw_zenoh captures show them (a live talker's tf_static
# token, `0/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369...`); AckermannDriveStamped as ackermann_msgs'
# Jazzy build reports it (tests/unit/test_ros2_convert.py). The bridge computes each with rosbags (REP 2011).
PUBLISHED_HASHES = {
    LASER_SCAN: "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    ODOMETRY: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    ACKERMANN_DRIVE_STAMPED: "RIHS01_48ca7612a08d3bb72744fd98b71b7cf2ea24c6ad50fa4e1aa0bbad963c90d8cf",
    "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    CLOCK: "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
}


@pytest.mark.parametrize("typename", sorted(PUBLISHED_HASHES))
def test_the_type_hashes_in_the_tokens_are_rosidls(typename):
    assert CODEC.type_hash(typename) == PUBLISHED_HASHES[typename]


def test_the_qos_is_written_as_rmw_zenoh_writes_it():
    # Fields equal to rmw_zenoh's defaults (reliable, volatile, keep_last, depth 42; deadline, lifespan and lease
    # infinite, liveliness automatic) are left empty: ROS 2's default profile differs in its depth only.
    assert qos_to_keyexpr(DEFAULT_PROFILE) == "::,10:,:,:,,"  # design.md's listener
    assert qos_to_keyexpr(RosQos(depth=7)) == "::,7:,:,:,,"  # design.md's talker
    assert qos_to_keyexpr(SENSOR_DATA_PROFILE) == "2::,5:,:,:,,"  # best effort (2), depth 5
    assert qos_to_keyexpr(RosQos(depth=42)) == "::,:,:,:,,"  # nothing differs
    assert qos_to_keyexpr(RosQos(BEST_EFFORT, TRANSIENT_LOCAL, KEEP_ALL, 42)) == "2:1:2,:,:,:,,"
    for qos in (DEFAULT_PROFILE, SENSOR_DATA_PROFILE, RosQos(BEST_EFFORT, TRANSIENT_LOCAL, KEEP_ALL, 1)):
        assert keyexpr_to_qos(qos_to_keyexpr(qos)) == qos


def test_the_design_docs_examples_are_built_exactly():
    talker = RosNode(domain_id=2, session_id=TALKER_ZID, name="talker")
    assert node_key(talker) == f"@ros2_lv/2/{TALKER_ZID}/0/0/NN/%/%/talker"
    chatter = RosTopic(name="/chatter", dds_type="std_msgs::msg::dds_::String_", type_hash=STRING_HASH,
                       qos=RosQos(depth=7))
    assert entity_key(talker, 10, EntityKind.PUBLISHER, chatter) == (
        f"@ros2_lv/2/{TALKER_ZID}/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/{STRING_HASH}/::,7:,:,:,,")
    # A namespace and an enclave are mangled like the topic: every `/` a `%`.
    robot = RosNode(domain_id=0, session_id="ab", name="n", namespace="/robot1", enclave="/secure")
    assert node_key(robot) == "@ros2_lv/0/ab/0/0/NN/%secure/%robot1/n"


def test_the_bridges_tokens_for_the_packaged_car():
    # The MIT racecar's topics (ros2.yaml), domain 0: the node, then its drive publisher with ROS 2's default
    # profile, then its subscriptions to scan and odometry, best effort depth 5; ids 1, 2, 3 after the node's 0.
    zid = "1f2e3d4c5b6a79880123456789abcdef"
    lv = f"@ros2_lv/0/{zid}/0"
    assert bridge_graph_keys(load(Ros2Params), CODEC, zid) == [
        f"{lv}/0/NN/%/%/racecar_bridge",
        f"{lv}/1/MP/%/%/racecar_bridge/%vesc%high_level%input%nav_0/ackermann_msgs::msg::dds_::AckermannDriveStamped_/"
        f"{PUBLISHED_HASHES[ACKERMANN_DRIVE_STAMPED]}/::,10:,:,:,,",
        f"{lv}/2/MS/%/%/racecar_bridge/%scan/sensor_msgs::msg::dds_::LaserScan_/{PUBLISHED_HASHES[LASER_SCAN]}"
        "/2::,5:,:,:,,",
        f"{lv}/3/MS/%/%/racecar_bridge/%vesc%odom/nav_msgs::msg::dds_::Odometry_/{PUBLISHED_HASHES[ODOMETRY]}"
        "/2::,5:,:,:,,",
    ]
    with_clock = load(Ros2Params).model_copy(update={"clock_topic": "/clock", "domain_id": 7})
    last = bridge_graph_keys(with_clock, CODEC, zid)[-1]
    assert last == (f"@ros2_lv/7/{zid}/0/4/MS/%/%/racecar_bridge/%clock/rosgraph_msgs::msg::dds_::Clock_/"
                    f"{PUBLISHED_HASHES[CLOCK]}/2::,5:,:,:,,")
    # Humble's rmw_zenoh keys no type hash.
    humble = bridge_graph_keys(load(Ros2Params), Codec("humble"), zid)
    assert humble[1].endswith("/ackermann_msgs::msg::dds_::AckermannDriveStamped_/TypeHashNotSupported/::,10:,:,:,,")


def test_every_token_parses_back_into_its_fields():
    zid = "abc123"
    keys = bridge_graph_keys(load(Ros2Params), CODEC, zid)
    node, drive, scan, odom = (parse_key(k) for k in keys)
    assert node.kind is EntityKind.NODE and node.topic is None and node.entity_id == 0
    assert (node.node.name, node.node.namespace, node.node.enclave, node.node.session_id, node.node.domain_id) == (
        "racecar_bridge", "/", "/", zid, 0)
    assert drive.kind is EntityKind.PUBLISHER and drive.entity_id == 1
    assert drive.topic == RosTopic("/vesc/high_level/input/nav_0", "ackermann_msgs::msg::dds_::AckermannDriveStamped_",
                                   PUBLISHED_HASHES[ACKERMANN_DRIVE_STAMPED], DEFAULT_PROFILE)
    assert (scan.kind, scan.topic.name, scan.topic.qos) == (EntityKind.SUBSCRIPTION, "/scan", SENSOR_DATA_PROFILE)
    assert (odom.kind, odom.topic.name, odom.entity_id) == (EntityKind.SUBSCRIPTION, "/vesc/odom", 3)
    # The design doc's own tokens read as rmw_zenoh's graph cache reads them.
    listener = parse_key(f"@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/"
                         f"std_msgs::msg::dds_::String_/{STRING_HASH}/::,10:,:,:,,")
    assert (listener.node.domain_id, listener.entity_id, listener.topic.name, listener.topic.qos) == (
        2, 10, "/chatter", DEFAULT_PROFILE)


@pytest.mark.parametrize("key", [
    "",
    "@ros2_lv",
    "alive/sim",
    "@ros2_lv/0/zid/0/0/NN/%/%",  # too short
    "@ros2_lv/0/zid/0/0/NN/%/%/n/extra",  # a node token of 10 parts
    "@ros2_lv/x/zid/0/0/NN/%/%/n",  # a domain that is no number
    "@ros2_lv/0/zid/0/0/XX/%/%/n",  # no such kind
    "@ros2_lv/0/zid/0/1/MP/%/%/n",  # a publisher without its topic
    "@ros2_lv/0/zid/0/1/MP/%/%/n/%t/T_/H/::,10:,:,",  # five QoS policies
    "@ros2_lv/0/zid/0/1/MP/%/%/n/%t/T_/H/a::,10:,:,:,,",  # a QoS field that is no number
    "@ros2_lv/0/zid/0/1/MP/%/%/n/%t/T_/H/:1:,1000:,:10,0:,,",  # rosout's lifespan: not a profile of ours
    "@ros2_lv/0/zid/0/1/MP/%/%//%t/T_/H/::,10:,:,:,,",  # an empty part
])
def test_anything_else_is_refused_with_a_value_error(key):
    with pytest.raises(ValueError):
        parse_key(key)


def test_a_node_token_is_not_an_entity_token():
    with pytest.raises(ValueError):
        entity_key(RosNode(0, "z", "n"), 0, EntityKind.NODE, RosTopic("/t", "T_", "H", DEFAULT_PROFILE))
