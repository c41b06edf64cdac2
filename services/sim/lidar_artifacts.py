"""What a real 2-D LiDAR does that ray casting does not (pure, seeded by the caller's generator): mixed
pixels at depth edges, and returns lost, more of them at grazing incidence. The sources: docs/services/sim.md."""
from __future__ import annotations

import numpy as np

EDGE_CONTRAST = 4.0  # a depth edge's range step is at least this many times the steps beside it


def incidence(true_ranges: np.ndarray, angle_increment: float) -> np.ndarray:
    """Angle between each beam and the surface normal where it hits, rad (pi/2 where undefined)."""
    r = np.where(np.isfinite(true_ranges), true_ranges, np.nan)
    slope = np.gradient(r, angle_increment)  # dr/dphi, central differences inside
    out = np.arctan2(np.abs(slope), r)
    return np.where(np.isfinite(out), out, np.pi / 2)


def mixed_pixels(ranges: np.ndarray, rng: np.random.Generator, edge_jump: float, probability: float) -> np.ndarray:
    """At each depth edge (neighbouring true ranges more than `edge_jump` apart),
    the far-side beam returns a random blend of the two ranges with `probability`."""
    out = ranges.copy()
    if probability <= 0.0 or len(ranges) < 2:
        return out
    near, far = np.minimum(ranges[:-1], ranges[1:]), np.maximum(ranges[:-1], ranges[1:])
    both = np.isfinite(near) & np.isfinite(far)
    step = np.zeros(len(near))
    step[both] = far[both] - near[both]
    # A depth edge is a jump, not the steady growth of the steps along a wall seen at grazing
    # incidence: the step must also dwarf the steps on either side of it.
    padded = np.concatenate([[np.inf], step, [np.inf]])
    beside = np.minimum(padded[:-2], padded[2:])
    edge = both & (step > edge_jump) & (step > EDGE_CONTRAST * np.where(np.isfinite(beside), beside, 0.0))
    edges = np.flatnonzero(edge)
    hit = edges[rng.random(len(edges)) < probability]
    far_index = np.where(ranges[hit] > ranges[hit + 1], hit, hit + 1)
    weight = rng.random(len(hit))
    out[far_index] = near[hit] + weight * (far[hit] - near[hit])
    return out


def lost_returns(true_ranges: np.ndarray, angles_of_incidence: np.ndarray, rng: np.random.Generator,
                 dropout: float, grazing_start: float, grazing_dropout: float) -> np.ndarray:
    """Which beams return nothing: `dropout` anywhere, rising linearly from
    `grazing_start` to `grazing_dropout` at 90 degrees of incidence."""
    beyond = np.clip((angles_of_incidence - grazing_start) / (np.pi / 2 - grazing_start), 0.0, 1.0)
    p = dropout + (grazing_dropout - dropout) * beyond * (angles_of_incidence > grazing_start)
    return np.isfinite(true_ranges) & (rng.random(len(true_ranges)) < p)
