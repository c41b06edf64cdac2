"""Our messages as Foxglove's well-known ones (pure: no server, no bus), so the
3D panel draws them without configuration. Frames are REP 105's: `map` (the
sim's world), `base_link` (the rear axle, x forward, y left: the pose the sim
reports) and `laser` (lidar_x ahead of it). The geometry is plain numpy in
functions of its own (footprint, swept outline, wall segments), which the
message builders only wrap."""
from __future__ import annotations

import math

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    FrameTransform,
    FrameTransforms,
    Grid,
    LinePrimitive,
    LinePrimitiveLineType,
    PackedElementField,
    PackedElementFieldNumericType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneUpdate,
    TextPrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector2,
    Vector3,
)
from foxglove.messages import LaserScan as FoxgloveScan

from runtime.frames import arc_poses, from_frame
from runtime.occupancy import decode_grid
from runtime.params import CarParams
from schemas import (
    FollowerStatus,
    LaserScan,
    LineFeature,
    MuxStatus,
    OccupancyMap,
    SafetyStatus,
    VehicleState,
    WallEstimate,
    WallLine,
)

MAP_FRAME, BASE_FRAME, LASER_FRAME = "map", "base_link", "laser"  # REP 105 names (laser: the scan's frame_id)
NS_PER_S = 1_000_000_000

# Cell colours of the map grid (RGBA, 0-255): the four fields Foxglove's Grid recognises by name
# and draws as colours without a colour map to configure. Occupied as map_server's black, free a
# light grey (not white: the 3D panel's default background is light too).
OCCUPIED_RGBA = (20, 20, 20, 255)
FREE_RGBA = (225, 225, 225, 255)
GRID_FIELDS = ("red", "green", "blue", "alpha")

# Drawing only: the footprint is 2-D; a box this tall reads as the car, and the sweep and the
# lines are lifted a little so the grid at z = 0 does not hide them.
CAR_HEIGHT_M = 0.12  # the Slash's chassis and LiDAR mount, roughly
LINE_LIFT_M = 0.02
TEXT_LIFT_M = 0.6  # the status text floats above the car, clear of its box
TEXT_SIZE_PX = 14.0  # scale-invariant text: readable at any zoom
LINE_WIDTH_PX = 3.0  # scale-invariant line width

CAR_RGBA = (0.15, 0.45, 0.95, 0.8)  # blue: the car
COLLIDED_RGBA = (0.9, 0.1, 0.1, 0.9)
SEED_WALL_RGBA = (0.95, 0.6, 0.1, 1.0)  # orange: the seed's least-squares fits
ROBUST_WALL_RGBA = (0.1, 0.75, 0.3, 1.0)  # green: the robust fits
FRONT_WALL_RGBA = (0.6, 0.2, 0.8, 1.0)  # purple: the wall across the path
PATH_RGBA = (0.1, 0.6, 0.95, 1.0)
SWEEP_CLEAR_RGBA = (0.2, 0.8, 0.3, 0.3)  # the swept footprint: green while nothing is in it,
SWEEP_CONTACT_RGBA = (0.95, 0.7, 0.1, 0.35)  # amber with a contact further than the stop needs,
SWEEP_STOP_RGBA = (0.9, 0.1, 0.1, 0.45)  # red while the safety controller stops the car
TEXT_RGBA = (0.05, 0.05, 0.05, 1.0)
SWEEP_SAMPLES = 24  # poses along the swept arc: smooth at the 0.92 m minimum turning radius

WALLS = ("left", "right", "left_robust", "right_robust", "front")


def nanoseconds(stamp: float) -> int:
    """Sim time as Foxglove's log time (ns); sim time starts at 0, so the app shows 1970, in step with the stamps."""
    return round(stamp * NS_PER_S)


def timestamp(stamp: float) -> Timestamp:
    ns = nanoseconds(stamp)
    return Timestamp(ns // NS_PER_S, ns % NS_PER_S)


def _yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(yaw))


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _points(xy, z: float = LINE_LIFT_M) -> list[Point3]:
    return [Point3(x=float(x), y=float(y), z=z) for x, y in xy]


# --- geometry (numpy, frames as named) ---

