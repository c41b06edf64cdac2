"""Unit tests of racecar/view/scene.py: our messages as Foxglove's. Each
Foxglove message is encoded as the server sends it and decoded with its own
protobuf schema, so what is checked is what the app receives."""
from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import numpy as np
import pytest

from runtime.frames import arc_poses, from_frame
from runtime.occupancy import encode_grid
from runtime.params import CarParams, LidarParams, load
from schemas import FollowerStatus, LaserScan, LineFeature, Pose2D, SafetyStatus, VehicleState, WallEstimate, WallLine
from services.sim.geometry import Pose
from services.sim.lidar import Lidar
from services.sim.world import World

pytest.importorskip("foxglove")
descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
from google.protobuf import descriptor_pool, message_factory  # noqa: E402 (after the skip)

from racecar.view import foxglove_live as live  # noqa: E402 (needs foxglove)
from racecar.view import scene  # noqa: E402

CAR = load(CarParams)
LIDAR = load(LidarParams)
EXACT = 1e-9  # float arithmetic on metres
SAMPLES_ALONG = 200  # poses along a swept arc checked against its outline
_classes: dict[str, type] = {}


def decoded(message):
    """A foxglove message as the app decodes it: its bytes through its advertised FileDescriptorSet."""
    schema = type(message).get_schema()
    if schema.name not in _classes:
        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(file)
        _classes[schema.name] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return _classes[schema.name].FromString(message.encode())


def state(x=2.0, y=-1.0, yaw=0.7, **kw) -> VehicleState:
    fields = dict(stamp=12.345678901, x=x, y=y, yaw=yaw, speed=1.0, steering_angle=0.1, collided=False,
                  distance_driven=3.0, wall_distance_left=1.4, wall_distance_right=0.9)
    fields.update(kw)
    return VehicleState(**fields)


def apply(transform, x: float, y: float) -> tuple[float, float]:
    """A decoded FrameTransform applied to a child-frame point (rotation about z only)."""
    yaw = 2 * math.atan2(transform.rotation.z, transform.rotation.w)
    px, py = from_frame(x, y, transform.translation.x, transform.translation.y, yaw)
    return float(px), float(py)


def test_a_laser_return_lands_on_the_wall_the_sim_cast_it_at():
    wall = np.array([[-10.0, 4.0, 20.0, 4.0], [6.0, -10.0, 6.0, 10.0]])  # a wall to the left, one ahead
    world, pose = World(wall), Pose(2.0, -1.0, 0.7)
    lidar = Lidar(LIDAR, CAR.lidar_x, np.random.default_rng(0))
    ranges = lidar.true_ranges(world, pose)
    car_state = state(pose.x, pose.y, pose.yaw)
    tf = {(t.parent_frame_id, t.child_frame_id): t for t in decoded(scene.transforms(car_state, CAR)).transforms}
    hits = 0
    for angle, r in zip(lidar.beam_angles[::20], ranges[::20]):
        if not np.isfinite(r):
            continue
        mapped = scene.laser_point_in_map(car_state, CAR, float(angle), float(r))
        # Through the transforms as sent: laser -> base_link -> map.
        chained = apply(tf[("map", "base_link")], *apply(tf[("base_link", "laser")], r * math.cos(angle),
                                                          r * math.sin(angle)))
        assert chained == pytest.approx(mapped, abs=EXACT)
        on_left, on_ahead = abs(mapped[1] - 4.0) < 1e-6, abs(mapped[0] - 6.0) < 1e-6
        assert on_left or on_ahead, f"beam {angle:.3f} rad at {mapped} is on no wall"
        hits += 1
    assert hits > 20


def test_transforms_carry_the_state_time_and_the_fixed_laser_mount():
    tf = decoded(scene.transforms(state(), CAR)).transforms
    assert [(t.parent_frame_id, t.child_frame_id) for t in tf] == [("map", "base_link"), ("base_link", "laser")]
    assert all((t.timestamp.seconds, t.timestamp.nanos) == (12, 345678901) for t in tf)
    assert (tf[1].translation.x, tf[1].translation.y, tf[1].rotation.w) == (CAR.lidar_x, 0.0, 1.0)
    assert scene.nanoseconds(12.345678901) == 12_345_678_901


