"""Where a design will be built on the table: the world rectangle its blocks cover, for a scene
generator to keep free (sim.spawner.layout's keep_clear)."""
from __future__ import annotations

import math

from ur5_block_sorter.block_classes import block_class
from ur5_block_sorter.design.format import Design, PlacedBlock
from ur5_block_sorter.design.structure import resolve

#: Room left around the structure by default (m): the open fingers reach past a block's sides.
DEFAULT_MARGIN_M: float = 0.03


def footprint_corners_m(block: PlacedBlock) -> list[tuple[float, float]]:
    """World (x, y) (m) of the 4 corners of a resolved block's footprint: the class's length_m
    along the block's x (its long side, at yaw_rad about world z) and width_m along its y."""
    cls = block_class(block.class_name)
    c, s = math.cos(block.yaw_rad), math.sin(block.yaw_rad)
    x, y = block.centre_m[0], block.centre_m[1]
    half_l, half_w = cls.length_m / 2, cls.width_m / 2
    return [(x + c * u - s * v, y + s * u + c * v)
            for u, v in ((half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w))]


def site_rectangle_m(design: Design, margin_m: float = DEFAULT_MARGIN_M) -> tuple[float, float, float, float]:
    """The world axis-aligned rectangle (x_min, y_min, x_max, y_max), metres, on the table top,
    that covers every block footprint of the design (structure.resolve), grown by margin_m (m)
    on every side. ValueError for a design without blocks or a negative or non-finite margin."""
    if not (math.isfinite(margin_m) and margin_m >= 0.0):
        raise ValueError(f"margin_m = {margin_m!r} is not allowed; allowed: a finite number >= 0 (metres)")
    corners = [p for block in resolve(design) for p in footprint_corners_m(block)]
    if not corners:
        raise ValueError(f"design {design.name!r} has no blocks: it covers no part of the table")
    xs, ys = [p[0] for p in corners], [p[1] for p in corners]
    return (min(xs) - margin_m, min(ys) - margin_m, max(xs) + margin_m, max(ys) + margin_m)


def structure_top_z_m(design: Design) -> float:
    """World z (m) of the finished structure's highest point: the highest stud top of its
    blocks (structure.resolve: block centres at their levels)."""
    tops = [block.centre_m[2] - block_class(block.class_name).height_m / 2
            + block_class(block.class_name).top_of_studs_m for block in resolve(design)]
    if not tops:
        raise ValueError(f"design {design.name!r} has no blocks: it has no height")
    return max(tops)


def hidden_behind(point_m, box_min_m, box_max_m, eye_m) -> bool:
    """Whether the straight line of sight from eye_m to point_m (world, m) passes through the
    axis-aligned box [box_min_m, box_max_m] (world, m) before it reaches the point: a camera at
    eye_m cannot see the point past a structure that fills the box. A point inside the box
    counts as hidden."""
    p0, p1 = [float(v) for v in eye_m], [float(v) for v in point_m]
    t_in, t_out = 0.0, 1.0
    for a in range(3):
        d = p1[a] - p0[a]
        lo, hi = float(box_min_m[a]), float(box_max_m[a])
        if abs(d) < 1e-12:
            if not lo <= p0[a] <= hi:
                return False
            continue
        t0, t1 = (lo - p0[a]) / d, (hi - p0[a]) / d
        t_in, t_out = max(t_in, min(t0, t1)), min(t_out, max(t0, t1))
        if t_in > t_out:
            return False
    return True
