"""An occupancy grid on the wire (`sim/map`, schemas.OccupancyMap): cells as a
grey PNG the way a map_server image stores them (top row first, black
occupied), so a browser draws it as it is and a recording keeps it small."""
from __future__ import annotations

import base64
import io

import numpy as np
from PIL import Image, UnidentifiedImageError

from schemas import OccupancyMap, Pose2D

OCCUPIED_GREY, FREE_GREY = 0, 255


def encode_grid(name: str, occupied: np.ndarray, resolution: float, origin: Pose2D) -> OccupancyMap:
    """`occupied`: bool (rows, cols), row 0 at the bottom of the map (the sim's grid)."""
    occupied = np.asarray(occupied, dtype=bool)
    grey = np.where(occupied[::-1], OCCUPIED_GREY, FREE_GREY).astype(np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(grey, mode="L").save(buffer, format="PNG", optimize=True)
    return OccupancyMap(name=name, resolution=resolution, origin=origin, width=occupied.shape[1],
                        height=occupied.shape[0], png=base64.b64encode(buffer.getvalue()).decode("ascii"))


def decode_grid(message: OccupancyMap) -> np.ndarray:
    """The cells, bool (height, width), row 0 at the bottom; ValueError if the PNG is not the grid
    the message says."""
    try:
        image = Image.open(io.BytesIO(base64.b64decode(message.png, validate=True)))
        grey = np.asarray(image.convert("L"))
    except (ValueError, UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"map {message.name!r}: its png is not an image: {exc}") from exc
    if grey.shape != (message.height, message.width):
        raise ValueError(f"map {message.name!r}: image is {grey.shape[1]}x{grey.shape[0]} cells, "
                         f"the message says {message.width}x{message.height}")
    return grey[::-1] < (OCCUPIED_GREY + FREE_GREY) / 2
