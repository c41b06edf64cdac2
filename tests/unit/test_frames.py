"""Unit tests of runtime/frames.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

from runtime.frames import from_frame, rotate, to_frame


def test_rotate_a_quarter_turn_left():
    x, y = rotate(1.0, 0.0, math.pi / 2)
    assert (x, y) == pytest.approx((0.0, 1.0))


def test_to_frame_inverts_from_frame():
    origin, yaw = (0.3, -0.1), 0.4
    local = to_frame(1.0, 1.0, *origin, yaw)
    assert from_frame(*local, *origin, yaw) == pytest.approx((1.0, 1.0))
    # by hand: the point relative to the origin, rotated by -yaw
    c, s = math.cos(yaw), math.sin(yaw)
    assert local == pytest.approx((c * 0.7 + s * 1.1, -s * 0.7 + c * 1.1))


def test_arrays_broadcast_against_one_pose_per_row():
    xs, ys = np.array([[1.0, 2.0]]), np.array([[0.0, 0.0]])
    yaws = np.array([[0.0], [math.pi]])
    bx, by = to_frame(xs, ys, 0.0, 0.0, yaws)
    assert bx.shape == (2, 2)
    assert bx == pytest.approx(np.array([[1.0, 2.0], [-1.0, -2.0]]))
    assert by == pytest.approx(np.zeros((2, 2)), abs=1e-12)
