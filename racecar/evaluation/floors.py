"""Realistic building floors, generated as ROS map_server maps (PNG + YAML),
with a scenario file per wall to follow, for driving far from our clean
polygons:

    racecar floor --seed 3 --out DIR    # DIR/floor_3.png, floor_3.yaml, floor_3_left.yaml, floor_3_right.yaml

A floor is a ring corridor round a block of rooms (so a wall follower can lap
it), with what SLAM maps of real buildings have: corridor widths from 1.8 to
2.6 m, doorways of 0.7 to 1.2 m into rooms with furniture and pillars,
alcoves too shallow to turn into, dead-end branches, walls as occupied pixels
between free space and unknown, ragged by a pixel, with missing wall pixels
and speckle. Everything comes from the seed, so a floor is reproducible.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image

RESOLUTION = 0.05  # m per pixel, as Levine Hall's map and most racecar maps
FREE, UNKNOWN, OCCUPIED = 254, 205, 0  # map_server's trinary values
MARGIN_M = 6.0  # unknown round the building
CORRIDOR_WIDTH_M = (1.8, 2.6)  # Levine's 1.8 m to a wide university corridor
DOOR_WIDTH_M = (0.7, 1.2)  # the doorways
ROOM_DEPTH_M = (3.0, 5.0)
ALCOVE_M = ((0.5, 0.9), (0.6, 1.2))  # depth, width: no car turns into one
BRANCH_LENGTH_M = (3.0, 6.0)  # dead-end branches off the ring
RAGGED_PROBABILITY = 0.15  # a wall pixel pushed in or out by one
MISSING_PROBABILITY = 0.02  # a wall pixel lost (left free: the unknown behind it still stops a beam)
SPECKLE_PER_M2 = 0.05  # isolated occupied pixels in rooms (SLAM noise on clutter)


@dataclass(frozen=True)
class Floor:
    pixels: np.ndarray  # uint8 image, row 0 at the top
    starts: dict[str, tuple[float, float, float]]  # side name -> (x, y, yaw) in the map frame
    origin: tuple[float, float]


def _px(metres: float) -> int:
    return max(1, int(round(metres / RESOLUTION)))


def generate(seed: int, size_m: tuple[float, float] = (36.0, 24.0)) -> Floor:
    rng = np.random.default_rng(seed)
    width_m, height_m = size_m
    w, h = _px(width_m + 2 * MARGIN_M), _px(height_m + 2 * MARGIN_M)
    free = np.zeros((h, w), bool)  # row 0 at the bottom while building; flipped on output
    m = _px(MARGIN_M)
    corridor = _px(rng.uniform(*CORRIDOR_WIDTH_M))
    x0, y0, x1, y1 = m, m, m + _px(width_m), m + _px(height_m)
    # The ring corridor (outer edge x0..x1, y0..y1), round the block of rooms.
    free[y0:y1, x0:x1] = True
    block = (x0 + corridor, y0 + corridor, x1 - corridor, y1 - corridor)
    free[block[1]:block[3], block[0]:block[2]] = False
    _rooms(rng, free, block)
    _alcoves(rng, free, (x0, y0, x1, y1))
    _branches(rng, free, (x0, y0, x1, y1))
    pixels = _walls(rng, free)
    # Starts: in the ring's bottom corridor, heading +x, 1 m off the block (left) or off the outer wall (right).
    mid_x = (x0 + (x0 + x1) // 2) // 2 * RESOLUTION
    bottom, top = y0 * RESOLUTION, block[1] * RESOLUTION
    lane = min(1.0, (top - bottom) / 2)
    origin = (-MARGIN_M, -MARGIN_M)  # the building's corner at (0, 0): the origin is negative, as in real maps
    starts = {"left": (mid_x + origin[0], top - lane + origin[1], 0.0),
              "right": (mid_x + origin[0], bottom + lane + origin[1], 0.0)}
    return Floor(pixels[::-1].copy(), starts, origin)


def _rooms(rng, free: np.ndarray, block: tuple[int, int, int, int]) -> None:
    """Rooms inside the block along its bottom and top, each behind one doorway, with furniture and pillars."""
    bx0, by0, bx1, by1 = block
    wall = _px(0.15)
    x = bx0 + wall
    while x < bx1 - _px(3.0):
        room_w = min(_px(rng.uniform(3.0, 6.0)), bx1 - wall - x)
        for bottom in (True, False):
            depth = min(_px(rng.uniform(*ROOM_DEPTH_M)), (by1 - by0) // 2 - 2 * wall)
            ry0 = by0 + wall if bottom else by1 - wall - depth
            free[ry0:ry0 + depth, x:x + room_w] = True
            door = _px(rng.uniform(*DOOR_WIDTH_M))
            dx = x + int(rng.integers(0, max(1, room_w - door)))
            face = slice(by0, ry0) if bottom else slice(ry0 + depth, by1)
            free[face, dx:dx + door] = True
            _furnish(rng, free, (x, ry0, x + room_w, ry0 + depth), (dx, dx + door))
        x += room_w + wall


def _furnish(rng, free: np.ndarray, room: tuple[int, int, int, int], door: tuple[int, int]) -> None:
    x0, y0, x1, y1 = room
    for _ in range(int(rng.integers(1, 4))):  # tables, cabinets: 0.6..1.5 m boxes, clear of the doorway
        fw, fh = _px(rng.uniform(0.6, 1.5)), _px(rng.uniform(0.6, 1.2))
        if x1 - x0 - fw <= 2 or y1 - y0 - fh <= 2 * _px(1.0):
            continue
        fx = int(rng.integers(x0 + 1, x1 - fw))
        fy = int(rng.integers(y0 + _px(1.0), y1 - fh - 1))
        if fx < door[1] + _px(0.5) and fx + fw > door[0] - _px(0.5):
            continue
        free[fy:fy + fh, fx:fx + fw] = False
    if (x1 - x0) > _px(4.0):  # a pillar in the bigger rooms
        px, py = (x0 + x1) // 2, (y0 + y1) // 2
        free[py:py + _px(0.3), px:px + _px(0.3)] = False
    area = (x1 - x0) * (y1 - y0) * RESOLUTION ** 2
    specks = rng.integers(x0, x1, int(area * SPECKLE_PER_M2)), rng.integers(y0, y1, int(area * SPECKLE_PER_M2))
    free[specks[1], specks[0]] = False


def _alcoves(rng, free: np.ndarray, outer: tuple[int, int, int, int]) -> None:
    """Shallow recesses in the ring's outer wall, bottom and top."""
    x0, y0, x1, y1 = outer
    for _ in range(int(rng.integers(2, 5))):
        depth, width = _px(rng.uniform(*ALCOVE_M[0])), _px(rng.uniform(*ALCOVE_M[1]))
        ax = int(rng.integers(x0 + _px(3.0), x1 - _px(3.0) - width))
        if rng.random() < 0.5:
            free[y0 - depth:y0, ax:ax + width] = True
        else:
            free[y1:y1 + depth, ax:ax + width] = True


