"""Refusals read from zenoh's access-control log (racecar/security/acl_refusals.py), on the lines eclipse-zenoh 1.10.2
wrote in the experiment: a router with the car's roles, a wall_follower credential putting on drive/teleop."""
from __future__ import annotations

from racecar.security.acl_refusals import UNKNOWN_USER, LogFolding, Refusal, RefusalReader, refusal_counters

ZID = "52d61b979b1fdef97395aa9d709779b7"
HEAD = "2026-12-22T09:03:32.799773Z TRACE rx-1 ThreadId(09) zenoh::net::routing::interceptor::access_control: "
SUBJECT = f"{ZID} on Interface(lo)+Username(wall_follower)+Transport(Tcp)+{ZID}"
CACHE_FILL = [  # the cache filled for the key: every action, tried or not
    HEAD + "ACL (ingress): caching permissions for `drive/teleop` ...",
    HEAD + f"{SUBJECT} is unauthorized to Query (ingress) on drive/teleop",
    HEAD + f"{SUBJECT} is unauthorized to Put (ingress) on drive/teleop",
    HEAD + f"{SUBJECT} is authorized to Declare/Undeclare Subscriber (ingress) on drive/teleop",
]
REFUSED_PUT = HEAD + f"Using cached result: {ZID} is unauthorized to Put (ingress) on drive/teleop"
ALLOWED = HEAD + "Using cached result: b896f32ed33da994cb1fc1e6804273dc is authorized to Put (egress) on drive/teleop"
WITHHELD = HEAD + f"Using cached result: {ZID} is unauthorized to Declare Subscriber (egress) on drive/teleop"


def test_a_refused_put_names_its_user_action_and_key():
    reader = RefusalReader()
    assert [reader.feed(line) for line in CACHE_FILL] == [None] * len(CACHE_FILL)  # filling is no decision
    refusal = reader.feed(REFUSED_PUT)
    assert refusal == Refusal(user="wall_follower", session=ZID, action="Put", key="drive/teleop")
    assert refusal.role == "wall_follower" and refusal.action_name == "put"
    assert refusal_counters(refusal) == (("acl.refused", 1), ("acl.refused.wall_follower.put", 1))


def test_zenohs_colours_are_read_through():
    coloured = ("\x1b[2m2026-12-22T09:03:33.460435Z\x1b[0m \x1b[35mTRACE\x1b[0m rx-1 ThreadId(09) "
                "\x1b[2mzenoh::net::routing::interceptor::access_control\x1b[0m\x1b[2m:\x1b[0m Using cached result: "
                f"{ZID} is unauthorized to Declare Queryable (ingress) on params/safety/set")
    refusal = RefusalReader().feed(coloured)
    assert refusal is not None and (refusal.user, refusal.action_name, refusal.key) == (
        UNKNOWN_USER, "declare_queryable", "params/safety/set")  # its subject line was not seen


def test_allowed_messages_withheld_declarations_and_other_lines_are_no_refusals():
    reader = RefusalReader()
    for line in (ALLOWED, WITHHELD, "", "garbage \x00\xff", "x" * 10_000, HEAD + "Access control is enabled",
                 "2026 INFO zenoh::net::runtime: Using ZID: 3ecece37e41ced3d0ecc95d22ff62985",
                 HEAD + "Using cached result: not-hex is unauthorized to Put (ingress) on a"):
        assert reader.feed(line) is None


def test_a_fleet_users_role_is_after_its_car():
    assert Refusal(user="car1.operator", session=ZID, action="Put", key="car2/drive/teleop").role == "operator"


def test_sessions_are_remembered_within_a_bound():
    reader = RefusalReader(max_sessions=2)
    for zid, user in (("a1", "sim"), ("b2", "mux"), ("c3", "safety")):
        reader.feed(HEAD + f"{zid} on Username({user})+{zid} is unauthorized to Put (ingress) on k")
    refused = [reader.feed(HEAD + f"Using cached result: {zid} is unauthorized to Put (ingress) on k").user
               for zid in ("a1", "b2", "c3")]
    assert refused == [UNKNOWN_USER, "mux", "safety"]  # the oldest forgotten


def test_repeated_refusals_are_folded_into_a_line_per_period():
    folding = LogFolding(every_s=5.0, max_kinds=2)
    put = Refusal("wall_follower", ZID, "Put", "drive/teleop")
    assert folding.due(put, 100.0) == 1  # the first at once
    assert [folding.due(put, 100.0 + i * 0.1) for i in range(1, 5)] == [0, 0, 0, 0]
    assert folding.due(put, 105.0) == 5  # four folded, and this one
    assert folding.due(Refusal("monitor", ZID, "Put", "drive/teleop"), 105.0) == 1  # another kind: its own
    assert folding.due(Refusal("monitor", ZID, "Put", "sim/pause"), 105.0) == 1  # past the bound: shared
    assert folding.due(Refusal("monitor", ZID, "Put", "sim/reset"), 105.5) == 0
