"""`sim/map` on the wire: the grid survives the PNG both ways, and a bad image is refused clearly."""
from __future__ import annotations

import base64

import numpy as np
import pytest

from runtime.occupancy import decode_grid, encode_grid
from runtime.params import SimParams, load
from schemas import Pose2D, decode, encode
from services.sim.grid import GridMap
from services.sim.maps import load_map, occupancy_message

MAPS = ["builtin:loop", "maps/levine.yaml"]


@pytest.mark.parametrize("spec", MAPS)
def test_the_map_survives_the_wire(spec):
    loaded = load_map(spec)
    message = decode(type(occupancy_message("x", loaded.static, 1.0)),
                     encode(occupancy_message(loaded.name, loaded.static, load(SimParams).map_view_resolution)))
    cells = decode_grid(message)
    if isinstance(loaded.static, GridMap):
        assert np.array_equal(cells, loaded.static.occupied)
        assert (message.origin.x, message.origin.y) == (loaded.static.origin.x, loaded.static.origin.y)
    # every wall of a course lies on an occupied cell
    walls = loaded.static.walls if not isinstance(loaded.static, GridMap) else np.zeros((0, 4))
    for x0, y0, _x1, _y1 in walls:
        col = int((x0 - message.origin.x) / message.resolution)
        row = int((y0 - message.origin.y) / message.resolution)
        assert cells[row - 1:row + 2, col - 1:col + 2].any()
    assert cells.shape == (message.height, message.width) and cells.any() and not cells.all()


def test_rows_run_bottom_up_in_the_grid_and_top_down_in_the_image():
    occupied = np.zeros((3, 4), dtype=bool)
    occupied[0, 0] = True  # the map's lower-left cell
    message = encode_grid("corner", occupied, 0.1, Pose2D(x=-1.0, y=-2.0))
    assert np.array_equal(decode_grid(message), occupied)


def test_an_image_that_is_not_the_grid_is_refused():
    message = encode_grid("m", np.ones((2, 2), dtype=bool), 0.1, Pose2D(x=0.0, y=0.0))
    with pytest.raises(ValueError, match="not an image"):
        decode_grid(message.model_copy(update={"png": base64.b64encode(b"garbage").decode()}))
    with pytest.raises(ValueError, match="the message says 3x2"):
        decode_grid(message.model_copy(update={"width": 3}))
