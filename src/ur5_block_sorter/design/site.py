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