def test_the_footprint_is_the_sims_rectangle_round_the_rear_axle():
    corners = scene.footprint(CAR)
    assert corners[:, 0].min() == -CAR.rear_axle_to_back and corners[:, 0].max() == pytest.approx(
        CAR.length - CAR.rear_axle_to_back)
    assert corners[:, 1].max() - corners[:, 1].min() == pytest.approx(CAR.width)
    x, y = corners[:, 0], corners[:, 1]
    assert 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)) == pytest.approx(CAR.length * CAR.width)  # anticlockwise
    box = decoded(scene.car_scene(state(), CAR, None, None)).entities[0]
    assert box.frame_id == "base_link" and box.frame_locked
    assert (box.cubes[0].size.x, box.cubes[0].size.y) == pytest.approx((CAR.length, CAR.width))
    assert box.cubes[0].pose.position.x == pytest.approx(CAR.length / 2 - CAR.rear_axle_to_back)


def test_the_cars_label_names_the_followers_mode_and_its_active_speed_limit():
    follower = FollowerStatus(stamp=1.0, controller="pursuit", side=-1, desired_distance=1.0, speed=2.0,
                              steering_angle=0.0, mode="corner", speed_limit="braking")
    label = decoded(scene.car_scene(state(), CAR, None, follower)).entities[0].texts[0].text
    assert "corner" in label and "braking limit" in label
    unsaid = decoded(scene.car_scene(state(), CAR, None, follower.model_copy(update={"speed_limit": None})))
    assert "limit" not in unsaid.entities[0].texts[0].text


