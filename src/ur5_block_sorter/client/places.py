"""Where the client sets down a block that is not going to its slot: a look-again spot on the
table near the camera, or a spot of the reject tray. Pure geometry, world frame, metres.

Look again. A block vision is not sure of (more than one possible class: a far block whose
sloped end faces away, an X1-Y1-Z2 that could be a CHAMFER with its slope behind its own stud)
is set down where the camera sees it best: on the table's near part (x <= 0.27 m: the camera
looks down on it at 37-45 degrees, steeper than any block's slope, 27-31 degrees), on a spot
clear of everything vision saw, turned so that its sides stand at 45 degrees to the camera's
line of sight. Then neither end faces away from the camera, and no part can hide behind the
studs (which hide a slope that runs straight away from the camera even near it). A second look
turns it a quarter turn further.

Reject. A block still not sure after its looks goes to the reject tray beside the table
(world.REJECT_SPOTS_XY_M), outside the area vision looks at, and is reported by name.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from ur5_block_sorter import block_classes, frames, world

#: Look-again spots (world x, y), nearest the camera first: the near part of the table, at
#: least 0.25 m from the base axis, the footprint of the longest block inside the table.
LOOK_SPOTS_XY_M: tuple[tuple[float, float], ...] = tuple(
    sorted(((x, y) for x in (0.13, 0.2, 0.27) for y in (0.59, 0.51, 0.67, 0.43, 0.35)),
           key=lambda p: math.hypot(p[0] - frames.WORLD_P_CAMERA[0], p[1] - frames.WORLD_P_CAMERA[1])))
#: What a spot keeps between the block set down there and anything else (metres).
CLEARANCE_M: float = 0.02


@dataclass(frozen=True)
class Place:
    """Where a block is set down: its centre (world x, y, z; z its resting height) and yaw
    about world z (radians). For a structure's block: on_blocks (it rests on blocks, not on the
    table), the tool's yaw there (world z, radians, modulo pi; None: the planner's choice), how
    far above its rest it is let go (metres; None: the planner's 5 mm) and the most the pads may
    lean at its grasp (radians; None: the planner's, with leaning pads where it must)."""

    position_m: tuple[float, float, float]
    yaw_rad: float
    on_blocks: bool = False
    tool_yaw_rad: float | None = None
    release_above_m: float | None = None
    max_pad_tilt_rad: float | None = None


@dataclass(frozen=True)
class Obstacle:
    """Something on the table to keep clear of: centre (world x, y) and radius, metres, and
    why vision did not return it ("" when it did, or when vision does not say)."""

    centre_xy_m: tuple[float, float]
    radius_m: float
    note: str = ""


def block_radius_m(returned: str, possible: Sequence[str]) -> float:
    """A radius around a block's grasp point (m) that holds it whatever its class among
    `possible`: the grasp point is the centre of the `returned` class's footprint, which may be
    one end of a longer block (the end vision saw)."""
    seen = block_classes.block_class(returned)
    radius = 0.0
    for cls in (block_classes.block_class(name) for name in possible):
        along = max(cls.length_m / 2, cls.length_m - seen.length_m / 2)
        across = max(cls.width_m / 2, cls.width_m - seen.width_m / 2)
        radius = max(radius, math.hypot(along, across))
    return radius


def fits_on_table(xy: Sequence[float], radius_m: float) -> bool:
    """True when the circle of radius_m around xy lies on the table, off the strip."""
    strip_front = world.STRIP_CENTRE_M[1] + world.STRIP_SIZE_M[1] / 2
    return (world.TABLE_X_RANGE_M[0] <= xy[0] - radius_m and xy[0] + radius_m <= world.TABLE_X_RANGE_M[1]
            and strip_front + CLEARANCE_M <= xy[1] - radius_m and xy[1] + radius_m <= world.TABLE_Y_RANGE_M[1])


def look_yaw_rad(spot_xy: Sequence[float], look_index: int) -> float:
    """The block's yaw at a look-again spot: its long side at 45 degrees to the camera's line
    of sight (world xy), a quarter turn more at each further look."""
    sight = math.atan2(spot_xy[1] - frames.WORLD_P_CAMERA[1], spot_xy[0] - frames.WORLD_P_CAMERA[0])
    return sight + math.pi / 4 + look_index * math.pi / 2


def choose_look_spot(obstacles: Iterable[Obstacle], radius_m: float,
                     spots: Sequence[Sequence[float]] = LOOK_SPOTS_XY_M) -> tuple[float, float] | None:
    """The first spot (nearest the camera first) whose circle of radius_m lies on the table
    and keeps CLEARANCE_M from every obstacle; None when there is none."""
    obstacles = list(obstacles)
    for x, y in spots:
        if fits_on_table((x, y), radius_m) and all(math.hypot(x - o.centre_xy_m[0], y - o.centre_xy_m[1]) >= radius_m + o.radius_m + CLEARANCE_M
               for o in obstacles):
            return float(x), float(y)
    return None


def rest_place(spot_xy: Sequence[float], class_name: str, yaw_rad: float) -> Place:
    """The block of class `class_name` resting on the table (or the tray, at the same height)
    at spot_xy with yaw_rad."""
    z = block_classes.block_class(class_name).rest_centre_z_m
    return Place((float(spot_xy[0]), float(spot_xy[1]), z), float(yaw_rad))


def reject_place(spot_xy: Sequence[float], class_name: str) -> Place:
    """A reject spot: the long side across the tray (world y), so that the longest blocks fit
    between their neighbours."""
    return rest_place(spot_xy, class_name, math.pi / 2)


def in_reject_tray(xy: Sequence[float]) -> bool:
    """True when a world point lies over the reject tray."""
    return world.over_reject_tray(xy[0], xy[1])
