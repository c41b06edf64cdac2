"""Unit tests of services/sim/maps.py: ROS map_server map files (YAML +
PGM/PNG), the occupancy rules, the image-to-world frame convention, errors,
and the `builtin:NAME` / path spec of `load_map`."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from sim_reference import grid_to_image

from runtime.params import CarParams, load
from services.sim.courses import COURSES
from services.sim.geometry import Footprint, Pose
from services.sim.grid import GridMap, rasterize
from services.sim.maps import (
    MapError,
    MapYaml,
    load_map,
    load_map_file,
    occupancy_from_image,
)
from services.sim.world import SegmentMap

RES = 0.1
CAR = load(CarParams)
FOOTPRINT = Footprint(-CAR.rear_axle_to_back, CAR.rear_axle_to_front, CAR.width / 2)


def write_map(tmp_path: Path, pixels: np.ndarray, name: str = "map", ext: str = "pgm",
              resolution: float = RES, origin=(0.0, 0.0, 0.0), extra: str = "") -> Path:
    """Save `pixels` as an image and a map_server YAML beside it; returns the YAML path."""
    Image.fromarray(pixels).save(tmp_path / f"{name}.{ext}")
    yaml_path = tmp_path / f"{name}.yaml"
    yaml_path.write_text(f"image: {name}.{ext}\nresolution: {resolution}\n"
                         f"origin: [{origin[0]}, {origin[1]}, {origin[2]}]\n{extra}")
    return yaml_path


def white(rows: int, cols: int) -> np.ndarray:
    return np.full((rows, cols), 254, dtype=np.uint8)


def meta(**kw) -> MapYaml:
    return MapYaml(image="x.pgm", resolution=RES, origin=(0.0, 0.0, 0.0), **kw)


# ------------------------------------------------------------ image formats


def test_pgm_mode_l_black_is_occupied_white_is_free(tmp_path):
    px = white(4, 6)
    px[0, :] = 0
    path = write_map(tmp_path, px)
    assert Image.open(tmp_path / "map.pgm").mode == "L"
    grid = load_map_file(path)
    assert isinstance(grid, GridMap)
    assert grid.occupied.shape == (4, 6)
    assert grid.resolution == RES
    # image row 0 (the top) is grid row 3
    assert grid.occupied[3].all()
    assert not grid.occupied[:3].any()


def test_png_loads_like_pgm(tmp_path):
    px = white(5, 5)
    px[2, 1:4] = 0
    pgm = load_map_file(write_map(tmp_path, px, name="a", ext="pgm"))
    png = load_map_file(write_map(tmp_path, px, name="b", ext="png"))
    np.testing.assert_array_equal(pgm.occupied, png.occupied)
    assert png.occupied.sum() == 3


def test_rgb_channels_are_averaged(tmp_path):
    px = np.full((1, 4, 3), 254, dtype=np.uint8)
    px[0, 0] = (255, 0, 0)  # mean 85: p = 0.667 > 0.65, occupied
    px[0, 1] = (255, 255, 200)  # mean 236.7: p = 0.072, free
    px[0, 2] = (0, 255, 255)  # mean 170: p = 0.333, unknown -> obstacle
    px[0, 3] = (240, 250, 245)  # mean 245: free
    grid = load_map_file(write_map(tmp_path, px, ext="png"))
    np.testing.assert_array_equal(grid.occupied[0], [True, False, True, False])
    # a pure-red pixel would be free if only the red channel were read
    direct = occupancy_from_image(px, meta())
    np.testing.assert_array_equal(direct[0], [True, False, True, False])


def test_rgba_scale_mode_transparent_is_unknown(tmp_path):
    px = np.full((1, 3, 4), 255, dtype=np.uint8)
    px[0, 1, 3] = 0  # white but fully transparent: unknown -> obstacle
    px[0, 2, :3] = 0  # black, opaque: occupied
    grid = load_map_file(write_map(tmp_path, px, ext="png", extra="mode: scale\n"))
    np.testing.assert_array_equal(grid.occupied[0], [False, True, True])


def test_rgba_trinary_mode_ignores_alpha():
    px = np.full((1, 2, 4), 255, dtype=np.uint8)
    px[0, 1, 3] = 0
    np.testing.assert_array_equal(occupancy_from_image(px, meta())[0], [False, False])


def test_grey_alpha_image_scale_mode():
    px = np.zeros((1, 3, 2), dtype=np.uint8)
    px[0, :, 0] = (255, 255, 0)
    px[0, :, 1] = (255, 0, 255)
    np.testing.assert_array_equal(occupancy_from_image(px, meta(mode="scale"))[0], [False, True, True])


def test_negate_swaps_black_and_white(tmp_path):
    px = white(2, 3)
    px[0, 0] = 0
    grid = load_map_file(write_map(tmp_path, px, extra="negate: 1\n"))
    # with negate, p = v/255: white (254) is occupied, black free
    np.testing.assert_array_equal(grid.occupied, [[True, True, True], [False, True, True]])


def test_palette_image_is_converted(tmp_path):
    px = white(2, 2)
    px[1, 1] = 0
    image = Image.fromarray(px).convert("P")
    image.save(tmp_path / "p.png")
    (tmp_path / "p.yaml").write_text("image: p.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    grid = load_map_file(tmp_path / "p.yaml")
    np.testing.assert_array_equal(grid.occupied, [[False, True], [False, False]])


def test_one_bit_image_is_read_as_black_and_white(tmp_path):
    px = np.ones((3, 4), dtype=bool)  # True = white
    px[1, 2] = False  # one black pixel
    Image.fromarray(px).save(tmp_path / "bw.png")
    assert Image.open(tmp_path / "bw.png").mode == "1"
    (tmp_path / "bw.yaml").write_text("image: bw.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    grid = load_map_file(tmp_path / "bw.yaml")
    expected = np.zeros((3, 4), dtype=bool)
    expected[1, 2] = True  # image row 1 of 3 -> grid row 1
    np.testing.assert_array_equal(grid.occupied, expected)


def test_sixteen_bit_mid_grey_is_unknown(tmp_path):
    px = np.full((1, 3), 65535, dtype=np.uint16)
    px[0, 1] = 32768  # mid grey: p ~ 0.5, between the thresholds -> unknown -> obstacle
    px[0, 2] = 0  # black
    grid = load_map_file(write_map(tmp_path, px, ext="png"))
    np.testing.assert_array_equal(grid.occupied[0], [False, True, True])


# ----------------------------------------------------------- thresholds


def p_of(v: int) -> float:
    return (255 - v) / 255


@pytest.mark.parametrize("negate", [0, 1])
def test_trinary_threshold_every_grey_level(negate):
    """Obstacle iff p = (255 - v)/255 (v/255 negated) >= free_thresh (occupied or unknown)."""
    m = meta(negate=negate)
    levels = np.arange(256, dtype=np.uint8).reshape(16, 16)
    got = occupancy_from_image(levels, m)
    expected = [[(v / 255 if negate else p_of(v)) >= m.free_thresh for v in row] for row in levels.tolist()]
    np.testing.assert_array_equal(got, expected)
    # with the defaults, grey levels 0..205 are obstacles (205, map_saver's unknown, has p = 0.19608 > 0.196)
    # and 206..255 free
    if not negate:
        assert got.ravel().tolist() == [v <= 205 for v in range(256)]


def test_mid_grey_between_thresholds_is_an_obstacle(tmp_path):
    # 205 is map_saver's "unknown": p = 50/255 = 0.196..., just above free_thresh 0.196
    px = np.array([[254, 205, 128, 0]], dtype=np.uint8)
    assert 0.196 < p_of(205) < 0.65 and 0.196 < p_of(128) < 0.65
    grid = load_map_file(write_map(tmp_path, px))
    np.testing.assert_array_equal(grid.occupied[0], [False, True, True, True])


def test_threshold_boundaries_are_exact():
    # free_thresh exactly equal to p(v) is not free (free needs p < free_thresh)
    v = 204  # p = 51/255 = 0.2 exactly
    px = np.array([[v, v + 1]], dtype=np.uint8)
    at = occupancy_from_image(px, meta(free_thresh=p_of(v), occupied_thresh=0.9))
    np.testing.assert_array_equal(at[0], [True, False])
    # occupied_thresh does not change the obstacle set (unknown counts as obstacle)
    for occ in (0.3, 0.65, 0.99):
        got = occupancy_from_image(px, meta(free_thresh=0.1, occupied_thresh=occ))
        np.testing.assert_array_equal(got[0], [True, True])


def test_custom_free_thresh_from_yaml(tmp_path):
    px = np.array([[254, 230, 200]], dtype=np.uint8)  # p = 0.004, 0.098, 0.216
    grid = load_map_file(write_map(tmp_path, px, extra="free_thresh: 0.05\noccupied_thresh: 0.5\n"))
    np.testing.assert_array_equal(grid.occupied[0], [False, True, True])
    grid = load_map_file(write_map(tmp_path, px, name="b", extra="free_thresh: 0.25\noccupied_thresh: 0.5\n"))
    np.testing.assert_array_equal(grid.occupied[0], [False, False, False])


def test_raw_mode_values_are_percent():
    values = np.array([[0, 10, 19, 20, 50, 64, 66, 100, 101, 255]], dtype=np.uint8)
    got = occupancy_from_image(values, meta(mode="raw"))[0]
    # free below 19.6 %, occupied above 65 %, unknown between and above 100: obstacle
    np.testing.assert_array_equal(got, [False, False, False, True, True, True, True, True, True, True])


def test_raw_mode_from_file_ignores_negate(tmp_path):
    px = np.array([[0, 101]], dtype=np.uint8)
    for negate in (0, 1):
        grid = load_map_file(write_map(tmp_path, px, name=f"r{negate}", extra=f"mode: raw\nnegate: {negate}\n"))
        np.testing.assert_array_equal(grid.occupied[0], [False, True])


# ------------------------------------------------------------ world frame


@pytest.mark.parametrize("r, c", [(0, 0), (0, 6), (4, 0), (4, 6), (1, 3), (3, 5)])
def test_single_black_pixel_lands_in_flipped_row(tmp_path, r, c):
    rows, cols = 5, 7
    px = white(rows, cols)
    px[r, c] = 0
    grid = load_map_file(write_map(tmp_path, px, origin=(2.0, -1.0, 0.0)))
    assert np.argwhere(grid.occupied).tolist() == [[rows - 1 - r, c]]
    # the cell's centre in the world: origin is the lower-left corner of the lower-left pixel
    i, j = rows - 1 - r, c
    wx, wy = grid.to_world((j + 0.5) * RES, (i + 0.5) * RES)
    assert wx == pytest.approx(2.0 + (c + 0.5) * RES)
    assert wy == pytest.approx(-1.0 + (rows - 1 - r + 0.5) * RES)


def test_lower_left_pixel_is_at_origin(tmp_path):
    px = white(3, 4)
    px[2, 0] = 0  # bottom-left pixel of the image
    grid = load_map_file(write_map(tmp_path, px, origin=(-3.5, 7.25, 0.0)))
    assert grid.occupied[0, 0] and grid.occupied.sum() == 1
    assert grid.origin == Pose(-3.5, 7.25, 0.0)
    # a world point just inside the origin corner maps to grid cell (0, 0)
    gx, gy = grid.to_grid(-3.5 + 0.01, 7.25 + 0.01)
    assert (math.floor(gx / RES), math.floor(gy / RES)) == (0, 0)


def test_to_grid_and_to_world_with_yaw_pi_over_2(tmp_path):
    px = white(3, 4)
    grid = load_map_file(write_map(tmp_path, px, origin=(1.0, 2.0, math.pi / 2)))
    assert grid.origin.yaw == pytest.approx(math.pi / 2)
    # the grid's x axis points along world +y, its y axis along world -x
    assert grid.to_world(1.0, 0.0) == pytest.approx((1.0, 3.0))
    assert grid.to_world(0.0, 1.0) == pytest.approx((0.0, 2.0))
    gx, gy = grid.to_grid(1.0, 3.0)
    assert (float(gx), float(gy)) == pytest.approx((1.0, 0.0))
    gx, gy = grid.to_grid(0.0, 2.0)
    assert (float(gx), float(gy)) == pytest.approx((0.0, 1.0))
    # vectorised and inverse of each other
    xs, ys = np.array([0.3, -1.2, 5.0]), np.array([4.0, 0.5, -2.0])
    gx, gy = grid.to_grid(xs, ys)
    back = [grid.to_world(a, b) for a, b in zip(gx, gy)]
    np.testing.assert_allclose(back, np.column_stack([xs, ys]), atol=1e-12)


def test_rotated_map_black_pixel_world_position(tmp_path):
    rows, cols = 4, 6
    px = white(rows, cols)
    px[0, 5] = 0  # top-right pixel -> grid cell (3, 5)
    grid = load_map_file(write_map(tmp_path, px, origin=(1.0, 2.0, math.pi / 2)))
    assert np.argwhere(grid.occupied).tolist() == [[3, 5]]
    gx, gy = (5 + 0.5) * RES, (3 + 0.5) * RES
    # rotated by +90 deg: world = origin + (-gy, gx)
    assert grid.to_world(gx, gy) == pytest.approx((1.0 - gy, 2.0 + gx))
    # a ray from the world origin corner heading along world +y (the grid's +x)
    # at the height of grid row 3 hits that cell
    start = grid.to_world(0.01, gy)
    r = grid.cast(start, np.array([math.pi / 2]), 10.0)[0]
    assert 5 * RES - 0.01 - 1e-9 <= r <= 6 * RES


# ---------------------------------------------------------------- errors


def base_yaml(**fields) -> str:
    values = {"image": "map.pgm", "resolution": "0.05", "origin": "[0, 0, 0]", **fields}
    return "".join(f"{k}: {v}\n" for k, v in values.items() if v is not None)


def test_missing_image_file(tmp_path):
    path = tmp_path / "nomap.yaml"
    path.write_text(base_yaml(image="missing.pgm"))
    with pytest.raises(MapError, match=r"nomap\.yaml") as exc:
        load_map_file(path)
    assert "missing.pgm" in str(exc.value)


def test_image_that_is_not_an_image(tmp_path):
    (tmp_path / "map.pgm").write_text("this is not an image")
    path = tmp_path / "bad.yaml"
    path.write_text(base_yaml())
    with pytest.raises(MapError, match=r"bad\.yaml.*map\.pgm"):
        load_map_file(path)


def test_missing_yaml_file(tmp_path):
    with pytest.raises(MapError, match=r"absent\.yaml") as exc:
        load_map_file(tmp_path / "absent.yaml")
    assert "cannot read" in str(exc.value)


@pytest.mark.parametrize("resolution", ["0", "-0.05", ".nan", ".inf"])
def test_bad_resolution(tmp_path, resolution):
    Image.fromarray(white(2, 2)).save(tmp_path / "map.pgm")
    path = tmp_path / "res.yaml"
    path.write_text(base_yaml(resolution=resolution))
    with pytest.raises(MapError, match=r"^res\.yaml: resolution: "):
        load_map_file(path)


@pytest.mark.parametrize("free, occ", [(0.65, 0.65), (0.7, 0.65), (0.9, 0.1)])
def test_free_thresh_not_below_occupied_thresh(tmp_path, free, occ):
    Image.fromarray(white(2, 2)).save(tmp_path / "map.pgm")
    path = tmp_path / "th.yaml"
    path.write_text(base_yaml(free_thresh=free, occupied_thresh=occ))
    with pytest.raises(MapError, match=r"^th\.yaml: ") as exc:
        load_map_file(path)
    assert "free_thresh" in str(exc.value) and "occupied_thresh" in str(exc.value)


@pytest.mark.parametrize("field, value", [("occupied_thresh", "1.5"), ("free_thresh", "-0.1"),
                                          ("mode", "weird"), ("negate", "2"), ("origin", "[0, 0]")])
def test_out_of_range_fields_name_the_field(tmp_path, field, value):
    path = tmp_path / "f.yaml"
    path.write_text(base_yaml(**{field: value}))
    with pytest.raises(MapError, match=rf"^f\.yaml: {field}"):
        load_map_file(path)


@pytest.mark.parametrize("missing", ["image", "resolution", "origin"])
def test_missing_required_field(tmp_path, missing):
    path = tmp_path / "m.yaml"
    path.write_text(base_yaml(**{missing: None}))
    with pytest.raises(MapError, match=rf"^m\.yaml: {missing}: "):
        load_map_file(path)


@pytest.mark.parametrize("text", ["image: [unclosed\nresolution: 0.05\n", "key: : :\n  - bad\n\tindent"])
def test_non_yaml_text(tmp_path, text):
    path = tmp_path / "junk.yaml"
    path.write_text(text)
    with pytest.raises(MapError, match=r"junk\.yaml") as exc:
        load_map_file(path)
    assert "YAML" in str(exc.value)


def test_yaml_that_is_not_a_mapping(tmp_path):
    path = tmp_path / "scalar.yaml"
    path.write_text("just some words\n")
    with pytest.raises(MapError, match=r"^scalar\.yaml: "):
        load_map_file(path)


def test_extra_keys_are_ignored(tmp_path):
    path = write_map(tmp_path, white(2, 2), extra="unknown_key: 3\nmetadata: {a: 1}\n")
    assert not load_map_file(path).occupied.any()


def test_absolute_image_path(tmp_path):
    sub = tmp_path / "images"
    sub.mkdir()
    px = white(2, 2)
    px[0, 0] = 0
    Image.fromarray(px).save(sub / "abs.pgm")
    path = tmp_path / "abs.yaml"
    path.write_text(base_yaml(image=str(sub / "abs.pgm")))
    assert load_map_file(path).occupied.sum() == 1


def test_non_finite_origin_is_rejected(tmp_path):
    Image.fromarray(white(2, 2)).save(tmp_path / "map.pgm")
    path = tmp_path / "nan.yaml"
    path.write_text(base_yaml(origin="[.nan, 0, 0]"))
    with pytest.raises(MapError, match=r"nan\.yaml: origin"):
        load_map_file(path)


# --------------------------------------------------------------- load_map


def test_builtin_spec_and_bare_name_give_the_course():
    a = load_map("builtin:u_course")
    b = load_map("u_course")
    for loaded in (a, b):
        assert loaded.name == "u_course"
        assert isinstance(loaded.static, SegmentMap)
        assert set(loaded.starts) == {"right", "left"}
        assert loaded.world().contact(loaded.starts["right"], FOOTPRINT) is None
    np.testing.assert_array_equal(a.static.walls, b.static.walls)
    assert a.static.walls.shape == COURSES["u_course"]().walls.shape


def test_builtin_course_obstacles_carried():
    loaded = load_map("builtin:straight_wall")
    assert loaded.obstacles == ((10.0, 1.0, 0.15),)
    np.testing.assert_array_equal(loaded.world().obstacles, [[10.0, 1.0, 0.15]])


def test_unknown_builtin_names_the_courses():
    with pytest.raises(ValueError, match="nope") as exc:
        load_map("builtin:nope")
    for name in COURSES:
        assert name in str(exc.value)


def test_relative_path_resolved_against_base_dir(tmp_path, monkeypatch):
    sub = tmp_path / "maps"
    sub.mkdir()
    px = white(3, 3)
    px[1, 1] = 0
    write_map(sub, px, name="room")
    monkeypatch.chdir(tmp_path.parent)  # the relative path must not be taken from the cwd
    loaded = load_map("maps/room.yaml", base_dir=tmp_path)
    assert isinstance(loaded.static, GridMap)
    assert loaded.static.occupied.sum() == 1
    assert loaded.starts == {} and loaded.obstacles == ()
    assert Path(loaded.name) == tmp_path / "maps" / "room.yaml"
    with pytest.raises(MapError):
        load_map("maps/room.yaml", base_dir=tmp_path.parent)


def test_absolute_path_ignores_base_dir(tmp_path):
    path = write_map(tmp_path, white(2, 2), name="abs")
    loaded = load_map(str(path), base_dir=Path("/nonexistent"))
    assert isinstance(loaded.static, GridMap)


def test_yml_extension_is_a_path(tmp_path):
    Image.fromarray(white(2, 2)).save(tmp_path / "map.pgm")
    (tmp_path / "m.yml").write_text(base_yaml())
    assert isinstance(load_map("m.yml", base_dir=tmp_path).static, GridMap)


# -------------------------------------------------------------- round trip


def test_grid_to_image_round_trip(tmp_path):
    walls = np.array([[0, 0, 3, 0], [3, 0, 3, 2], [3, 2, 0, 2], [0, 2, 0, 0], [1, 0.5, 2, 1.5]], dtype=float)
    grid = rasterize(walls, 0.05, margin=0.3)
    image = grid_to_image(grid)
    assert image.dtype == np.uint8 and image.shape == grid.occupied.shape
    assert set(np.unique(image)) == {0, 254}
    np.testing.assert_array_equal(image[::-1] == 0, grid.occupied)  # row 0 of the image is the top
    Image.fromarray(image).save(tmp_path / "rt.pgm")
    o = grid.origin
    (tmp_path / "rt.yaml").write_text(f"image: rt.pgm\nresolution: {grid.resolution!r}\n"
                                      f"origin: [{float(o.x)!r}, {float(o.y)!r}, {float(o.yaw)!r}]\n")
    back = load_map_file(tmp_path / "rt.yaml")
    np.testing.assert_array_equal(back.occupied, grid.occupied)
    assert back.resolution == grid.resolution
    assert back.origin == grid.origin
    angles = np.linspace(-math.pi, math.pi, 90, endpoint=False)
    np.testing.assert_array_equal(back.cast((1.5, 1.0), angles, 10.0), grid.cast((1.5, 1.0), angles, 10.0))