def footprint(car: CarParams) -> np.ndarray:
    """The car's rectangle in base_link, (4, 2) anticlockwise from the rear right: the sim's collision footprint."""
    back, front, half = -car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2
    return np.array([[back, -half], [front, -half], [front, half], [back, half]])


def laser_in_base(car: CarParams) -> tuple[float, float]:
    return car.lidar_x, 0.0


def laser_point_in_map(state: VehicleState, car: CarParams, angle: float, distance: float) -> tuple[float, float]:
    """Where a return of the laser frame lies in the map, through base_link (the chain of /tf)."""
    lx, ly = laser_in_base(car)
    bx, by = lx + distance * math.cos(angle), ly + distance * math.sin(angle)
    x, y = from_frame(bx, by, state.x, state.y, state.yaw)
    return float(x), float(y)


def sweep_chains(car: CarParams, curvature: float, length: float,
                 samples: int = SWEEP_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """The area the footprint sweeps driving `length` m (rear axle) along an arc of `curvature`
    (base_link, + left), as its left and right edges, each (samples + 2, 2), from the rear
    bumper to the front bumper of the last pose: on the side the arc turns to, the edge is
    traced by the rear axle's end (the nearest point of the car to the turn's centre), on the
    other by the front corner (the farthest); straight, both are the car's sides. Left out: the
    rear's swing outward as the turn begins, b^2 / 2(R + w/2) at most (6 mm at full lock)."""
    back, front, half = -car.rear_axle_to_back, car.rear_axle_to_front, car.width / 2
    s = np.linspace(0.0, max(length, 0.0), samples)
    px, py, yaw = arc_poses(curvature, s)
    chains = []
    for side in (1, -1):
        inner = side * curvature > 0
        traced = (0.0, side * half) if inner else (front, side * half)
        x, y = from_frame(traced[0], traced[1], px, py, yaw)
        start = (back, side * half)
        end = from_frame(front, side * half, px[-1], py[-1], yaw[-1])
        chains.append(np.vstack([start, np.column_stack([x, y]), end]))
    return chains[0], chains[1]


def sweep_length(status: SafetyStatus) -> float | None:
    """How far the sweep is drawn: to the first contact, or the distance the car needs to stop
    (the predictive controller's figures); None for a controller without them (the seed's)."""
    if status.path_distance is not None:
        return status.path_distance
    return status.stop_distance


def seed_wall_segment(line: WallLine, reach: float) -> np.ndarray:
    """The seed's fit y = slope x + intercept (laser frame) from x = 0 to `reach` (its fit's range), (2, 2)."""
    x = np.array([0.0, reach])
    return np.column_stack([x, line.slope * x + line.intercept])


def robust_wall_segment(feature: LineFeature) -> np.ndarray:
    """The robust fit n.p = distance (laser frame) over its inliers' extent along the wall, (2, 2)."""
    n = np.array(feature.normal)
    t = np.array([-n[1], n[0]])
    foot = n * feature.distance
    return np.vstack([foot + t * feature.along_min, foot + t * feature.along_max])


# --- messages ---

def grid(occupancy: OccupancyMap, stamp: float) -> Grid:
    """The map as a Grid in `map`: cell (0, 0) at the pose (the OccupancyMap's origin, its lower
    left corner), columns along +x, rows along +y, row by row: decode_grid's order, row 0 at the
    bottom (ValueError if the PNG is not the grid the message says)."""
    occupied = decode_grid(occupancy)
    rgba = np.where(occupied[..., None], np.array(OCCUPIED_RGBA, np.uint8), np.array(FREE_RGBA, np.uint8))
    origin = occupancy.origin
    cell = len(GRID_FIELDS)
    return Grid(timestamp=timestamp(stamp), frame_id=MAP_FRAME, pose=_pose(origin.x, origin.y, 0.0, origin.yaw),
                column_count=occupancy.width, cell_size=Vector2(x=occupancy.resolution, y=occupancy.resolution),
                row_stride=occupancy.width * cell, cell_stride=cell,
                fields=[PackedElementField(name=name, offset=i, type=PackedElementFieldNumericType.Uint8)
                        for i, name in enumerate(GRID_FIELDS)],
                data=np.ascontiguousarray(rgba).tobytes())


def laser_scan(scan: LaserScan) -> FoxgloveScan:
    """The scan in its frame; an invalid return (null, inf, out of range) is NaN, which the 3D panel skips."""
    return FoxgloveScan(timestamp=timestamp(scan.stamp), frame_id=scan.frame_id, pose=_pose(),
                        start_angle=scan.angle_min, end_angle=scan.angle_max,
                        ranges=scan.ranges_array().tolist())


def transforms(state: VehicleState, car: CarParams) -> FrameTransforms:
    """map -> base_link (the sim's ground-truth pose of the rear axle) -> laser (fixed), at the state's time."""
    when = timestamp(state.stamp)
    lx, ly = laser_in_base(car)
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=when, parent_frame_id=MAP_FRAME, child_frame_id=BASE_FRAME,
                       translation=Vector3(x=state.x, y=state.y, z=0.0), rotation=_yaw(state.yaw)),
        FrameTransform(timestamp=when, parent_frame_id=BASE_FRAME, child_frame_id=LASER_FRAME,
                       translation=Vector3(x=lx, y=ly, z=0.0), rotation=_yaw(0.0)),
    ])


