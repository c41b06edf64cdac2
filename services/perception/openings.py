"""Where a side wall ends ahead, is it an opening the car could turn into?

The robust fit gives a wall segment's extent; its forward end may be a real
end (a side corridor, a doorway, the corner of a block) or only where the
fit stopped looking (its range limit, a missed return). The scan's returns
decide: the opening runs from the end to the first return lying back on the
wall's line (where the wall resumes; a wall stepped back less than the
tolerance is the same wall), and it is one only if some beam crossed the line
in that gap and returned from behind it; how far behind is its depth. Lost
returns are no evidence either way, so a run of them on a grazing wall is not
an opening. The rule is compiled in kernels.opening_past; perception's one
call per scan applies it past each robust side wall's forward end."""
from __future__ import annotations

from schemas import Opening

# The opening's depth is what the deepest beams through it saw (a beam at a
# shallow angle sees only a little way in, so a median understates a side
# corridor); the 90th percentile, not the maximum, so one beam through a
# crack does not make a room.
DEPTH_PERCENTILE = 90


def opening(end: float, far_side: float, depth: float) -> Opening:
    """The opening from the wall's end to where it resumes, as perception reports it (to 0.1 mm)."""
    return Opening(start=round(float(end), 4), width=round(far_side - end, 4), depth=round(depth, 4))

