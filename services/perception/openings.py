"""Where a side wall ends ahead, is it an opening the car could turn into?

The robust fit gives a wall segment's extent; its forward end may be a real
end (a side corridor, a doorway, the corner of a block) or only where the
fit stopped looking (its range limit, a missed return). The scan's returns
decide: the opening runs from the end to the first return lying back on the
wall's line (where the wall resumes; a wall stepped back less than the
tolerance is the same wall), and it is one only if some beam crossed the line
in that gap and returned from behind it; how far behind is its depth. Lost
returns are no evidence either way, so a run of them on a grazing wall is not
an opening."""
from __future__ import annotations

import numpy as np

from runtime.lines import forward_direction, forward_end
from runtime.params import PerceptionParams
from schemas import Opening
from services.perception import kernels
from services.perception.beams import Beams
from services.perception.robust_fit import Line

# The opening's depth is what the deepest beams through it saw (a beam at a
# shallow angle sees only a little way in, so a median understates a side
# corridor); the 90th percentile, not the maximum, so one beam through a
# crack does not make a room.
DEPTH_PERCENTILE = 90


def opening_past_end(line: Line, beams: Beams, params: PerceptionParams) -> Opening | None:
    """The opening past the wall's forward end, or None if the wall goes on there."""
    t, _ = forward_direction(line.nx, line.ny)
    end = forward_end(line.nx, line.ny, line.along_min, line.along_max)
    # The wall resumes at the first return back on its line past the end (a step back within the
    # tolerance, a pilaster or a recess, is the same wall); what was seen through the gap are the
    # returns behind the line whose beams crossed it between the end and the far side.
    seen, far_side, depth = kernels.opening_past(
        beams.ranges, beams.x, beams.y, line.nx, line.ny, line.c, float(t[0]), float(t[1]), end,
        params.opening_tolerance, params.opening_step, params.opening_check_length, DEPTH_PERCENTILE)
    return opening(end, far_side, depth) if seen else None


def opening(end: float, far_side: float, depth: float) -> Opening:
    """The opening from the wall's end to where it resumes, as perception reports it (to 0.1 mm)."""
    return Opening(start=round(float(end), 4), width=round(far_side - end, 4), depth=round(depth, 4))


def opening_ahead(line: Line, angles: np.ndarray, ranges: np.ndarray, params: PerceptionParams) -> Opening | None:
    """`opening_past_end` in one scan (`ranges` has NaN for invalid beams)."""
    return opening_past_end(line, Beams.of(angles, ranges), params)