def _branches(rng, free: np.ndarray, outer: tuple[int, int, int, int]) -> None:
    """Dead-end corridors off the ring's outer wall, left and right."""
    x0, y0, x1, y1 = outer
    for left in (True, False):
        width = _px(rng.uniform(1.5, 2.2))
        length = _px(rng.uniform(*BRANCH_LENGTH_M))
        by = int(rng.integers(y0 + _px(2.0), y1 - _px(2.0) - width))
        if left:
            free[by:by + width, max(0, x0 - length):x0] = True
        else:
            free[by:by + width, x1:x1 + length] = True


def _walls(rng, free: np.ndarray) -> np.ndarray:
    """The image: free space, a one-pixel occupied wall round it (ragged, with gaps), unknown beyond."""
    ragged = free.copy()
    edge = free & ~_eroded(free)
    flip = edge & (rng.random(free.shape) < RAGGED_PROBABILITY / 2)
    ragged[flip] = False  # pushed in
    grow = _dilated(free) & ~free & (rng.random(free.shape) < RAGGED_PROBABILITY / 2)
    ragged[grow] = True  # pushed out
    wall = _dilated(ragged) & ~ragged
    pixels = np.full(free.shape, UNKNOWN, np.uint8)
    pixels[ragged] = FREE
    pixels[wall] = OCCUPIED
    missing = wall & (rng.random(free.shape) < MISSING_PROBABILITY)
    pixels[missing] = FREE
    return pixels


def _dilated(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def _eroded(mask: np.ndarray) -> np.ndarray:
    return ~_dilated(~mask)


def write(floor: Floor, out: Path, name: str, velocity: float = 1.0) -> list[Path]:
    """The map (PNG + map_server YAML) and one scenario per wall; returns the scenario files."""
    out.mkdir(parents=True, exist_ok=True)
    Image.fromarray(floor.pixels).save(out / f"{name}.png")
    (out / f"{name}.yaml").write_text(yaml.safe_dump({
        "image": f"{name}.png", "resolution": RESOLUTION, "origin": [floor.origin[0], floor.origin[1], 0.0],
        "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}, sort_keys=False))
    scenarios = []
    for side_name, side in (("left", 1), ("right", -1)):
        x, y, yaw = floor.starts[side_name]
        path = out / f"{name}_{side_name}.yaml"
        path.write_text(yaml.safe_dump({
            "map": f"{name}.yaml", "start": {"x": round(x, 3), "y": round(y, 3), "yaw": yaw},
            "follower": {"side": side, "velocity": velocity, "desired_distance": 1.0},
            "time_limit": 60, "seed": 0, "lidar": "realistic"}, sort_keys=False))
        scenarios.append(path)
    return scenarios