def car_scene(state: VehicleState, car: CarParams, mux: MuxStatus | None,
              follower: FollowerStatus | None) -> SceneUpdate:
    """The footprint as a box and an outline, locked to base_link, with the mux's active input and
    the follower's mode and active speed limit above it; red once collided."""
    corners = footprint(car)
    (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
    colour = _color(COLLIDED_RGBA if state.collided else CAR_RGBA)
    active = (mux.active or "STOP (no valid input)") if mux is not None else "--"
    label = f"mux: {active}" + (f" | {follower.mode}" if follower is not None else "")
    if follower is not None and follower.speed_limit is not None:
        label += f" ({follower.speed_limit} limit)"
    if state.collided:
        label += " | COLLIDED"
    entity = SceneEntity(
        timestamp=timestamp(state.stamp), frame_id=BASE_FRAME, id="car", frame_locked=True,
        cubes=[CubePrimitive(pose=_pose((x0 + x1) / 2, (y0 + y1) / 2, CAR_HEIGHT_M / 2),
                             size=Vector3(x=x1 - x0, y=y1 - y0, z=CAR_HEIGHT_M), color=colour)],
        lines=[LinePrimitive(type=LinePrimitiveLineType.LineLoop, pose=_pose(), thickness=LINE_WIDTH_PX,
                             scale_invariant=True, points=_points(corners, CAR_HEIGHT_M), color=_color(TEXT_RGBA))],
        texts=[TextPrimitive(pose=_pose(0.0, 0.0, TEXT_LIFT_M), billboard=True, font_size=TEXT_SIZE_PX,
                             scale_invariant=True, color=_color(TEXT_RGBA), text=label)])
    return SceneUpdate(entities=[entity])


def _line_entity(stamp: float, frame: str, name: str, xy: np.ndarray, rgba, locked: bool = False) -> SceneEntity:
    return SceneEntity(timestamp=timestamp(stamp), frame_id=frame, id=name, frame_locked=locked,
                       lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose(),
                                            thickness=LINE_WIDTH_PX, scale_invariant=True, points=_points(xy),
                                            color=_color(rgba))])


def walls_scene(estimate: WallEstimate, seed_reach: float) -> SceneUpdate:
    """Perception's walls in the laser frame of their scan: the seed's fits (`left`, `right`) to
    `seed_reach`, the robust ones over their inliers; a wall not seen is deleted."""
    entities, deletions = [], []
    for name in WALLS:
        wall = getattr(estimate, name)
        if wall is None:
            deletions.append(SceneEntityDeletion(timestamp=timestamp(estimate.stamp), id=f"wall/{name}"))
            continue
        if isinstance(wall, WallLine):
            xy, rgba = seed_wall_segment(wall, seed_reach), SEED_WALL_RGBA
        else:
            xy, rgba = robust_wall_segment(wall), FRONT_WALL_RGBA if name == "front" else ROBUST_WALL_RGBA
        entities.append(_line_entity(estimate.stamp, LASER_FRAME, f"wall/{name}", xy, rgba))
    return SceneUpdate(deletions=deletions, entities=entities)


