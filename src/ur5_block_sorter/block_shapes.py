"""The shape of each block class's body: the profile of its top along the long side.

One definition for the simulation's meshes (sim.block_models), the synthetic ray caster of the
tests (vision.synthetic) and whoever reasons about tops (vision.top_shape). Block frame as in
block_classes: origin at the body centre, x along the long side, z up; metres.

- STUDS: flat, one stud per footprint unit.
- CHAMFER: the first unit (x < 0 side) flat with its studs, the rest a straight slope down
  to LOW_END_FRACTION of the body height at the far end.
- FILLET: the first unit flat with its studs, the rest a convex quarter-ellipse down to
  LOW_END_FRACTION of the body height.
- TWINFILLET: no studs; a narrow flat ridge in the middle and a convex quarter-ellipse on
  each side down to LOW_END_FRACTION of the body height.
Every profile is convex.
"""
from __future__ import annotations

import math

import numpy as np

from ur5_block_sorter.block_classes import UNIT_XY_M, BlockClass

CURVE_SEGMENTS: int = 10
LOW_END_FRACTION: float = 0.25   # height of a sloped end, fraction of the body height
RIDGE_HALF_M: float = 0.1 * UNIT_XY_M


def top_profile(cls: BlockClass) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """(points (k, 2) of the top profile (x, z) from x = -L/2 to +L/2, stud x-ranges).

    The stud ranges are the x intervals of the flat top that carry studs."""
    L, H = cls.length_m, cls.height_m
    top, low = H / 2, -H / 2 + LOW_END_FRACTION * H
    if cls.top == "STUDS":
        return np.array([[-L / 2, top], [L / 2, top]]), [(-L / 2, L / 2)]
    if cls.top == "CHAMFER":
        x0 = -L / 2 + UNIT_XY_M
        return np.array([[-L / 2, top], [x0, top], [L / 2, low]]), [(-L / 2, x0)]
    if cls.top == "FILLET":
        x0 = -L / 2 + UNIT_XY_M
        t = np.linspace(0.0, math.pi / 2, CURVE_SEGMENTS + 1)
        xs = x0 + (L / 2 - x0) * np.sin(t)
        zs = low + (top - low) * np.cos(t)
        pts = np.vstack([[[-L / 2, top]], np.column_stack([xs, zs])])
        return pts, [(-L / 2, x0)]
    if cls.top == "TWINFILLET":
        t = np.linspace(0.0, math.pi / 2, CURVE_SEGMENTS + 1)
        span = L / 2 - RIDGE_HALF_M
        right = np.column_stack([RIDGE_HALF_M + span * np.sin(t), low + (top - low) * np.cos(t)])
        left = right[::-1] * np.array([-1.0, 1.0])
        return np.vstack([left, right]), []
    raise ValueError(f"unknown top shape {cls.top!r}")
