"""The monitor's CarView (racecar/operate/monitor.py): what the dashboard and `racecar monitor --json`
show of the follower's status, the active speed limit among it."""
from __future__ import annotations

import pytest

from racecar.operate.monitor import CarView, render
from schemas import FollowerStatus, SpeedLimit, VehicleState

pytest.importorskip("rich")


def follower(limit: SpeedLimit | None) -> FollowerStatus:
    return FollowerStatus(stamp=2.0, controller="pursuit", side=-1, desired_distance=1.0, speed=3.1,
                          steering_angle=0.05, mode="follow", speed_limit=limit)


@pytest.mark.parametrize("limit", list(SpeedLimit))
def test_the_snapshot_and_the_dashboard_show_the_active_speed_limit(limit):
    view = CarView()
    view.take(VehicleState(stamp=2.0, x=0.0, y=0.0, yaw=0.0, speed=3.0, steering_angle=0.05,
                           collided=False, distance_driven=5.0, wall_distance_right=1.0), 0.0)
    view.take(follower(limit), 0.0)
    snap = view.snapshot(1.0)
    assert snap["speed_limit"] == limit and snap["follower_mode"] == "follow"
    from rich.console import Console
    console = Console(width=160, record=True)
    console.print(render(snap))
    assert str(limit) in console.export_text()


def test_a_follower_that_does_not_say_shows_no_limit():
    view = CarView()
    view.take(follower(None), 0.0)
    assert view.snapshot(1.0)["speed_limit"] is None
