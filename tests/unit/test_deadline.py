"""A wait's deadline: fixed, or renewed while what it watches keeps changing."""
from racecar.evaluation.deadline import Deadline


def test_a_fixed_deadline_ignores_progress():
    deadline = Deadline(now=0.0, timeout_s=10.0, value=0.0)
    deadline.watch(9.0, 5.0)
    assert deadline.remaining(10.0) == 0.0
    assert "timed out after 10.0 s" in deadline.expired_message("the end")


def test_progress_renews_the_deadline_past_the_budget_and_a_stall_ends_it():
    deadline = Deadline(now=0.0, timeout_s=10.0, stall_s=3.0, value=None)
    for now, stamp in ((2.0, 0.1), (8.0, 0.2), (14.0, 0.3)):  # slow, but moving: past the 10 s budget
        deadline.watch(now, stamp)
        assert deadline.remaining(now) == 3.0
    deadline.watch(16.0, 0.3)  # standing still
    assert deadline.remaining(16.0) == 1.0
    assert deadline.remaining(17.0) == 0.0
    assert deadline.expired_message("the end") == "no progress for 3.0 s waiting for the end (last at 0.3)"


def test_before_any_progress_the_whole_budget_holds():
    deadline = Deadline(now=0.0, timeout_s=60.0, stall_s=3.0, value=None)
    deadline.watch(30.0, None)
    assert deadline.remaining(30.0) == 30.0
