"""The lockstep barrier's counting (services/sim/lockstep.py), without a bus."""
from __future__ import annotations

from schemas import LoopAck
from services.sim.lockstep import LoopBarrier

LOOP = ("perception", "mux")


def ack(service: str, sent: dict, consumed: dict, incarnation: str = "a") -> LoopAck:
    return LoopAck(service=service, incarnation=incarnation, sent=sent, consumed=consumed)


def started() -> LoopBarrier:
    barrier = LoopBarrier(LOOP)
    barrier.on_ack(ack("perception", {"perception/wall": 0}, {"scan": 0}))
    barrier.on_ack(ack("mux", {"drive/out": 0}, {"perception/wall": 0}))
    barrier.begin({"scan": 0}, {"drive/out": 0})
    return barrier


def test_it_waits_for_an_account_from_every_service_of_the_loop():
    barrier = LoopBarrier(LOOP)
    barrier.on_ack(ack("perception", {}, {"scan": 0}))
    barrier.on_ack(ack("monitor", {}, {}))  # not of the loop: ignored
    assert barrier.absent() == ["mux"]
    assert barrier.shortfall({}, {}).service == "mux"


def test_a_scan_is_answered_once_every_message_it_set_off_is_consumed_down_to_the_sim():
    barrier = started()
    own_sent, own_consumed = {"scan": 1}, {"drive/out": 0}
    assert str(barrier.shortfall(own_sent, own_consumed)).startswith("perception has not handled 1 of the 1")
    barrier.on_ack(ack("perception", {"perception/wall": 1}, {"scan": 1}))
    assert barrier.shortfall(own_sent, own_consumed).service == "mux"  # the estimate is on its way to the mux
    barrier.on_ack(ack("mux", {"drive/out": 2}, {"perception/wall": 1}))  # two outputs (a heartbeat too)
    missing = barrier.shortfall(own_sent, {"drive/out": 1})
    assert (missing.service, missing.key, missing.missing) == ("sim", "drive/out", 1)
    assert barrier.shortfall(own_sent, {"drive/out": 2}) is None


def test_counting_starts_again_at_each_barrier():
    barrier = started()
    barrier.on_ack(ack("perception", {"perception/wall": 1}, {"scan": 1}))
    barrier.on_ack(ack("mux", {"drive/out": 1}, {"perception/wall": 1}))
    assert barrier.shortfall({"scan": 1}, {"drive/out": 1}) is None
    barrier.begin({"scan": 1}, {"drive/out": 1})
    assert barrier.shortfall({"scan": 1}, {"drive/out": 1}) is None  # nothing sent since
    assert barrier.shortfall({"scan": 2}, {"drive/out": 1}).service == "perception"


def test_a_restarted_service_counts_from_zero():
    barrier = started()
    barrier.on_ack(ack("perception", {"perception/wall": 7}, {"scan": 7}))
    barrier.on_ack(ack("mux", {"drive/out": 7}, {"perception/wall": 7}))
    barrier.begin({"scan": 7}, {"drive/out": 7})
    barrier.on_ack(ack("perception", {"perception/wall": 1}, {"scan": 1}, incarnation="b"))  # a new process
    barrier.on_ack(ack("mux", {"drive/out": 8}, {"perception/wall": 8}))
    assert barrier.shortfall({"scan": 8}, {"drive/out": 8}) is None


def test_messages_from_outside_the_loop_never_hold_it_up():
    barrier = started()  # a teleop tool's command is consumed by the mux but counted by nobody
    barrier.on_ack(ack("mux", {"drive/out": 0}, {"perception/wall": 0, "drive/teleop": 3}))
    assert barrier.shortfall({"scan": 0}, {"drive/out": 0}) is None