def path_scene(status: FollowerStatus) -> SceneUpdate:
    """The pursuit's planned path in base_link at the scan's time (it stays where it was planned)."""
    if not status.path:
        return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=timestamp(status.stamp), id="path")])
    return SceneUpdate(entities=[_line_entity(status.stamp, BASE_FRAME, "path", np.array(status.path), PATH_RGBA)])


def sweep_scene(status: SafetyStatus, steering: float, car: CarParams) -> SceneUpdate:
    """The safety controller's swept footprint at `steering` (the command the car executes),
    locked to base_link, coloured by its verdict, with its reason above the car."""
    when = timestamp(status.stamp)
    label = ("STOP: " if status.engaged else "safety: ") + status.reason
    text = SceneEntity(timestamp=when, frame_id=BASE_FRAME, id="safety/state", frame_locked=True,
                       texts=[TextPrimitive(pose=_pose(0.0, 0.0, TEXT_LIFT_M * 1.5), billboard=True,
                                            font_size=TEXT_SIZE_PX, scale_invariant=True,
                                            color=_color(SWEEP_STOP_RGBA[:3] + (1.0,) if status.engaged
                                                         else TEXT_RGBA), text=label)])
    length = sweep_length(status)
    if length is None:
        return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=when, id="safety/sweep")], entities=[text])
    left, right = sweep_chains(car, math.tan(steering) / car.wheelbase, length)
    rgba = SWEEP_STOP_RGBA if status.engaged else SWEEP_CONTACT_RGBA if status.path_distance is not None \
        else SWEEP_CLEAR_RGBA
    # A strip of triangles between the two edges: (L0, R0, L1), (R0, R1, L1), ...
    strip = np.empty((2 * len(left), 2))
    strip[0::2], strip[1::2] = left, right
    indices = [i + k for i in range(len(strip) - 2) for k in ((0, 1, 2) if i % 2 == 0 else (1, 0, 2))]
    outline = np.vstack([left, right[::-1]])
    sweep = SceneEntity(
        timestamp=when, frame_id=BASE_FRAME, id="safety/sweep", frame_locked=True,
        triangles=[TriangleListPrimitive(pose=_pose(), points=_points(strip, LINE_LIFT_M / 2), color=_color(rgba),
                                         indices=indices)],
        lines=[LinePrimitive(type=LinePrimitiveLineType.LineLoop, pose=_pose(), thickness=LINE_WIDTH_PX / 2,
                             scale_invariant=True, points=_points(outline), color=_color(rgba[:3] + (1.0,)))])
    return SceneUpdate(entities=[sweep, text])


def errors(state: VehicleState, follower: FollowerStatus) -> dict:
    """For the plots: the true LiDAR-to-wall distance on the followed side (the sim's, noise-free)
    minus the desired one, and how far the follower's own estimate is off the truth."""
    wall = state.wall_distance(follower.side)
    return {
        "stamp": state.stamp,
        "side": follower.side,
        "wall_distance": wall,
        "desired_distance": follower.desired_distance,
        "distance_error": wall - follower.desired_distance if wall is not None else None,
        "estimated_distance": follower.estimated_distance,
        "estimate_error": follower.estimated_distance - wall
        if wall is not None and follower.estimated_distance is not None else None,
        "speed": state.speed,
        "steering_angle": state.steering_angle,
    }


ERRORS_SCHEMA = {
    "title": "ViewErrors",
    "description": "racecar view's derived figures for plots (racecar/view/scene.py errors())",
    "type": "object",
    "properties": {
        "stamp": {"type": "number", "description": "simulated time, s"},
        "side": {"type": "integer", "description": "+1 the left wall is followed, -1 the right"},
        "wall_distance": {"type": ["number", "null"], "description": "true LiDAR-to-wall distance, followed side, m"},
        "desired_distance": {"type": "number", "description": "m"},
        "distance_error": {"type": ["number", "null"], "description": "wall_distance - desired_distance, m"},
        "estimated_distance": {"type": ["number", "null"], "description": "the follower's own estimate, m"},
        "estimate_error": {"type": ["number", "null"], "description": "estimated - true wall distance, m"},
        "speed": {"type": "number", "description": "the car's true speed, m/s"},
        "steering_angle": {"type": "number", "description": "the car's steering angle, rad, + left"},
    },
    "required": ["stamp", "side", "desired_distance", "speed", "steering_angle"],
}
