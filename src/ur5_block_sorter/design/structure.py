"""A design's blocks on the structure's grid: the cells they cover, the cells that carry a block
above, what each rests on, how high it rests (the nesting rule) and its world pose.

Nesting: the blocks are hollow (docs/blocks.md): a block set on another takes the lower studs
into its cells and rests on the lower body's top, not on the studs. So a block's bottom lies at
the table top on level 0, else at the highest body top among the blocks it rests on, and a body
top is its bottom + the class's height_m (nz * UNIT_Z_M - HEIGHT_GAP_M). A tower of two Z2 blocks
is then 37.5 + 37.5 mm of bodies, and its top block's bottom, at level 4, lies 0.5 mm below
4 * UNIT_Z_M: a block at level L on k blocks rests at table top + L * UNIT_Z_M - k * HEIGHT_GAP_M.
The simulation's towers rest so within 0.5 mm (tests/test_sim_nesting.py measures each level's
bottom against the lower body's top).

Only a cell with a stud at its centre carries (block_shapes.stud_centres_m): a sloped top's
(CHAMFER, FILLET) falls away under the other cells, and TWINFILLET's one stud stands between two
cells, on no cell's centre, so it carries nothing on the grid.
"""
from __future__ import annotations

import math
from typing import Iterable

from ur5_block_sorter import block_shapes, world
from ur5_block_sorter.block_classes import UNIT_XY_M, BlockClass, block_class
from ur5_block_sorter.design.format import Design, DesignBlock, DesignError, PlacedBlock, StandsAt

#: Cell-centre test for a stud: within this fraction of a pitch of a cell's centre.
_ON_CENTRE_PITCHES = 0.01


def footprint_extent(cls: BlockClass, yaw_quarters: int) -> tuple[int, int]:
    """Cells the footprint spans along the structure's (x, y): the long side (ny units) along x
    at an even number of quarter turns."""
    return (cls.ny, cls.nx) if yaw_quarters % 2 == 0 else (cls.nx, cls.ny)


def footprint_cells(block: DesignBlock) -> frozenset[tuple[int, int]]:
    """The structure cells (i, j) under the block's footprint."""
    ex, ey = footprint_extent(block_class(block.class_name), block.yaw_quarters)
    return frozenset((block.cell_x + i, block.cell_y + j) for i in range(ex) for j in range(ey))


def top_level(block: DesignBlock) -> int:
    """The level just above the block's body (height units)."""
    return block.level + block_class(block.class_name).nz


def centre_in_structure_m(block: DesignBlock) -> tuple[float, float]:
    """Footprint centre in the structure frame (m)."""
    ex, ey = footprint_extent(block_class(block.class_name), block.yaw_quarters)
    return ((block.cell_x + ex / 2) * UNIT_XY_M, (block.cell_y + ey / 2) * UNIT_XY_M)


def turn_quarters(x: float, y: float, quarters: int) -> tuple[float, float]:
    """(x, y) turned `quarters` quarter turns about z (exact: no trigonometry rounding)."""
    for _ in range(quarters % 4):
        x, y = -y, x
    return x, y


def carrying_cells(block: DesignBlock) -> frozenset[tuple[int, int]]:
    """The cells on which the block carries a block above: those with a stud at their centre."""
    cls = block_class(block.class_name)
    cx, cy = centre_in_structure_m(block)
    out = set()
    for sx, sy in block_shapes.stud_centres_m(cls):
        dx, dy = turn_quarters(sx, sy, block.yaw_quarters)
        u, v = (cx + dx) / UNIT_XY_M, (cy + dy) / UNIT_XY_M
        i, j = math.floor(u), math.floor(v)
        if abs(u - i - 0.5) < _ON_CENTRE_PITCHES and abs(v - j - 0.5) < _ON_CENTRE_PITCHES:
            out.add((i, j))
    return frozenset(out)


def supports_of(block: DesignBlock, others: Iterable[DesignBlock]) -> list[DesignBlock]:
    """The blocks `block` rests on: their body top at its bottom level, carrying one of its cells."""
    cells = footprint_cells(block)
    return [o for o in others if o is not block and top_level(o) == block.level and carrying_cells(o) & cells]


def structure_to_world_xy(stands_at: StandsAt, x_m: float, y_m: float) -> tuple[float, float]:
    """World (x, y) (m) of a point of the structure frame."""
    dx, dy = turn_quarters(x_m, y_m, stands_at.yaw_quarters)
    return stands_at.x_m + dx, stands_at.y_m + dy


def world_to_structure_xy(stands_at: StandsAt, x_m: float, y_m: float) -> tuple[float, float]:
    """Structure-frame (x, y) (m) of a world point."""
    return turn_quarters(x_m - stands_at.x_m, y_m - stands_at.y_m, -stands_at.yaw_quarters)


def world_yaw_rad(stands_at: StandsAt, yaw_quarters: int) -> float:
    """World yaw (radians, in (-pi, pi]) of a direction `yaw_quarters` from the structure's x."""
    q = (stands_at.yaw_quarters + yaw_quarters) % 4
    return (0.0, math.pi / 2, math.pi, -math.pi / 2)[q]


def resolve(design: Design) -> list[PlacedBlock]:
    """Every block of the design in the world, in file order (see the module's nesting rule).
    DesignError for a block above the table with nothing under it (the loader refuses those)."""
    bottoms: dict[str, float] = {}
    placed: dict[str, PlacedBlock] = {}
    for block in sorted(design.blocks, key=lambda b: b.level):
        cls = block_class(block.class_name)
        under = supports_of(block, design.blocks)
        if block.level == 0:
            bottom = world.TABLE_TOP_Z_M
        elif under:
            bottom = max(bottoms[u.id] + block_class(u.class_name).height_m for u in under)
        else:
            raise DesignError(f"design {design.name!r}, block {block.id!r}, field 'at.level': {block.level} "
                              "is not allowed; allowed: a level where a block below carries one of its cells")
        bottoms[block.id] = bottom
        x, y = structure_to_world_xy(design.stands_at, *centre_in_structure_m(block))
        yaw = world_yaw_rad(design.stands_at, block.yaw_quarters)
        placed[block.id] = PlacedBlock(
            id=block.id, class_name=block.class_name, centre_m=(x, y, bottom + cls.height_m / 2), yaw_rad=yaw,
            yaw_quarters=block.yaw_quarters, cells=footprint_cells(block), level=block.level,
            top_level=top_level(block), supports=tuple(u.id for u in under), grasp_yaw_rad=yaw)
    return [placed[b.id] for b in design.blocks]