def _outline(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    return np.vstack([left, right[::-1]])


def test_a_straight_sweep_is_the_car_stretched_by_the_distance():
    left, right = scene.sweep_chains(CAR, 0.0, 2.0)
    outline = _outline(left, right)
    assert outline[:, 0].min() == pytest.approx(-CAR.rear_axle_to_back)
    assert outline[:, 0].max() == pytest.approx(2.0 + CAR.rear_axle_to_front)
    np.testing.assert_allclose(np.abs(outline[:, 1]), CAR.width / 2, atol=EXACT)


def _distance_to_outline(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Each point's distance to the polygon's edges."""
    a, b = outline, np.roll(outline, -1, axis=0)
    ab = b - a
    t = np.clip(((points[:, None, :] - a) * ab).sum(-1) / (ab * ab).sum(-1).clip(1e-12), 0.0, 1.0)
    nearest = a + t[..., None] * ab
    return np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1)).min(axis=1)


FULL_LOCK = math.tan(CAR.max_steering_angle) / CAR.wheelbase  # the tightest arc: 0.92 m radius


@pytest.mark.parametrize("curvature", [FULL_LOCK, -1.0, 0.3])
def test_a_curved_sweep_holds_every_pose_of_the_footprint_and_no_more(curvature):
    matplotlib_path = pytest.importorskip("matplotlib.path")
    length = 2.5
    left, right = scene.sweep_chains(CAR, curvature, length, samples=SAMPLES_ALONG)
    outline = _outline(left, right)
    region = matplotlib_path.Path(outline)
    radius, half, front = 1.0 / abs(curvature), CAR.width / 2, CAR.rear_axle_to_front
    # The outline leaves out the rear's swing outward as the car starts to turn: the rear outer
    # corner's circle reaches b^2 / 2(R + w/2) beyond the car's side (6 mm at full lock).
    tail_swing = math.hypot(CAR.rear_axle_to_back, radius + half) - (radius + half)
    px, py, yaw = arc_poses(curvature, np.linspace(0.0, length, SAMPLES_ALONG))
    # The footprint's edge at every pose (its corners and points along its sides) is inside.
    corners = scene.footprint(CAR)
    edge = np.vstack([np.linspace(a, b, 11) for a, b in zip(corners, np.roll(corners, -1, 0))])
    for x0, y0, a in zip(px, py, yaw):
        points = np.column_stack(from_frame(edge[:, 0], edge[:, 1], x0, y0, a))
        outside = points[~region.contains_points(points)]
        assert (_distance_to_outline(outside, outline) <= tail_swing + 1e-6).all()
    # ...and it is tight: from the turning centre, the inner edge is the rear axle's end
    # (R - w/2) and the outer the front corner's radius.
    centre = np.array([0.0, 1.0 / curvature])
    reach = np.hypot(*(outline[1:-1] - centre).T)
    assert reach.min() == pytest.approx(radius - half, abs=1e-6)
    assert reach.max() == pytest.approx(math.hypot(front, radius + half), abs=1e-6)


def test_the_sweep_is_drawn_to_the_contact_and_red_while_stopping():
    status = SafetyStatus(stamp=1.0, controller="predictive", engaged=True, reason="stop: contact in 0.80 m",
                          stop_distance=1.2, path_distance=0.8)
    assert scene.sweep_length(status) == 0.8
    entities = {e.id: e for e in decoded(scene.sweep_scene(status, 0.0, CAR)).entities}
    sweep = entities["safety/sweep"]
    assert sweep.frame_id == "base_link" and sweep.frame_locked
    colour = sweep.triangles[0].color
    assert (colour.r, colour.g, colour.b) == pytest.approx(scene.SWEEP_STOP_RGBA[:3])
    xs = [p.x for p in sweep.lines[0].points]
    assert max(xs) == pytest.approx(0.8 + CAR.rear_axle_to_front)
    assert "STOP" in entities["safety/state"].texts[0].text
    clear = status.model_copy(update={"engaged": False, "path_distance": None, "reason": "clear"})
    colour = {e.id: e for e in decoded(scene.sweep_scene(clear, 0.0, CAR)).entities}["safety/sweep"].triangles[0].color
    assert (colour.r, colour.g, colour.b) == pytest.approx(scene.SWEEP_CLEAR_RGBA[:3])
    seed = SafetyStatus(stamp=1.0, controller="seed", engaged=False, reason="clear", threshold=0.5)
    update = decoded(scene.sweep_scene(seed, 0.0, CAR))
    assert [d.id for d in update.deletions] == ["safety/sweep"]  # the seed's rule sweeps nothing


def test_the_grid_has_cell_zero_at_the_origin_and_rows_going_up():
    occupied = np.zeros((3, 4), dtype=bool)
    occupied[0, 2] = True  # bottom row (row 0 at the bottom, as decode_grid gives it), third column
    occupied[2, 0] = True  # top row, first column
    origin = Pose2D(x=-1.5, y=2.0, yaw=0.0)
    grid = decoded(scene.grid(encode_grid("t", occupied, 0.05, origin), 3.0))
    assert grid.frame_id == "map" and grid.column_count == 4
    assert (grid.pose.position.x, grid.pose.position.y) == (-1.5, 2.0)
    assert (grid.cell_size.x, grid.cell_size.y) == (0.05, 0.05)
    cells = np.frombuffer(grid.data, np.uint8).reshape(3, grid.row_stride)
    fields = {f.name: f.offset for f in grid.fields}
    assert set(fields) == {"red", "green", "blue", "alpha"}
    red = cells[:, fields["red"]::grid.cell_stride]
    np.testing.assert_array_equal(red == scene.OCCUPIED_RGBA[0], occupied)  # data row r is the grid's row r


def test_the_scan_keeps_its_beams_and_marks_invalid_ones_nan():
    scan = LaserScan(stamp=2.5, angle_min=-1.0, angle_max=1.0, angle_increment=0.5, scan_time=0.025, range_min=0.1,
                     range_max=10.0, ranges=[1.0, None, 20.0, 0.05, 3.0])
    fox = decoded(scene.laser_scan(scan))
    assert (fox.frame_id, fox.start_angle, fox.end_angle) == ("laser", -1.0, 1.0)
    np.testing.assert_array_equal(np.isnan(fox.ranges), [False, True, True, True, False])
    assert (fox.timestamp.seconds, fox.timestamp.nanos) == (2, 500_000_000)


def test_walls_in_the_laser_frame_and_deleted_when_not_seen():
    seed = WallLine(distance=0.9, slope=0.1, intercept=-0.9, angle=math.atan(0.1), points=50, rms_residual=0.01)
    robust = LineFeature(normal=(0.0, -1.0), distance=0.9, angle=0.0, inliers=200, along_min=-1.0, along_max=2.5,
                         rms_residual=0.01)
    estimate = WallEstimate(stamp=1.0, right=seed, right_robust=robust)
    update = decoded(scene.walls_scene(estimate, 3.0))
    lines = {e.id: [(p.x, p.y) for p in e.lines[0].points] for e in update.entities}
    np.testing.assert_allclose(lines["wall/right"], [(0.0, -0.9), (3.0, -0.6)], atol=EXACT)
    # The robust line n.p = d with n = (0, -1): y = -0.9, from along_min to along_max along (-n_y, n_x) = (1, 0).
    np.testing.assert_allclose(lines["wall/right_robust"], [(-1.0, -0.9), (2.5, -0.9)], atol=EXACT)
    assert all(e.frame_id == "laser" for e in update.entities)
    assert {d.id for d in update.deletions} == {"wall/left", "wall/left_robust", "wall/front"}


def test_the_path_and_the_distance_error():
    status = FollowerStatus(stamp=1.0, controller="pursuit", side=-1, desired_distance=1.0, estimated_distance=0.95,
                            speed=1.0, steering_angle=0.0, mode="follow", path=[(0.0, 0.1), (0.25, 0.05)])
    entity = decoded(scene.path_scene(status)).entities[0]
    assert entity.frame_id == "base_link" and not entity.frame_locked  # stays where it was planned
    np.testing.assert_allclose([(p.x, p.y) for p in entity.lines[0].points], [(0.0, 0.1), (0.25, 0.05)], atol=EXACT)
    assert [d.id for d in decoded(scene.path_scene(status.model_copy(update={"path": None}))).deletions] == ["path"]
    errors = scene.errors(state(wall_distance_right=0.9), status)
    assert errors["distance_error"] == pytest.approx(-0.1)  # true 0.9 - desired 1.0
    assert errors["estimate_error"] == pytest.approx(0.05)
    assert set(errors) == set(scene.ERRORS_SCHEMA["properties"])


def test_the_layout_shows_only_topics_and_fields_the_view_publishes():
    """racecar/view/layout.json (the Foxglove app's layout file): every topic its panels name is one
    the live view publishes, every plotted or indicated field is in that topic's schema."""
    layout = json.loads((Path(live.__file__).parent / "layout.json").read_text())
    drawn = {live.MAP_TOPIC, live.SCAN_TOPIC, live.TF_TOPIC, live.CAR_TOPIC, live.WALLS_TOPIC, live.PATH_TOPIC,
             live.SWEEP_TOPIC}
    fields = {live.topic(key): set(schema["properties"]) for key, schema in live.json_schemas().items()}
    fields[live.ERRORS_TOPIC] = set(scene.ERRORS_SCHEMA["properties"])
    panels = layout["configById"]
    three_d = [config for panel, config in panels.items() if panel.startswith("3D!")]
    assert three_d and all(set(config["topics"]) <= drawn for config in three_d)
    assert drawn - {live.TF_TOPIC} <= set(three_d[0]["topics"])  # all drawn (transforms need no entry)
    paths = [series["value"] for panel, config in panels.items() if panel.startswith("Plot!")
             for series in config["paths"]]
    paths += [config["path"] for panel, config in panels.items() if panel.startswith("Indicator!")]
    raw = [config["topicPath"] for panel, config in panels.items() if panel.startswith("RawMessages!")]
    assert paths and raw
    for path in paths:
        topic, field = path.split(".", 1)
        assert field in fields.get(topic, set()), f"{path}: no such field published"
    assert set(raw) <= set(fields)

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, once


def test_a_port_already_taken_is_an_os_error_racecar_view_reports():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        with pytest.raises(OSError, match="Address already in use"):
            live.FoxgloveLive("127.0.0.1", taken.getsockname()[1])
