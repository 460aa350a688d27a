"""Whether the gripper can set a block down among blocks already standing: the space its opened
fingers and housing sweep, and the space a standing block fills, as boxes.

World frame, metres, z up. Every yaw of a design is a whole number of quarter turns (the
structure's and the block's), so every box is aligned with the world axes.

The sweep of a placement (gripper.py, tool.hpp): the tool comes down vertically over the block's
centre with the flange x along the grasp's direction and the fingers open to
finger_position_open(width) on either side, the TCP at the body's centre (where the planner
grasps and places). Each finger is a plate PAD_WIDTH_M along the grasp by PAD_THICKNESS_M
across, from the pad's bottom (PAD_HEIGHT_M / 2 under the TCP) up to the housing; the housing is
a box HOUSING_SIZE_XY_M from TOOL_LENGTH_M - HOUSING_HEIGHT_M above the TCP to the flange. Above
them the columns go up without end: the fingers came down through that space, and it stands for
the wrist over the housing too.

A standing block fills its body (footprint, bottom to body top) and its studs (a square of the
stud's diameter around each stud centre, from the body top to the studs' top): the studs of a
lower block stand beside the fingers of a narrower block set on it.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ur5_block_sorter import block_shapes, gripper
from ur5_block_sorter.block_classes import STUD_HEIGHT_M, STUD_RADIUS_M, block_class
from ur5_block_sorter.design.format import PlacedBlock

#: Top of the swept columns (m, world z): far above anything a design can stack.
_SKY_Z_M = 10.0
#: Boxes that only touch (or overlap by less than this, m) do not hit each other.
_TOUCH_M = 1e-6


class Box(NamedTuple):
    """Axis-aligned box, world frame (m): lower and upper corners."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def hits(self, other: "Box") -> bool:
        return all(self.lo[k] < other.hi[k] - _TOUCH_M and other.lo[k] < self.hi[k] - _TOUCH_M for k in range(3))


def _quarters(yaw_rad: float) -> int:
    """The whole number of quarter turns of a yaw (radians), 0..3."""
    return round(yaw_rad / (math.pi / 2)) % 4


def _turn(x: float, y: float, quarters: int) -> tuple[float, float]:
    for _ in range(quarters % 4):
        x, y = -y, x
    return x, y


def _box(centre: tuple[float, float], half_along: float, half_across: float, quarters: int,
         z_lo: float, z_hi: float) -> Box:
    """Box around a world (x, y) centre whose 'along' half-size lies on the direction `quarters`
    quarter turns from world x."""
    hx, hy = (half_along, half_across) if quarters % 2 == 0 else (half_across, half_along)
    return Box((centre[0] - hx, centre[1] - hy, z_lo), (centre[0] + hx, centre[1] + hy, z_hi))


def solid_boxes(block: PlacedBlock) -> list[Box]:
    """The space a standing block fills: its body and each stud."""
    cls = block_class(block.class_name)
    q = _quarters(block.yaw_rad)
    x, y, z = block.centre_m
    bottom, top = z - cls.height_m / 2, z + cls.height_m / 2
    out = [_box((x, y), cls.length_m / 2, cls.width_m / 2, q, bottom, top)]
    for sx, sy in block_shapes.stud_centres_m(cls):
        dx, dy = _turn(sx, sy, q)
        out.append(_box((x + dx, y + dy), STUD_RADIUS_M, STUD_RADIUS_M, q, top, top + STUD_HEIGHT_M))
    return out


def sweep_boxes(block: PlacedBlock, grasp_yaw_rad: float) -> list[Box]:
    """The space the gripper sweeps setting `block` down with its flange x at world yaw
    `grasp_yaw_rad` (the fingers close across the block's width)."""
    cls = block_class(block.class_name)
    q = _quarters(grasp_yaw_rad)
    x, y, tcp_z = block.centre_m
    opening = gripper.finger_position_open(cls.width_m)
    across_x, across_y = _turn(0.0, 1.0, q)
    out = []
    for side in (1.0, -1.0):
        off = side * (opening + gripper.PAD_THICKNESS_M / 2)
        out.append(_box((x + off * across_x, y + off * across_y), gripper.PAD_WIDTH_M / 2,
                        gripper.PAD_THICKNESS_M / 2, q, tcp_z - gripper.PAD_HEIGHT_M / 2, _SKY_Z_M))
    hx, hy = gripper.HOUSING_SIZE_XY_M
    out.append(_box((x, y), hx / 2, hy / 2, q, tcp_z + gripper.TOOL_LENGTH_M - gripper.HOUSING_HEIGHT_M, _SKY_Z_M))
    return out


def hits(standing: PlacedBlock, block: PlacedBlock, grasp_yaw_rad: float) -> bool:
    """True when the gripper setting `block` down at `grasp_yaw_rad` would hit `standing`."""
    sweep = sweep_boxes(block, grasp_yaw_rad)
    return any(s.hits(b) for s in sweep for b in solid_boxes(standing))


def grasp_yaws_rad(block: PlacedBlock) -> list[float]:
    """The grasps that set the block down at its yaw: flange x along its long side, or a half turn
    from it (the wrist's other way; the fingers sweep the same space, the planner picks by the
    joint limits), and for a square footprint also the two quarter turns, whose fingers close
    across the other pair of faces."""
    turns = (0, 2, 1, 3) if block_class(block.class_name).nx == block_class(block.class_name).ny else (0, 2)
    return [math.remainder(block.yaw_rad + t * math.pi / 2, 2 * math.pi) for t in turns]
