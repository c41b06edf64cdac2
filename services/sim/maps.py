"""Maps: ROS map_server map files (YAML + PGM/PNG image) and the built-in
courses, behind one spec string: `builtin:NAME` or a path to a map YAML.

map_server's occupancy rules (ROS 2 nav2_map_server, "trinary" mode by
default): a pixel's value v (the mean of its colour channels) gives
p = (255 - v) / 255, or v / 255 with `negate: 1`; p > occupied_thresh is
occupied, p < free_thresh is free, anything between is unknown. Unknown cells
count as obstacles, as in racecar_simulator. In "scale" mode a transparent
pixel is unknown; in "raw" mode v is the occupancy in percent (0..100),
anything above 100 unknown. `origin` [x, y, yaw] is the world pose of the
lower-left pixel."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from runtime.occupancy import encode_grid
from runtime.params import names_a_file
from schemas import OccupancyMap, Pose2D
from schemas.validation import first_error
from services.sim.courses import Course, get_course
from services.sim.geometry import Pose
from services.sim.grid import GridMap, rasterize
from services.sim.world import StaticMap, World

BUILTIN = "builtin:"
Finite = Annotated[float, Field(allow_inf_nan=False)]


class MapError(ValueError):
    """A map file that cannot be loaded."""


class MapYaml(BaseModel):
    """A map_server map YAML file: the image, m per pixel, the lower-left pixel's pose, and how pixel values read as
    occupancy."""

    model_config = ConfigDict(extra="ignore")  # map_server files often carry extra keys
    image: str
    resolution: float = Field(gt=0, allow_inf_nan=False)
    origin: tuple[Finite, Finite, Finite] = Field(description="x, y, yaw of the lower-left pixel")
    negate: Literal[0, 1] = 0
    occupied_thresh: float = Field(0.65, ge=0, le=1)
    free_thresh: float = Field(0.196, ge=0, le=1)
    mode: Literal["trinary", "scale", "raw"] = "trinary"


def occupancy_from_image(pixels: np.ndarray, meta: MapYaml) -> np.ndarray:
    """Boolean obstacle grid (True = occupied or unknown), same orientation as the image."""
    alpha = None
    if pixels.ndim == 3:
        if pixels.shape[2] in (2, 4):  # LA or RGBA
            alpha, pixels = pixels[..., -1], pixels[..., :-1]
        value = pixels.astype(float).mean(axis=2)
    else:
        value = pixels.astype(float)
    if meta.mode == "raw":
        occupied = value > meta.occupied_thresh * 100
        free = value < meta.free_thresh * 100
        return occupied | ~free | (value > 100)  # > 100: unknown
    p = value / 255.0 if meta.negate else (255.0 - value) / 255.0
    free = p < meta.free_thresh
    if meta.mode == "scale" and alpha is not None:
        free &= alpha > 0  # transparent: unknown
    return ~free  # occupied or unknown


def _eight_bit(image: Image.Image) -> np.ndarray:
    """Pixel values on map_server's 0..255 scale, whatever the image's mode."""
    if image.mode in ("P", "PA"):
        image = image.convert("LA")
    if image.mode == "1":
        image = image.convert("L")  # bool pixels would read as 0/1
    pixels = np.asarray(image)
    if pixels.dtype.itemsize > 1:  # 16- or 32-bit grey (I;16, I): rescale to 8 bits
        pixels = pixels.astype(float) / float(np.iinfo(np.uint16).max) * 255.0
    return pixels


def load_map_file(path: str | Path, free_thresh: float | None = None) -> GridMap:
    """The grid of a map_server YAML file; `free_thresh` in place of the file's
    (a stricter one keeps only what the map surveyed free, not its background)."""
    path = Path(path)
    try:
        meta = MapYaml.model_validate(yaml.safe_load(path.read_text()))
        if free_thresh is not None:
            meta = MapYaml.model_validate({**meta.model_dump(), "free_thresh": free_thresh})
    except OSError as exc:
        raise MapError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise MapError(f"{path}: not valid YAML: {exc}") from None
    except ValidationError as exc:
        raise MapError(f"{path.name}: {first_error(exc)}") from None
    if meta.free_thresh >= meta.occupied_thresh:
        raise MapError(f"{path.name}: free_thresh ({meta.free_thresh}) must be below occupied_thresh "
                       f"({meta.occupied_thresh})")
    image_path = (path.parent / meta.image) if not Path(meta.image).is_absolute() else Path(meta.image)
    try:
        with Image.open(image_path) as image:
            pixels = _eight_bit(image)
    except (OSError, UnidentifiedImageError) as exc:
        raise MapError(f"{path.name}: image {meta.image!r}: {exc}") from None
    if pixels.ndim == 3 and pixels.shape[2] not in (2, 3, 4):
        raise MapError(f"{path.name}: image {meta.image!r} has {pixels.shape[2]} channels")
    occupied = occupancy_from_image(pixels, meta)[::-1]  # image row 0 is the top of the map
    x, y, yaw = meta.origin
    return GridMap(occupied, meta.resolution, Pose(x, y, yaw))


@dataclass(frozen=True)
class LoadedMap:
    """A map ready to drive in: its name, its static map, its named starts and the obstacles it comes with."""

    name: str
    static: StaticMap
    starts: dict[str, Pose]
    obstacles: tuple[tuple[float, float, float], ...]

    def world(self) -> World:
        """A new world on this map, with its obstacles."""
        return World(self.static, list(self.obstacles))


def load_map(spec: str, base_dir: Path | None = None) -> LoadedMap:
    """`builtin:NAME` (or a bare built-in name) or the path of a map YAML,
    relative to `base_dir` if given."""
    name = spec[len(BUILTIN):] if spec.startswith(BUILTIN) else spec
    if spec.startswith(BUILTIN) or not names_a_file(name):
        course: Course = get_course(name)
        return LoadedMap(course.name, course.world().static, course.starts, course.obstacles)
    path = Path(spec) if base_dir is None or Path(spec).is_absolute() else base_dir / spec
    grid = load_map_file(path)
    return LoadedMap(str(path), grid, {}, ())


def builtin(name: str) -> str:
    """The map spec of a built-in course."""
    return BUILTIN + name


def builtin_name(spec: str) -> str | None:
    """The course a `builtin:NAME` spec names, or None for a map file."""
    return spec[len(BUILTIN):] if spec.startswith(BUILTIN) else None


def occupancy_message(name: str, static: StaticMap, resolution: float) -> OccupancyMap:
    """The map as `sim/map` serves it: a grid map as it is, wall segments drawn at `resolution`."""
    grid = static if isinstance(static, GridMap) else rasterize(static.walls, resolution)
    return encode_grid(name, grid.occupied, grid.resolution, Pose2D(x=grid.origin.x, y=grid.origin.y,
                                                                    yaw=grid.origin.yaw))
