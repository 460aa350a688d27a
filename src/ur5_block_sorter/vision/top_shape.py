"""The shape of a block's top, read from its points: which ends of the block are low.

Several classes share a footprint and a height and differ only by their top (sim.block_models):
X1-Y2-Z2 (flat, studs), its CHAMFER (one end slopes down to 25 % of the body height) and its
TWINFILLET (both ends round down); X1-Y3-Z2 and X2-Y2-Z2 with their FILLET (one end rounds
down). The detector tells them apart from a few pixels of the top and confuses them most; the
cloud tells them apart by height: the last END_STRIP_M of a flat top stands at the body height
(studs stand further in), the last END_STRIP_M of a sloped end at least about 10 mm lower.

An end reads "high" when a fair share of the cluster's points in its end strip (world points of
the block whose coordinate along the axis is within END_STRIP_M of that end of the fitted
rectangle) stand within HIGH_BELOW_TOP_M of the body height. A sloped end that faces away from
the camera is hidden, so its strip holds only low side-face points or none: it reads "low",
which is what it is. A flat Z2 top is never hidden by another block (none is taller), so a
flat end always shows high points.

Measured on 90 rendered scenes (fit with the true class, strip 8 mm): at depth noise 2 and 7 mm
every one of 1276 flat ends had at least 12.5 % of its strip points high (and at least 3
points), no one of 356 sloped ends more than 2.4 %; the thresholds sit between.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.vision.vertices import wrap_half_pi

END_STRIP_M: float = 0.008
#: A point is "high" within this distance below the body height (metres).
HIGH_BELOW_TOP_M: float = 0.005
#: An end is high with at least this share of its strip's points high ...
MIN_HIGH_SHARE: float = 0.07
#: ... and at least this many of them.
MIN_HIGH_POINTS: int = 2

#: Low ends each top has along the block's long axis (a square's FILLET: one of its four sides).
LOW_ENDS_OF_TOP: dict[str, int] = {"STUDS": 0, "CHAMFER": 1, "FILLET": 1, "TWINFILLET": 2}


@dataclass(frozen=True)
class EndReading:
    """One end of the fitted rectangle: its outward direction (world xy, unit), the points in
    its strip and how many of them stand high."""

    direction_xy: tuple[float, float]
    n_points: int
    n_high: int

    @property
    def high(self) -> bool:
        return self.n_high >= MIN_HIGH_POINTS and self.n_high >= MIN_HIGH_SHARE * self.n_points


def read_ends(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
              cls: block_classes.BlockClass) -> list[EndReading]:
    """The ends of the block at (centre_xy, yaw_rad) (world frame, metres, yaw of the long side),
    read from its world points (N, 3) as a block of class `cls`: the two ends of the long axis,
    and for a square footprint also the two of the other axis."""
    pts = np.asarray(points, dtype=float)
    rel = pts[:, :2] - np.asarray(centre_xy, dtype=float)[:2]
    height_above_table = pts[:, 2] - world.TABLE_TOP_Z_M
    is_high = height_above_table > cls.height_m - HIGH_BELOW_TOP_M
    axes = [(yaw_rad, cls.length_m / 2)]
    if cls.nx == cls.ny:
        axes.append((yaw_rad + math.pi / 2, cls.width_m / 2))
    readings = []
    for angle, half in axes:
        axis = np.array([math.cos(angle), math.sin(angle)])
        along = rel @ axis
        for sign in (1.0, -1.0):
            in_strip = sign * along > half - END_STRIP_M
            readings.append(EndReading((float(sign * axis[0]), float(sign * axis[1])),
                                       int(in_strip.sum()), int((in_strip & is_high).sum())))
    return readings


def low_end_count(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                  cls: block_classes.BlockClass) -> int:
    """How many ends of the block read low (0 for a flat top)."""
    return sum(not end.high for end in read_ends(points, centre_xy, yaw_rad, cls))


def siblings(cls: block_classes.BlockClass) -> list[block_classes.BlockClass]:
    """The other classes of this footprint and height: they differ from it by their top only."""
    return [other for other in block_classes.BLOCK_CLASSES
            if other.name != cls.name and (other.nx, other.ny, other.nz) == (cls.nx, cls.ny, cls.nz)]


def shape_tells_apart(cls: block_classes.BlockClass) -> bool:
    """True when another class has this footprint and height with another top: only then is
    the top checked (a Z1 block's top can be hidden in part by a taller block in front)."""
    return bool(siblings(cls))


def top_matches(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                cls: block_classes.BlockClass) -> bool:
    """True when the points show the top of `cls` (its number of low ends), or when the top does
    not matter for this class (`shape_tells_apart`)."""
    if not shape_tells_apart(cls):
        return True
    return low_end_count(points, centre_xy, yaw_rad, cls) == LOW_ENDS_OF_TOP[cls.top]


def slope_yaw_rad(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                  cls: block_classes.BlockClass) -> float:
    """For a square block with one low end (X2-Y2-Z2-FILLET): the yaw (rad, [-pi/2, pi/2)) of
    the axis its slope runs along, which is the block's local x (block_shapes). The footprint
    alone gives the yaw modulo pi/2; the gripper must close across the slope, not along it (one
    pad would meet only the low end's short face). `yaw_rad` itself when not exactly one end
    reads low."""
    low = [end for end in read_ends(points, centre_xy, yaw_rad, cls) if not end.high]
    if len(low) != 1:
        return yaw_rad
    return wrap_half_pi(math.atan2(low[0].direction_xy[1], low[0].direction_xy[0]))
